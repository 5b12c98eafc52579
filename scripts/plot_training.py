"""Learning curves of a run from its TensorBoard events (dhim-plot-training; --help).

A thin wrapper: the command lives in dhim.cli.plot_training (the package is installed editable).
"""

import sys

from dhim.cli.plot_training import main

if __name__ == "__main__":
    sys.exit(main())
