"""Tables II-III on the emulated MATRIX testbed (dhim-matrix-eval; --help).

A thin wrapper: the command lives in dhim.matrix.cli (the package is installed editable).
"""

import sys

from dhim.matrix.cli import main

if __name__ == "__main__":
    sys.exit(main())
