"""Train a lunar pronking policy (the entry point dhim-train, same command line):

  python scripts/train.py task=lunar_pronk [key=value ...]
  python scripts/train.py -m estimator=dual,short_only,long_only reward=phase,no_phase
  python scripts/train.py resume=runs/<run dir>

A thin wrapper: the command lives in dhim.cli.train (the package is installed editable).
"""

from dhim.cli.train import main

if __name__ == "__main__":
    main()
