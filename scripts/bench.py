"""Throughput benchmarks, JSON lines (dhim-bench; --help).

A thin wrapper: the command lives in dhim.cli.bench (the package is installed editable).
"""

import sys

from dhim.cli.bench import main

if __name__ == "__main__":
    sys.exit(main())
