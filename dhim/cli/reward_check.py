"""What the reward pays for: scripted behaviours through the real env, return per second.

  dhim-reward-check [reward=no_phase ...Hydra overrides] [--vx V ...] [--h-cmd H ...]
         [--seconds 10] [--worlds 1] [--device cpu]

Runs stand, shuffle (trot in place), bob (crouch/extend without leaving the ground), rear (up on
the hind legs), a feedback-timed pronk whose push-off follows h_cmd, and pronk_fwd, the same pronk
travelling at v_cmd (dhim/eval/scripted.py), on a plane, with the config the overrides compose
(default: the training config), at every command of the grid (default: h_cmd 0.5 / 0.575 / 0.65 m
x v_cmd 0 / 0.5 m/s), and prints one Markdown table per command: the return per second of episode
(and per second alive, for behaviours that fall), term by term, with jumps, apex error and the
trunk's mean forward speed. The reward is right when pronking (the better paid of the two pronks)
wins clearly at every command, and at v_cmd > 0 the pronk that travels out-earns the one in place.
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv: list[str] | None = None) -> int:
    from dhim.eval.scripted import GRID_H_CMD_M, GRID_VX_CMD_MPS, PRONKS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("overrides", nargs="*", help="Hydra overrides of the training config (e.g. reward=no_phase)")
    p.add_argument("--vx", type=float, nargs="+", default=list(GRID_VX_CMD_MPS), help="v_x^cmd values [m/s]")
    p.add_argument("--h-cmd", type=float, nargs="+", default=list(GRID_H_CMD_M), help="h_cmd values [m]")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--worlds", type=int, default=1, help="worlds per behaviour and command")
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.worlds < 1 or min(args.h_cmd) <= 0:
        p.error("--seconds and --h-cmd must be > 0, --worlds >= 1")
    from dhim.config import build_env_cfg, compose
    from dhim.eval.scripted import run_grid

    cfg = build_env_cfg(compose([f"device={args.device}", *args.overrides]), num_envs=2)
    commands = [(v, h) for v in args.vx for h in args.h_cmd]
    grid = run_grid(cfg, commands, worlds_per_behaviour=args.worlds, seconds=args.seconds, device=args.device)
    fmt = lambda v: "–" if isinstance(v, float) and math.isnan(v) else f"{v:.2f}"  # noqa: E731
    for (vx, h), res in grid.items():
        terms = [k for k in next(iter(res.values())) if k.startswith("rew_")]
        head = ["behaviour", "return/s", "per s alive", *[t[4:] for t in terms], "jumps", "apex err. (m)", "landing",
                "survived (s)", "v_x (m/s)"]
        pronks = [b for b in PRONKS if b in res]
        best = max(pronks, key=lambda b: res[b]["return_per_s"]) if pronks else "pronk"
        pronk = res.get(best, {}).get("return_per_s", float("nan"))
        rivals = [r["return_per_alive_s"] for b, r in res.items() if b not in PRONKS]
        ratio = pronk / max(rivals) if rivals and max(rivals) > 0 else float("nan")
        print(f"\n### v_cmd {vx:g} m/s, h_cmd {h:g} m: best pronk ({best}) / best other = {fmt(ratio)}\n")
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for b, r in res.items():
            row = [b, fmt(r["return_per_s"]), fmt(r["return_per_alive_s"]), *[fmt(r[t]) for t in terms], fmt(r["jumps"]),
                   fmt(r["apex_err_m"]), fmt(r["landing_success"]), fmt(r["survived_s"]), fmt(r["vx_mps"])]
            print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
