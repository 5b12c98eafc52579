"""Command line of the MATRIX evaluation (scripts/matrix_eval.py, scripts/evaluate.py --matrix).

  python scripts/matrix_eval.py --checkpoint runs/none runs/dr runs/pd runs/dr_pd \\
         --labels none dr pd dr_pd [--trials 10] [--speeds 0.3 0.5 0.7] \\
         [--scenes mare_plains uneven_ground hilly crater] [--table3 dr_pd] [--device auto] [--out DIR] \\
         [--set treadmill.mode=twin --set suspension.pulley_friction_n=0 ...]

Table II: every checkpoint x speed on --table2-scene (mare plains); Table III: --table3 (default
the one labelled dr_pd, else the last) x scene x speed. All trials of both tables run in one
batch of worlds (checkpoints trained with different observation/control settings get one
batch each). ``--scripted zero`` evaluates the nominal-stance policy (a = 0) without any
checkpoint: a smoke test of the testbed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from dhim.cli import check_checkpoints


def _parse_set(p: argparse.ArgumentParser, items: list[str]) -> dict:
    """``--set key.path=value ...`` as a nested dict (dhim.utils.config.parse_overrides)."""
    from dhim.utils.config import ConfigError, parse_overrides

    try:
        return parse_overrides(items)
    except ConfigError as e:
        p.error(f"--set: {e}")


def build_parser() -> argparse.ArgumentParser:
    """The MATRIX command line (scripts/evaluate.py --matrix builds its argv for this parser)."""
    p = argparse.ArgumentParser(prog="matrix_eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", nargs="+", default=[], help="run dirs or model_*.pt files (Table II rows)")
    p.add_argument("--labels", nargs="+", help="row labels, one per checkpoint (default: the run's sim2real name)")
    p.add_argument("--scripted", nargs="*", default=None, choices=["zero", "hop"],
                   help="scripted policies instead of / besides checkpoints: zero = nominal stance, hop = open-loop pronk")
    p.add_argument("--trials", type=int, help="trials per cell (default 10)")
    p.add_argument("--speeds", type=float, nargs="+", help="treadmill speeds [m/s] (default 0.3 0.5 0.7)")
    p.add_argument("--scenes", nargs="+", help="Table III scenes (default mare_plains uneven_ground hilly crater)")
    p.add_argument("--table2-scene", help="Table II scene (default mare_plains)")
    p.add_argument("--table3", help="label of the Table III policy (default dr_pd, else the last)")
    p.add_argument("--tables", nargs="+", default=["II", "III"], choices=["II", "III"])
    p.add_argument("--duration", type=float, help="trial length [s] (default 20)")
    p.add_argument("--h-cmd", type=float, help="commanded apex height [m] (default: middle of the training range)")
    p.add_argument("--seed", type=int, help="trial start seed")
    p.add_argument("--config", help="a MATRIX config YAML holding what differs from dhim.matrix.config.MatrixCfg (default: none)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a MATRIX config key")
    p.add_argument("--device", default="auto")
    p.add_argument("--out", help="directory for table2/table3 .md/.csv, matrix_trials.csv, matrix_tables.md")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--tension-demo", action="store_true",
                   help="only measure the cable-tension fluctuation with scripted stand/hop motions (no policy)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)

    if args.tension_demo:
        from dhim.matrix.config import load_matrix_cfg as _load
        from dhim.matrix.demo import format_demo, tension_demo
        from dhim.matrix.scene import MatrixScene
        from dhim.sim.simulator import resolve_device

        mc = _load(args.config, _parse_set(p, args.set))
        rows = tension_demo(mc, duration_s=args.duration or 8.0, device=resolve_device(args.device))
        md = format_demo(rows, MatrixScene(mc).describe())
        print(md)
        if args.out:
            Path(args.out).mkdir(parents=True, exist_ok=True)
            (Path(args.out) / "tension_demo.md").write_text(md + "\n")
        return 0
    if not args.checkpoint and not args.scripted:
        p.error("give --checkpoint PATH [PATH ...] and/or --scripted zero (or --tension-demo)")
    check_checkpoints(p, args.checkpoint, args.labels)

    from dhim.matrix.config import load_matrix_cfg

    over = _parse_set(p, args.set)
    proto = over.setdefault("protocol", {})
    for key, val in (("trials", args.trials), ("speeds_mps", args.speeds), ("scenes", args.scenes),
                     ("table2_scene", args.table2_scene), ("duration_s", args.duration), ("h_cmd_m", args.h_cmd),
                     ("seed", args.seed)):
        if val is not None:
            proto[key] = val
    mcfg = load_matrix_cfg(args.config, over)

    from dhim.inference import checkpoint_env_cfg
    from dhim.matrix.evaluate import _env_key, _scene_order, evaluate, write_outputs, zero_action_policy
    from dhim.sim.simulator import resolve_device

    device = resolve_device(args.device)
    entries = []  # (label, policy or path, env_cfg)
    for i, c in enumerate(args.checkpoint):
        ecfg, conf = checkpoint_env_cfg(c)
        label = args.labels[i] if args.labels else str(conf.get("sim2real", {}).get("name", Path(c).name))
        entries.append((label, c, ecfg))
    if args.scripted:
        from dhim.config import build_env_cfg, compose

        base = entries[0][2] if entries else build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1)
        from dhim.matrix.demo import ScriptedHopPolicy

        for s in args.scripted:
            pol = zero_action_policy if s == "zero" else ScriptedHopPolicy(base.sim.timestep_s * base.sim.decimation)
            entries.append((s, pol, base))
    labels = [e[0] for e in entries]
    if len(set(labels)) != len(labels):
        p.error(f"labels must be unique, got {labels} (use --labels)")
    table3 = args.table3 or ("dr_pd" if "dr_pd" in labels else labels[-1])
    if table3 not in labels:
        p.error(f"--table3 {table3!r} is not one of the labels {labels}")

    # one batch per group of checkpoints that can share an env
    groups: dict = {}
    for lab, pol, ecfg in entries:
        groups.setdefault(_env_key(ecfg), []).append((lab, pol, ecfg))
    tables = tuple(args.tables)
    merged = None
    t0 = time.time()
    for members in groups.values():
        pols = {lab: pol for lab, pol, _ in members}
        has3 = table3 in pols
        tabs = tuple(t for t in tables if t == "II" or has3)
        if not tabs:
            continue
        if not args.quiet:
            print(f"[matrix] batch: {', '.join(pols)} ({'/'.join(tabs)}) on {device}", flush=True)
        res = evaluate(pols, members[0][2], mcfg, device=device, table3_policy=table3 if has3 else None,
                       tables=tabs, progress=not args.quiet)
        if merged is None:
            merged = res
        else:
            merged["rows"] += res["rows"]
            merged["labels"] += res["labels"]
            merged["scenes"] = sorted(set(merged["scenes"]) | set(res["scenes"]), key=_scene_order(mcfg.protocol))
            merged["tables"] = tuple(sorted(set(merged["tables"]) | set(res["tables"])))
            merged["num_worlds"] += res["num_worlds"]
            merged["run_s"] += res["run_s"]
            merged["build_s"] += res["build_s"]
            if res["table3_policy"] is not None:
                merged["table3_policy"] = res["table3_policy"]
    merged["labels"] = [lab for lab in labels if lab in merged["labels"]]
    print(write_outputs(merged, args.out))
    if not args.quiet:
        print(f"[matrix] done in {time.time() - t0:.0f} s" + (f"; wrote {args.out}" if args.out else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
