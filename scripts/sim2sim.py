"""The exported policy in C MuJoCo (dhim-sim2sim; --help).

A thin wrapper: the command lives in dhim.cli.sim2sim (the package is installed editable).
"""

import sys

from dhim.cli.sim2sim import main

if __name__ == "__main__":
    sys.exit(main())
