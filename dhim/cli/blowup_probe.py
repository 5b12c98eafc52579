"""Catch physics blow-ups (non-finite or exploding worlds) in the act, and replay the step that
did it.

  dhim-blowup-probe --checkpoint ckpt.pt [--num-envs 64] [--steps 300] [--thr 5]
      [--set task.sim.terrain_collision_classes=[trunk,foot] ...] [--quiet] [--save states.pt]
  dhim-blowup-probe [--set task.sim.cone=pyramidal ...]      # no checkpoint: random actions

With ``--checkpoint``: the policy as training runs it (sampled actions, its own env config, air
spawns included; ``--set key=value`` changes keys of its config). Without: random actions
N(0, --action-std) on the default config (``--set``: Hydra overrides of it), the early-training
case. For every world whose trunk speed first jumps above ``--thr`` m/s, or that goes
non-finite, the policy step that did it is replayed substep by substep from the state recorded
before it, in a 1-world mujoco-warp simulator and in the C engine: contacts (geom, signed
distance, normal), solver iterations, qacc, actuator forces and the terrain cell.

Counts (world-steps with trunk speed > 5 / 10 m/s, non-finite) are taken after the physics of
each policy step, before any reset, so worlds that the env ends for being too fast count too.
CPU only (the replays read single worlds on the host). The states of the events go to
``--save`` (a torch file) for a bug report.
"""

from __future__ import annotations

import argparse
import sys


def terrain_at(env, xy) -> str:
    """The sub-terrain under ``xy`` and the largest vertex-to-vertex height step near it."""
    import numpy as np

    from dhim.terrain.config import TERRAIN_TYPES

    tm, tc = env.terrain_map, env.cfg.terrain
    if tm is None:
        return "plane"
    cell = tm.cell_size_m
    i, j = int(xy[0] / cell), int(xy[1] / cell)
    n, b = tc.cells_per_patch, tc.border_cells
    r, c = (i - b) // n, (j - b) // n
    h = tm.heights_m
    win = h[max(i - 2, 0): i + 3, max(j - 2, 0): j + 3]
    step = float(np.abs(np.diff(win, axis=0)).max(initial=0) if win.shape[0] > 1 else 0)
    step = max(step, float(np.abs(np.diff(win, axis=1)).max(initial=0)) if win.shape[1] > 1 else 0)
    if not (0 <= r < tc.num_rows and 0 <= c < tc.num_cols):
        return f"border (max height step between neighbouring vertices within 2 cells: {step * 100:.1f} cm)"
    return (f"{TERRAIN_TYPES[tm.col_types[c]]} d={tm.row_difficulty[r]:.2f} (row {r} col {c}); "
            f"max vertex-to-vertex step within 2 cells: {step * 100:.1f} cm")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dhim-blowup-probe", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", help="a run dir or a model_*.pt (default: random actions, default config)")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=300, help="policy steps (50 Hz)")
    p.add_argument("--terrain", help="a terrain preset (configs/terrain/) instead of the config's")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--thr", type=float, default=5.0, help="trunk speed [m/s] that counts as a blow-up")
    p.add_argument("--action-std", type=float, default=1.0, help="random actions' std (no checkpoint)")
    p.add_argument("--max-events", type=int, default=6, help="replay at most this many events")
    p.add_argument("--quiet", action="store_true", help="counts only, no replays")
    p.add_argument("--save", default=None, help="save the pre-step states of the events here")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    return p


def _setup(args):
    """(env, action function, resolved config) of the probe."""
    import torch

    if args.checkpoint:
        from dhim.inference import load_policy

        # the policy under its training conditions (air spawns included), with the --set overrides
        pol = load_policy(args.checkpoint, device="cpu", num_envs=args.num_envs, as_trained=True,
                          terrain=args.terrain, overrides=[f"seed={args.seed}", *args.set])
        actor = pol.actor
        torch.manual_seed(args.seed)  # the policy's action noise: the same actions for the same states
        return pol.env, (lambda obs: actor(obs, stochastic_output=True)), pol.config

    from dhim.config import build_env_cfg, compose
    from dhim.envs.lunar_pronk import LunarPronkEnv

    terrain = [f"terrain={args.terrain}"] if args.terrain else []
    cfg = compose(["device=cpu", f"seed={args.seed}", *terrain, *args.set])
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=args.num_envs), device="cpu", episode_extras="accumulate")
    g = torch.Generator().manual_seed(args.seed)
    return env, (lambda obs: args.action_std * torch.randn(env.num_envs, env.num_actions, generator=g)), cfg


def replay(env, pre: dict, w: int, post_speed: float, post_qpos, replay_sim, name) -> None:
    """Print the step of world ``w`` from ``pre`` substep by substep: mujoco-warp, then the C engine."""
    import mujoco
    import mujoco_warp as mjw
    import numpy as np

    s, r = env.sim, replay_sim
    r.set_state(pre["qpos"][w:w + 1], pre["qvel"][w:w + 1], pre["warm"][w:w + 1], pre["ctrl"][w:w + 1])
    fric = pre["fric"][w % pre["fric"].shape[0]]  # (ngeom, 3): per world when randomized, else shared
    r.gravity.copy_(pre["grav"][w % pre["grav"].shape[0]].view(1, 3))
    r.geom_friction.copy_(fric.view_as(r.geom_friction))
    xf = pre["xfrc"][w].clone()
    r.xfrc_applied.copy_(xf.unsqueeze(0))
    for k in range(s.decimation):
        mjw.step(r.m, r.d)
        geoms, dist, _ = r.active_contacts()
        fr = r.d.contact.frame.numpy()[: len(dist)]
        pos = r.d.contact.pos.numpy()[: len(dist)]
        qacc = r.d.qacc.numpy()[0]
        nefc = int(r.d.nefc.numpy()[0])
        efc_f = r.d.efc.force.numpy()[0, :nefc]
        print(f"  substep {k}: ncon {len(dist)}, nefc {nefc}, solver iters {int(r.d.solver_niter.numpy()[0])}, "
              f"max|qacc| lin {np.abs(qacc[:3]).max():.3g} joints {np.abs(qacc[6:]).max():.3g}, "
              f"max|act force| {np.abs(r.d.actuator_force.numpy()[0]).max():.1f}, max|efc force| "
              f"{np.abs(efc_f).max() if nefc else 0:.3g}, -> trunk speed {np.linalg.norm(r.d.qvel.numpy()[0, :3]):.2f}")
        for ci, (g, d) in enumerate(zip(geoms.tolist(), dist.tolist())):
            other = g[1] if g[0] == s.terrain_geom else g[0]
            nrm, p = fr[ci, 0], pos[ci]
            print(f"      {name(s.mjm, other)} d={d * 100:.1f}cm n=({nrm[0]:.2f},{nrm[1]:.2f},{nrm[2]:.2f}) "
                  f"p=({p[0]:.3f},{p[1]:.3f},{p[2]:.3f})")
    r.forward_kinematics()
    print(f"  replay after the step: speed {float(r.qvel[0, :3].norm()):.2f} (recorded {post_speed:.2f}); "
          f"max|qpos diff| {float((r.qpos[0] - post_qpos).abs().max()):.2g}")
    # the C engine from the same state
    m = s.mjm
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = pre["qpos"][w].numpy(), pre["qvel"][w].numpy(), pre["ctrl"][w].numpy()
    d.qacc_warmstart[:] = pre["warm"][w].numpy()
    grav0, fr0 = m.opt.gravity.copy(), m.geom_friction.copy()
    m.opt.gravity[:] = pre["grav"][w % pre["grav"].shape[0]].numpy()
    m.geom_friction[:] = fric.numpy()
    d.xfrc_applied[:] = xf.numpy()
    speeds = []
    for _ in range(s.decimation):
        mujoco.mj_step(m, d)
        speeds.append(f"{np.linalg.norm(d.qvel[:3]):.2f}")
    m.opt.gravity[:], m.geom_friction[:] = grav0, fr0
    print(f"  C engine, same step: finite {bool(np.isfinite(d.qpos).all())}, trunk speed per substep {speeds}; "
          "contacts at the end: " + ", ".join(
              f"{name(m, c.geom[1] if c.geom[0] == s.terrain_geom else c.geom[0])} {c.dist * 100:.1f}cm"
              for c in d.contact[: d.ncon]))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    from dataclasses import replace

    import mujoco
    import torch
    from omegaconf import OmegaConf

    from dhim.sim.simulator import Simulator

    env, act, cfg = _setup(args)
    s = env.sim
    n = env.num_envs
    print(f"sim: {OmegaConf.to_container(cfg.task.sim, resolve=True)}")
    post: dict = {}

    def record(sim):  # after every substep: after the last, the state before any reset
        post["qpos"], post["qvel"] = sim.qpos.clone(), sim.qvel.clone()
        post["xfrc"], post["ctrl"] = sim.xfrc_applied.clone(), sim.ctrl.clone()

    s.observe_substeps(record)
    name = lambda m, i: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(i)) or str(int(i))  # noqa: E731
    speeds, nonfinite, deep, deep_by = [], 0, 0, {}
    onsets = {5.0: 0, 10.0: 0}
    prev_sp = torch.zeros(n)
    prev_fast = torch.zeros(n, dtype=torch.bool)
    events, saved = 0, []
    replay_sim = None
    obs = env.get_observations()
    with torch.inference_mode():
        for t in range(args.steps):
            pre = {"qpos": s.qpos.clone(), "qvel": s.qvel.clone(), "warm": s.qacc_warmstart.clone(),
                   "grav": s.gravity.clone(), "fric": s.geom_friction.clone()}
            obs, _, dones, _ = env.step(act(obs))
            pre["ctrl"], pre["xfrc"] = post["ctrl"], post["xfrc"]  # what acted during this step
            q, v = post["qpos"], post["qvel"]
            fin = torch.isfinite(q).all(-1) & torch.isfinite(v).all(-1)
            nonfinite += int((~fin).sum())
            sp = torch.nan_to_num(v[:, :3].norm(dim=-1), 1e9, 1e9, 1e9)
            speeds.append(sp)
            for thr in onsets:  # a world crossing thr m/s from below (a new blow-up, not one that goes on)
                onsets[thr] += int(((sp > thr) & (prev_sp <= thr)).sum())
            prev_sp = torch.where(dones, torch.zeros_like(sp), sp)
            geoms, dist, _ = s.active_contacts()
            dmask = dist < -0.05  # contacts of the last substep deeper than 5 cm
            deep += int(dmask.sum())
            if dmask.any():
                g = geoms[dmask]
                other = torch.where(g[:, 0] == s.terrain_geom, g[:, 1], g[:, 0])
                for gid, dd in zip(other.tolist(), dist[dmask].tolist()):
                    k = name(s.mjm, gid).split("_", 1)[-1].rstrip("0123456789_") or name(s.mjm, gid)
                    deep_by.setdefault(k, []).append(dd)
            fast = (sp > args.thr) | ~fin
            onset = fast & ~prev_fast
            prev_fast = fast & ~dones
            if args.quiet:
                continue
            for w in onset.nonzero().flatten().tolist():
                if events >= args.max_events:
                    break
                events += 1
                saved.append({k: (x[w].clone() if x.dim() > 1 and x.shape[0] == n else x.clone())
                              for k, x in pre.items()} | {"t": t, "world": w})
                if replay_sim is None:
                    rc = replace(s.cfg, decimation=1, use_graph=False, nconmax=s.nconmax, njmax=s.njmax)
                    replay_sim = Simulator(rc, 1, s.terrain, "cpu")
                x0 = pre["qpos"][w]
                up = float(1 - 2 * (x0[4] ** 2 + x0[5] ** 2))
                print(f"\n=== t={t} world {w}: speed before {float(pre['qvel'][w, :3].norm()):.2f} m/s, after "
                      f"{float(sp[w]):.2f} m/s (max|qd| {float(v[w, 6:].abs().max()):.1f}, "
                      f"|w| {float(v[w, 3:6].norm()):.1f}); "
                      f"trunk z {float(x0[2]):.3f}, upright {up:.2f}, "
                      f"g {float(-pre['grav'][w % pre['grav'].shape[0], 2]):.2f}, "
                      f"xfrc {pre['xfrc'][w, s.trunk_body, :3].tolist()}")
                print(f"    terrain: {terrain_at(env, x0[:2].numpy())}")
                replay(env, pre, w, float(sp[w]), q[w], replay_sim, name)
    s.observe_substeps(None)
    sp = torch.stack(speeds)
    print(f"\n{n} worlds x {args.steps} steps = {sp.numel()} world-steps, seed {args.seed}, "
          f"{' '.join(args.set) or ('checkpoint settings' if args.checkpoint else 'default config')}"
          f"{'' if args.checkpoint else f', random actions N(0, {args.action_std:g})'}")
    q999 = float(torch.quantile(sp.flatten().clamp(max=1e3).double(), 0.999))
    print(f"trunk speed > 5 m/s: {int((sp > 5).sum())}, > 10 m/s: {int((sp > 10).sum())}, "
          f"> 50 m/s: {int((sp > 50).sum())}, non-finite: {nonfinite}; speed q0.999 {q999:.2f}")
    print(f"onsets (a world crossing from below): > 5 m/s {onsets[5.0]}, > 10 m/s {onsets[10.0]}; "
          f"contacts deeper than 5 cm at the policy steps' last substep: {deep} ("
          + ", ".join(f"{k} {len(v)}, deepest {min(v) * 100:.1f} cm" for k, v in sorted(deep_by.items())) + ")")
    if args.save:
        torch.save({"events": saved, "sim": OmegaConf.to_container(cfg.task.sim, resolve=True),
                    "heights_m": torch.as_tensor(s.terrain.heights_m) if s.terrain is not None else None,
                    "cell_size_m": s.terrain.cell_size_m if s.terrain is not None else None}, args.save)
        print(f"wrote {args.save} ({len(saved)} events)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
