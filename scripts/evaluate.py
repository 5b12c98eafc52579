"""Table I in simulation; add --matrix for Tables II-III (dhim-evaluate; --help).

A thin wrapper: the command lives in dhim.cli.evaluate (the package is installed editable).
"""

import sys

from dhim.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
