"""The paper's Tables II-III on the emulated MATRIX testbed (SPEC §7, README "MATRIX, emulated").

  python scripts/matrix_eval.py --checkpoint runs/none runs/dr runs/pd runs/dr_pd --labels none dr pd dr_pd \
         [--trials 10] [--speeds 0.3 0.5 0.7] [--scenes mare_plains uneven_ground hilly crater] \
         [--table3 dr_pd] [--device auto] [--out DIR] [--set treadmill.mode=twin ...]

Same as ``python scripts/evaluate.py --matrix ...``; ``--help`` lists every option.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dhim.matrix.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
