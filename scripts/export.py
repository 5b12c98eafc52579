"""Export a checkpoint: policy.onnx + policy.json (dhim-export; --help).

A thin wrapper: the command lives in dhim.cli.export (the package is installed editable).
"""

import sys

from dhim.cli.export import main

if __name__ == "__main__":
    sys.exit(main())
