"""What the reward pays for: scripted behaviours through the real env, return per second.

  dhim-reward-check [reward=no_phase ...Hydra overrides] [--vx 0.0] [--h-cmd 0.575]
         [--seconds 10] [--worlds 2] [--device cpu]

Runs stand, shuffle (trot in place), bob (crouch/extend without leaving the ground) and a
feedback-timed pronk (dhim/eval/scripted.py) on a plane, with the config the overrides compose
(default: the training config), and prints a Markdown table of the return per second of episode,
term by term, with jumps and apex error. The reward is right when the pronk wins clearly.
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("overrides", nargs="*", help="Hydra overrides of the training config (e.g. reward=no_phase)")
    p.add_argument("--vx", type=float, default=0.0, help="v_x^cmd [m/s] for every behaviour")
    p.add_argument("--h-cmd", type=float, default=0.575, help="h_cmd [m]")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--worlds", type=int, default=2, help="worlds per behaviour")
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.worlds < 1 or args.h_cmd <= 0:
        p.error("--seconds and --h-cmd must be > 0, --worlds >= 1")
    from dhim.config import build_env_cfg, compose
    from dhim.eval.scripted import run_behaviours

    cfg = build_env_cfg(compose([f"device={args.device}", *args.overrides]), num_envs=4 * args.worlds)
    res = run_behaviours(cfg, worlds_per_behaviour=args.worlds, vx_cmd=args.vx, h_cmd=args.h_cmd,
                         seconds=args.seconds, device=args.device)
    terms = [k for k in next(iter(res.values())) if k.startswith("rew_")]
    head = ["behaviour", "return/s", *[t[4:] for t in terms], "jumps", "apex err. (m)", "landing", "survived (s)"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    fmt = lambda v: "–" if isinstance(v, float) and math.isnan(v) else f"{v:.2f}"
    for b, r in res.items():
        row = [b, fmt(r["return_per_s"]), *[fmt(r[t]) for t in terms], fmt(r["jumps"]), fmt(r["apex_err_m"]),
               fmt(r["landing_success"]), fmt(r["survived_s"])]
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
