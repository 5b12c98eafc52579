"""Learning curves of a training run from its TensorBoard events.

  dhim-plot-training --run runs/<run dir> [--out curve.png] [--csv scalars.csv]

Plots, per iteration: mean return, jumps per episode, peak-height error, landing success,
survival, terrain level, and PPO's learning rate with the KLs it follows; a panel whose scalar
the run has not logged yet (a short run: no episode ended, no jump) says "no data yet", and the
command lists them. ``--csv`` also writes every scalar of the run, one row per iteration.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

PANELS = [
    ("Train/mean_reward", "mean return"),
    ("Episode/jumps", "jumps per episode"),
    ("Episode/peak_height_error_m", "peak-height error [m]"),
    ("Episode/landing_success", "landing success"),
    ("Episode/survival_s", "survival [s]"),
    ("Terrain/mean_level", "terrain level"),
    ("Loss/learning_rate", "learning rate"),
    ("Loss/kl_ppo", "KL (PPO's update)"),
]


def load_scalars(run: str) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    if not list(Path(run).glob("events.out.tfevents.*")):
        raise FileNotFoundError(f"no TensorBoard event file in {run}")
    ea = EventAccumulator(str(run), size_guidance={"scalars": 0})
    ea.Reload()
    return {tag: [(e.step, e.value) for e in ea.Scalars(tag)] for tag in ea.Tags()["scalars"]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", required=True, help="run dir with events.out.tfevents.*")
    p.add_argument("--out", default="learning_curve.png")
    p.add_argument("--csv", help="also write every scalar per iteration to this CSV")
    p.add_argument("--title", default=None)
    args = p.parse_args(argv)
    try:
        s = load_scalars(args.run)
    except FileNotFoundError as e:
        p.error(str(e))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(15, 6))
    empty = []
    for ax, (tag, label) in zip(axes.ravel(), PANELS):
        pts = s.get(tag, [])
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, lw=0.8, label="PPO's update" if tag == "Loss/kl_ppo" else None)
            if tag == "Loss/learning_rate":
                ax.set_yscale("log")
            if tag == "Loss/kl_ppo" and "Loss/kl_estimator" in s:
                xe, ye = zip(*s["Loss/kl_estimator"])
                ax.plot(xe, ye, lw=0.8, label="estimator's update")
                ax.set_yscale("log")
                ax.legend(fontsize=7)
        else:  # e.g. no episode has ended yet, or no jump: say so rather than leave it blank
            empty.append(f"{label} ({tag})")
            ax.text(0.5, 0.5, f"no data yet\n({tag})", transform=ax.transAxes, ha="center", va="center",
                    fontsize=8, color="0.4")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(args.title or f"dhim training: {Path(args.run).name}", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    if empty:
        print(f"no data yet for {len(empty)} of {len(PANELS)} panels: {', '.join(empty)}")
    if args.csv:
        tags = sorted(s)
        steps = sorted({st for t in tags for st, _ in s[t] if not t.endswith("/time")})
        by = {t: dict(s[t]) for t in tags}
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["iter", *tags])
            for st in steps:
                w.writerow([st, *[by[t].get(st, "") for t in tags]])
        print(f"wrote {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
