"""One open-loop pronk under two physics settings (dhim-compare-physics; --help).

A thin wrapper: the command lives in dhim.cli.compare_physics (the package is installed editable).
"""

import sys

from dhim.cli.compare_physics import main

if __name__ == "__main__":
    sys.exit(main())
