"""Imitate the scripted pronk with DAgger (the entry point dhim-imitate, same command line):

  python scripts/imitate.py [key=value ...]
  python scripts/imitate.py imitation.teacher_only=true

A thin wrapper: the command lives in dhim.cli.imitate (the package is installed editable).
"""

from dhim.cli.imitate import main

if __name__ == "__main__":
    main()
