"""Tables II-III on the emulated MATRIX testbed (dhim-matrix-eval; --help).

A thin wrapper: the command lives in dhim.cli.matrix_eval (the package is installed editable).
"""

import sys

from dhim.cli.matrix_eval import main

if __name__ == "__main__":
    sys.exit(main())
