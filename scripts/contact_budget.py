"""Worst-case contacts and constraint rows per world, the sizing of njmax (dhim-contact-budget; --help).

A thin wrapper: the command lives in dhim.cli.contact_budget (the package is installed editable).
"""

import sys

from dhim.cli.contact_budget import main

if __name__ == "__main__":
    sys.exit(main())
