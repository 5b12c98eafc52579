"""Catch physics blow-ups and replay the step that did it (dhim-blowup-probe; --help).

A thin wrapper: the command lives in dhim.cli.blowup_probe (the package is installed editable).
"""

import sys

from dhim.cli.blowup_probe import main

if __name__ == "__main__":
    sys.exit(main())
