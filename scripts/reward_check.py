"""What the reward pays scripted behaviours (dhim-reward-check; --help).

A thin wrapper: the command lives in dhim.cli.reward_check (the package is installed editable).
"""

import sys

from dhim.cli.reward_check import main

if __name__ == "__main__":
    sys.exit(main())
