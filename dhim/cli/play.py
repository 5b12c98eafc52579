"""Replay a checkpoint: an MP4 (offscreen MuJoCo), the estimation figure (Fig. 5), metrics.

  dhim-play --checkpoint runs/<run>/model_1500.pt [--num-envs 16] [--steps 500]
         [--terrain mare_plains] [--speed 0.5] [--h-cmd 0.58] [--device auto] [--out play_out]

The run's config comes from the checkpoint. Video: EGL on a GPU machine (or Mesa's software
EGL), OSMesa otherwise; with no offscreen GL the video is skipped and the output says so.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from dhim.utils import jsonio


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a run dir or a model_*.pt")
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--steps", type=int, default=500, help="policy steps (50 Hz)")
    p.add_argument("--terrain", help="terrain preset (configs/terrain/), default: the training terrain")
    p.add_argument("--speed", type=float, default=0.5, help="commanded forward speed [m/s]")
    p.add_argument("--h-cmd", type=float, help="commanded apex height [m] (default: middle of training range)")
    p.add_argument("--sim2real", default="none", help="sim2real group while playing ('trained' = as trained)")
    p.add_argument("--device", default="auto")
    p.add_argument("--out", default="play_out")
    p.add_argument("--no-video", action="store_true")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--fps", type=int, default=25)
    args = p.parse_args(argv)
    if not Path(args.checkpoint).exists():
        p.error(f"checkpoint not found: {args.checkpoint}")

    from dhim.cli import warn_if_unfixed_hfield
    from dhim.envs.jumps import LANDING_FAILS, landing_fail_summary, landing_summary
    from dhim.eval.render import choose_gl_backend

    gl = None if args.no_video else choose_gl_backend()  # before mujoco is imported

    import numpy as np
    import torch

    from dhim.eval.metrics import EpisodeMetrics
    from dhim.inference import eval_h_cmd, load_policy
    from dhim.eval.render import plot_estimates, render_frames, write_mp4

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pol = load_policy(args.checkpoint, device=args.device, num_envs=args.num_envs, terrain=args.terrain,
                      sim2real=None if args.sim2real == "trained" else args.sim2real)
    env = pol.env
    warn_if_unfixed_hfield(env.cfg.terrain.kind != "plane")
    h_cmd = args.h_cmd if args.h_cmd is not None else eval_h_cmd(env.cfg.commands.h_cmd_range_m)
    env.fixed_vx_cmd = torch.full((env.num_envs,), args.speed, device=env.device)
    env.fixed_h_cmd = torch.full((env.num_envs,), h_cmd, device=env.device)
    metrics = EpisodeMetrics(env.num_envs, env.device)
    qpos, est_log, truth_log, ended = [], [], [], []
    t0 = time.time()
    with torch.inference_mode():
        obs, _ = env.reset()
        for _ in range(args.steps):
            actions = pol.act(obs)
            est = pol.estimates()
            metrics.add_estimates(est, obs["est_target"])
            truth_log.append(obs["est_target"][0].cpu().numpy())
            est_log.append(est[0].cpu().numpy() if est is not None else np.full(4, np.nan))
            qpos.append(env.sim.qpos[0].cpu().numpy().copy())
            obs, _, dones, _ = env.step(actions)
            ended.append(bool(env.last_jump_ended[0]))
            metrics.add_episode_ends(dones, env.last_episode)
    sim_s = time.time() - t0
    dt = env.dt
    t = np.arange(len(truth_log)) * dt
    truth, est = np.array(truth_log), np.array(est_log)
    # the jump cycle to highlight: between the first two jump ends of world 0 (if any)
    ends = [i for i, e in enumerate(ended) if e]
    window = (ends[0] * dt, ends[1] * dt) if len(ends) >= 2 else None
    png = out / "estimation.png"
    plot_estimates(t, est if pol.variant != "none" else None, truth, str(png),
                   f"{Path(pol.path).name} ({pol.variant}), v_x cmd {args.speed} m/s, h_cmd {h_cmd:.2f} m", window)
    print(f"[play] wrote {png}")
    mp4 = out / "play.mp4"
    if args.no_video:
        print("[play] video skipped (--no-video)")
    elif gl is None:
        print("[play] video skipped: no offscreen OpenGL (tried EGL and OSMesa); install Mesa's libegl1/libosmesa6")
    else:
        stride = max(1, int(round(1.0 / (dt * args.fps))))
        frames = render_frames(env.sim.mjm, qpos[::stride], args.width, args.height)
        write_mp4(frames, str(mp4), fps=int(round(1.0 / (dt * stride))))
        print(f"[play] wrote {mp4} ({len(frames)} frames, MUJOCO_GL={gl})")
        # a still for the README: the video's frame where world 0's trunk is highest
        top = int(np.argmax([q[2] for q in qpos[::stride]]))
        still = out / "still.png"
        _write_png(frames[top], still)
        print(f"[play] wrote {still} (t = {top * stride * dt:.2f} s, trunk z {qpos[::stride][top][2]:.3f} m)")

    # metrics: finished episodes plus the running counters of the ones still going
    s = metrics.summary()
    live = ~metrics.active
    jumps = float(env.jump_count.sum() + metrics.result["jumps"].sum())
    succ = float(env.landing_successes.sum() + metrics.result["landing_successes"].sum())
    err = float(env.apex_err_sum.sum() + metrics.result["apex_err_sum"].sum())
    summary = {k: s[k] for k in ("v_z MSE", "v_x MSE", "v_y MSE", "h MSE")}
    summary.update({
        "steps": args.steps, "envs": env.num_envs, "episodes finished": int(live.sum()),
        "falls": int((live & (metrics.result["time_out"] < 0.5)).sum()),
        "jumps": int(jumps), "landings": int(jumps),  # an alias: every jump ends in its landing
        **landing_summary(jumps, succ, err),
        **landing_fail_summary(jumps, {k: getattr(env, k).sum() + metrics.result[k].sum() for k in LANDING_FAILS}),
        "sim wall time (s)": round(sim_s, 1),
    })
    print("[play] metrics: " + jsonio.dumps(summary, default=float))  # NaN (nothing measured) as null
    (out / "metrics.json").write_text(jsonio.dumps(summary, indent=2, default=float) + "\n")
    return 0


def _write_png(frame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(str(path), frame)


if __name__ == "__main__":
    sys.exit(main())

