"""Evaluate checkpoints the way the paper's Table I does (in our simulator).

  python scripts/evaluate.py --checkpoint runs/A runs/B/model_1500.pt [--labels ours long_only]
         [--episodes 100] [--speeds 0.3 0.5 0.7] [--types crater flat ...] [--levels 0 1 2]
         [--terrain mare_plains] [--sim2real none] [--device auto] [--out eval_out]

Each checkpoint runs --episodes episodes (20 s max) per terrain type and speed, batched in one
simulator; prints Table I (one row per checkpoint) and writes table1.md / table1.csv.
MATRIX (hardware-in-the-loop emulation, Tables II-III): add --matrix (see README).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", nargs="+", required=True, help="run dirs or model_*.pt files")
    p.add_argument("--labels", nargs="+", help="row labels (default: estimator variant + run dir)")
    p.add_argument("--episodes", type=int, default=100, help="episodes per terrain type and speed")
    p.add_argument("--speeds", type=float, nargs="+", default=[0.3, 0.5, 0.7])
    p.add_argument("--types", nargs="+", help="terrain types (default: all present)")
    p.add_argument("--levels", type=int, nargs="+", help="difficulty rows (default: all)")
    p.add_argument("--h-cmd", type=float, help="commanded apex height [m] (default: middle of training range)")
    p.add_argument("--terrain", help="a terrain preset (configs/terrain/) instead of the training terrain")
    p.add_argument("--sim2real", default="none", help="sim2real group during evaluation ('trained' = as trained)")
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--episode-length-s", type=float, help="cap episodes at this length (default: as trained, 20 s)")
    p.add_argument("--device", default="auto")
    p.add_argument("--out", default=None, help="directory for table1.md / table1.csv")
    p.add_argument("--matrix", action="store_true", help="evaluate on the emulated MATRIX testbed instead")
    args, rest = p.parse_known_args(argv)
    if args.matrix:
        from dhim.matrix.cli import main as matrix_main  # Tables II-III

        fwd = ["--checkpoint", *args.checkpoint, "--speeds", *map(str, args.speeds), "--seed", str(args.seed),
               "--device", args.device]
        fwd += ["--labels", *args.labels] if args.labels else []
        fwd += ["--h-cmd", str(args.h_cmd)] if args.h_cmd is not None else []
        fwd += ["--out", args.out] if args.out else []
        return matrix_main(fwd + rest)
    if rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.labels and len(args.labels) != len(args.checkpoint):
        p.error("--labels needs one label per checkpoint")
    from dhim.eval.evaluate import EvalSpec, evaluate_checkpoint, write_tables
    from dhim.terrain.config import TERRAIN_TYPES

    for t in args.types or []:
        if t not in TERRAIN_TYPES:
            p.error(f"unknown terrain type {t!r} (types: {', '.join(TERRAIN_TYPES)})")
    for c in args.checkpoint:  # fail before any simulation on a bad path
        if not Path(c).exists():
            p.error(f"checkpoint not found: {c}")
    spec = EvalSpec(episodes=args.episodes, speeds=tuple(args.speeds), types=tuple(args.types) if args.types else None,
                    levels=tuple(args.levels) if args.levels else None, h_cmd_m=args.h_cmd, terrain=args.terrain,
                    sim2real=None if args.sim2real == "trained" else args.sim2real, seed=args.seed, device=args.device,
                    episode_length_s=args.episode_length_s)
    results = []
    for i, c in enumerate(args.checkpoint):
        t0 = time.time()
        r = evaluate_checkpoint(c, spec)
        label = args.labels[i] if args.labels else f"{r['variant']} ({Path(r['path']).parent.name}/{Path(r['path']).name})"
        print(f"[evaluate] {label}: {r['episodes']} episodes in {time.time() - t0:.0f} s", flush=True)
        results.append((label, r))
    print(write_tables(results, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
