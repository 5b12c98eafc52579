"""Sim-to-sim: the exported policy in the C MuJoCo engine (one robot, CPU, onnxruntime at 50 Hz).

  dhim-sim2sim --policy policy.onnx [--terrain PRESET] [--speed 0.5] [--h-cmd 0.575]
         [--seconds 20] [--episodes 1] [--seed 0] [--video out.mp4] [--viewer] [--out metrics.json]
  dhim-sim2sim --compare-open-loop [--policy policy.onnx] [--pattern jump|random]
         [--terrain plane] [--seconds 2]

The policy's inputs are rebuilt from MjData and the policy.json beside the ONNX file (written
by scripts/export.py), not by the training env's code. Prints play.py's metrics (estimator MSE,
jumps, landing success, peak-height error, falls) plus survival. ``--terrain`` takes the
presets of configs/terrain/ (plane, mare_plains, uneven_ground, hilly, crater, curriculum);
default: the policy's training terrain. ``--video`` renders offscreen (EGL, else OSMesa);
``--viewer`` opens MuJoCo's passive viewer and runs in real time.
``--compare-open-loop`` replays a fixed action sequence in MuJoCo-Warp and in C MuJoCo from the
same state and prints how far they drift apart (one JSON line).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from dhim.utils import jsonio


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", help="policy.onnx (policy.json must be beside it)")
    p.add_argument("--terrain", help="terrain preset (configs/terrain/); default: the policy's training terrain")
    p.add_argument("--speed", type=float, default=0.5, help="commanded forward speed [m/s]")
    p.add_argument("--h-cmd", type=float, help="commanded apex CoM height [m] (default: middle of the training range)")
    p.add_argument("--seconds", type=float, help="length of each episode [s] (default: the training episode, 20 s)")
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="spawn draws (patch, xy offset, yaw, joint noise)")
    p.add_argument("--foot-friction", type=float, help="foot friction (default: the MJCF's); training randomizes it")
    p.add_argument("--video", help="write an MP4 of the first episode (offscreen rendering)")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's passive viewer (real time)")
    p.add_argument("--out", help="write the metrics as JSON here")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--fps", type=int, default=25)
    p.add_argument("--compare-open-loop", action="store_true",
                   help="open-loop action replay in MuJoCo-Warp vs C MuJoCo; prints the divergence")
    p.add_argument("--pattern", default="jump", help="open-loop pattern: jump | random")
    args = p.parse_args(argv)

    if args.compare_open_loop:
        return _compare(p, args)
    if not args.policy:
        p.error("--policy is required (or --compare-open-loop)")
    pol = Path(args.policy)
    if not pol.is_file():
        p.error(f"policy not found: {pol}")
    if not pol.with_suffix(".json").is_file():
        p.error(f"{pol.with_suffix('.json')} not found: export the policy with scripts/export.py")
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seconds is not None and not (math.isfinite(args.seconds) and args.seconds > 0):
        p.error(f"--seconds must be > 0, got {args.seconds}")
    if not (math.isfinite(args.speed) and args.speed >= 0):
        p.error(f"--speed must be >= 0 m/s, got {args.speed}")
    if args.h_cmd is not None and not (math.isfinite(args.h_cmd) and args.h_cmd > 0):
        p.error(f"--h-cmd must be > 0 m, got {args.h_cmd}")

    gl = None
    if args.video:
        from dhim.eval.render import choose_gl_backend

        gl = choose_gl_backend()  # before mujoco is imported
        if gl is None:
            print("[sim2sim] video skipped: no offscreen OpenGL (tried EGL and OSMesa)")

    from dhim.deploy.mujoco_runtime import load, run_episodes, write_metrics

    try:
        rt = load(pol, args.terrain, args.foot_friction)
    except (FileNotFoundError, ValueError) as e:
        print(f"[sim2sim] error: {e}", file=sys.stderr)
        return 2
    lo, hi = rt.spec["commands"]["h_cmd_range_m"]
    if args.h_cmd is not None and not lo <= args.h_cmd <= hi:
        print(f"[sim2sim] warning: --h-cmd {args.h_cmd} m is outside the training range [{lo}, {hi}] m")
    kw = dict(episodes=args.episodes, seconds=args.seconds, vx_cmd=args.speed, h_cmd=args.h_cmd, seed=args.seed,
              record=gl is not None)
    if args.viewer:
        import mujoco.viewer

        with mujoco.viewer.launch_passive(rt.m, rt.d) as viewer:
            res = run_episodes(rt, viewer=viewer, realtime=True, **kw)
    else:
        res = run_episodes(rt, **kw)
    if gl is not None and res.qpos:
        from dhim.eval.render import render_frames, write_mp4

        stride = max(1, int(round(1.0 / (rt.dt * args.fps))))
        frames = render_frames(rt.m, res.qpos[::stride], args.width, args.height)
        write_mp4(frames, args.video, fps=int(round(1.0 / (rt.dt * stride))))
        print(f"[sim2sim] wrote {args.video} ({len(frames)} frames, MUJOCO_GL={gl})")
    summary = res.summary()
    summary = {"engine": "mujoco (C) " + __import__("mujoco").__version__,
               "terrain": args.terrain or rt.spec["terrain"]["kind"], "speed": args.speed,
               "h_cmd": res.h_cmd, **summary}
    print("[sim2sim] metrics: " + jsonio.dumps(summary, default=float))  # NaN (nothing measured) as null
    if args.out:
        write_metrics(summary, args.out)
    return 0


def _compare(p: argparse.ArgumentParser, args) -> int:
    from dhim.deploy.compare import PATTERNS, compare_open_loop
    from dhim.deploy.spec import load_spec

    if args.pattern not in PATTERNS:
        p.error(f"--pattern must be one of {', '.join(PATTERNS)}, got {args.pattern!r}")
    spec = None
    if args.policy:
        spec = load_spec(Path(args.policy).with_suffix(".json"))
    seconds = 2.0 if args.seconds is None else args.seconds
    r = compare_open_loop(spec, seconds, args.pattern, args.terrain or "plane")
    r.pop("series")
    print("[sim2sim] open-loop divergence (MuJoCo-Warp CPU vs C MuJoCo): " + jsonio.dumps(r))
    if args.out:
        Path(args.out).write_text(jsonio.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
