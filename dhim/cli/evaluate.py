"""Command line of the Table I evaluation (scripts/evaluate.py).

  python scripts/evaluate.py --checkpoint runs/A runs/B/model_1500.pt [--labels ours long_only]
         [--episodes 100] [--speeds 0.3 0.5 0.7] [--types crater flat ...] [--levels 0 1 2]
         [--terrain mare_plains] [--sim2real none] [--device auto] [--out eval_out]

Each checkpoint runs --episodes episodes (20 s max) per terrain type and speed, batched in one
simulator; prints Table I (one row per checkpoint) and writes table1.md / table1.csv. Every
flag is checked against every checkpoint's terrain before anything is simulated.

MATRIX (hardware-in-the-loop emulation, Tables II-III): add --matrix; the flags are passed on
to scripts/matrix_eval.py (--episodes as --trials, --episode-length-s as --duration, --terrain
as --table2-scene and --scenes; --types, --levels, --sim2real have no meaning there and are
refused), and any matrix_eval.py flag (--trials, --scenes, --set ...) may be added.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from dhim.cli import check_checkpoints, warn_if_unfixed_hfield

#: defaults of the Table I run; the parser's defaults are None so that --matrix can tell
#: which flags the user gave
DEFAULTS = {"episodes": 100, "speeds": [0.3, 0.5, 0.7], "sim2real": "none", "seed": 12345, "device": "auto"}

#: evaluate flag (argparse dest) -> the matrix_eval.py flag with the same meaning
MATRIX_SAME = {"checkpoint": "--checkpoint", "labels": "--labels", "episodes": "--trials", "speeds": "--speeds",
               "episode_length_s": "--duration", "h_cmd": "--h-cmd", "seed": "--seed", "device": "--device",
               "out": "--out"}
#: evaluate flags without a meaning on the MATRIX testbed, and why
MATRIX_REFUSED = {
    "types": "the testbed runs whole scenes (presets), not terrain types: use --scenes",
    "levels": "trials start on the scene's protocol.start_rows: use --set protocol.start_rows=[...]",
    "sim2real": "the testbed is the real-world stand-in: policies run with the observations they were trained with",
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="evaluate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", nargs="+", help="run dirs or model_*.pt files")
    p.add_argument("--labels", nargs="+", help="row labels (default: estimator variant + run dir)")
    p.add_argument("--episodes", type=int, help="episodes per terrain type and speed (default 100)")
    p.add_argument("--speeds", type=float, nargs="+", help="commanded forward speeds [m/s] (default 0.3 0.5 0.7)")
    p.add_argument("--types", nargs="+", help="terrain types (default: all present)")
    p.add_argument("--levels", type=int, nargs="+", help="difficulty rows (default: all)")
    p.add_argument("--h-cmd", type=float, help="commanded apex height [m] (default: middle of training range)")
    p.add_argument("--terrain", help="a terrain preset (configs/terrain/) instead of the training terrain")
    p.add_argument("--sim2real", help="sim2real group during evaluation (default none; 'trained' = as trained)")
    p.add_argument("--seed", type=int, help="default 12345")
    p.add_argument("--episode-length-s", type=float, help="cap episodes at this length (default: as trained, 20 s)")
    p.add_argument("--device", help="auto (default), cpu, cuda, cuda:N")
    p.add_argument("--out", default=None, help="directory for table1.md / table1.csv")
    p.add_argument("--matrix", action="store_true", help="evaluate on the emulated MATRIX testbed instead")
    return p


def matrix_argv(args: argparse.Namespace, rest: list[str]) -> list[str]:
    """The matrix_eval.py argv for ``evaluate.py --matrix``: every flag the user gave is passed
    on under its matrix name or refused (ValueError naming it); ``rest`` (flags evaluate.py does
    not know) follows as is."""
    from dhim.cli.matrix_eval import build_parser as matrix_parser

    for dest, why in MATRIX_REFUSED.items():
        if getattr(args, dest) is not None:
            raise ValueError(f"--{dest.replace('_', '-')} has no meaning with --matrix: {why}")
    own = matrix_parser().parse_args(rest)  # what the user gave under matrix names (exits on a bad flag)
    for dest, theirs in (("episodes", own.trials), ("episode_length_s", own.duration)):
        if getattr(args, dest) is not None and theirs is not None:
            raise ValueError(f"--{dest.replace('_', '-')} and {MATRIX_SAME[dest]} mean the same with --matrix: give one")
    if args.terrain is not None and (own.scenes is not None or own.table2_scene is not None):
        raise ValueError("--terrain sets --table2-scene and --scenes with --matrix: give either")
    fwd: list[str] = []
    for dest, flag in MATRIX_SAME.items():
        v = getattr(args, dest)
        if v is not None:
            fwd += [flag, *map(str, v)] if isinstance(v, list) else [flag, str(v)]
    if args.terrain is not None:
        fwd += ["--table2-scene", args.terrain, "--scenes", args.terrain]
    return fwd + rest


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args, rest = p.parse_known_args(argv)
    if args.matrix:
        from dhim.cli.matrix_eval import main as matrix_main  # Tables II-III

        try:
            fwd = matrix_argv(args, rest)
        except ValueError as e:
            p.error(str(e))
        return matrix_main(fwd)
    if rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    if not args.checkpoint:
        p.error("the following arguments are required: --checkpoint")
    check_checkpoints(p, args.checkpoint, args.labels)
    from dhim.eval.evaluate import EvalSpec, evaluate_checkpoint, plan_evaluation, write_tables

    opt = {k: (getattr(args, k) if getattr(args, k) is not None else v) for k, v in DEFAULTS.items()}
    spec = EvalSpec(episodes=opt["episodes"], speeds=tuple(opt["speeds"]),
                    types=tuple(args.types) if args.types is not None else None,
                    levels=tuple(args.levels) if args.levels is not None else None, h_cmd_m=args.h_cmd,
                    terrain=args.terrain, sim2real=None if opt["sim2real"] == "trained" else opt["sim2real"],
                    seed=opt["seed"], device=opt["device"], episode_length_s=args.episode_length_s)
    plans = []
    for c in args.checkpoint:  # every check, for every checkpoint, before any simulation
        try:
            plans.append(plan_evaluation(c, spec))
        except (ValueError, FileNotFoundError) as e:
            p.error(str(e))
    warn_if_unfixed_hfield(any(plan.num_rows is not None for plan in plans))  # num_rows None: a plane
    results = []
    for i, c in enumerate(args.checkpoint):
        t0 = time.time()
        r = evaluate_checkpoint(c, spec)
        label = args.labels[i] if args.labels else f"{r['variant']} ({Path(r['path']).parent.name}/{Path(r['path']).name})"
        print(f"[evaluate] {label}: {r['episodes']} episodes in {time.time() - t0:.0f} s", flush=True)
        results.append((label, r))
    print(write_tables(results, args.out))
    return 0
