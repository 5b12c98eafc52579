"""Where do non-finite worlds come from? Random actions in many worlds on the CPU; for each world
that goes NaN, print its state one policy step before and replay that step in the C engine.

  python dev/nan_probe.py [--worlds 32] [--steps 1500] [--max 3] [Hydra overrides, e.g. task.sim.cone=pyramidal]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("overrides", nargs="*")
    p.add_argument("--worlds", type=int, default=32)
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--max", type=int, default=3, help="stop after this many non-finite worlds")
    args = p.parse_args()
    import mujoco
    import numpy as np
    import torch

    from dhim.config import build_env_cfg, compose
    from dhim.envs.lunar_pronk import LunarPronkEnv

    cfg = build_env_cfg(compose(["device=cpu", *args.overrides]), num_envs=args.worlds)
    env = LunarPronkEnv(cfg, device="cpu", episode_extras="accumulate")
    s, g = env.sim, torch.Generator().manual_seed(1)
    seen: dict = {}
    own = s.bad_worlds

    def recording(max_speed):
        nonfinite, overflow = own(max_speed)
        seen["nonfinite"] = nonfinite.clone()
        return nonfinite, overflow

    s.bad_worlds = recording
    found = 0
    for t in range(args.steps):
        qpos, qvel = s.qpos.clone(), s.qvel.clone()
        xfrc, grav, fric = s.xfrc_applied.clone(), s.gravity.clone(), s.geom_friction.clone()
        a = torch.randn(args.worlds, 12, generator=g)
        env.step(a)
        for w in seen["nonfinite"].nonzero().flatten().tolist():
            m = s.mjm
            d = mujoco.MjData(m)
            d.qpos[:], d.qvel[:] = qpos[w].numpy(), qvel[w].numpy()
            d.ctrl[:] = (env.default_q + cfg.action_scale * a[w].clamp(-cfg.clip_actions, cfg.clip_actions)).numpy()
            m.opt.gravity[:] = grav[w % grav.shape[0]].numpy()
            if fric.dim() == 3:
                m.geom_friction[:] = fric[w].numpy()
            d.xfrc_applied[:] = xfrc[w].numpy()
            mujoco.mj_forward(m, d)
            name = lambda i: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or str(i)  # noqa: E731
            touching = sorted({(name(c.geom[0]) if c.geom[1] == s.terrain_geom else name(c.geom[1]), round(float(c.dist), 4))
                               for c in d.contact[: d.ncon]})
            for _ in range(cfg.sim.decimation):
                mujoco.mj_step(m, d)
            print(f"step {t} world {w}: upright {float(1 - 2 * (qpos[w, 4] ** 2 + qpos[w, 5] ** 2)):.2f}, "
                  f"max|qvel| {float(qvel[w].abs().max()):.1f}, contacts before {touching}; "
                  f"C engine after the same step: finite {bool(np.isfinite(d.qpos).all())}, max|qvel| {np.abs(d.qvel).max():.1f}",
                  flush=True)
            found += 1
        if found >= args.max:
            break
    print(f"{found} non-finite worlds in {t + 1} steps x {args.worlds} worlds ({' '.join(args.overrides) or 'defaults'})")


if __name__ == "__main__":
    main()
