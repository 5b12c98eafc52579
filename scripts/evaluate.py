"""Evaluate checkpoints the way the paper's Table I does (in our simulator).

  python scripts/evaluate.py --checkpoint runs/A runs/B/model_1500.pt [--labels ours long_only]
         [--episodes 100] [--speeds 0.3 0.5 0.7] [--types crater flat ...] [--levels 0 1 2]
         [--terrain mare_plains] [--sim2real none] [--device auto] [--out eval_out]

Each checkpoint runs --episodes episodes (20 s max) per terrain type and speed, batched in one
simulator; prints Table I (one row per checkpoint) and writes table1.md / table1.csv.
MATRIX (hardware-in-the-loop emulation, Tables II-III): add --matrix (see README).
``--help`` lists every option (dhim/eval/cli.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dhim.eval.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
