"""Replay a checkpoint: MP4, estimation figure, metrics (dhim-play; --help).

A thin wrapper: the command lives in dhim.cli.play (the package is installed editable).
"""

import sys

from dhim.cli.play import main

if __name__ == "__main__":
    sys.exit(main())
