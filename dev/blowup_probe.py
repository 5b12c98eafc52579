"""Catch physics blow-ups in the act: run a checkpoint's policy as training does (sampled
actions, its own env config), and for every world whose trunk speed first jumps above
``--thr`` m/s, replay the policy step that did it substep by substep, in a 1-world mujoco-warp
simulator and in the C engine, from the state recorded before the step; print the contacts
(geom, signed distance, normal), solver iterations, qacc, actuator forces and the terrain cell.

  python dev/blowup_probe.py --checkpoint ckpt.pt [--num-envs 64] [--steps 300] [--thr 5]
      [--set task.sim.terrain_collision_classes=[trunk,foot] ...] [--quiet] [--save states.pt]

Counts (world-steps with trunk speed > 5 / 10 m/s, non-finite) are taken after the physics of
each policy step, before any reset, so worlds that the env ends for being too fast count too.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
from omegaconf import OmegaConf


def terrain_at(env, xy) -> str:
    tm, tc = env.terrain_map, env.cfg.terrain
    if tm is None:
        return "plane"
    from dhim.terrain.config import TERRAIN_TYPES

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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--thr", type=float, default=5.0)
    p.add_argument("--max-events", type=int, default=6)
    p.add_argument("--quiet", action="store_true", help="counts only, no replays")
    p.add_argument("--save", default=None, help="save the pre-step states of the events here")
    p.add_argument("--set", nargs="*", default=[])
    args = p.parse_args()

    from dhim.eval.policy import load_policy
    from dhim.sim.simulator import Simulator

    # the policy under its training conditions (air spawns included), with the --set overrides
    pol = load_policy(args.checkpoint, device="cpu", num_envs=args.num_envs, as_trained=True,
                      overrides=[f"seed={args.seed}", *args.set])
    cfg, env, actor = pol.config, pol.env, pol.runner.alg.actor
    s = env.sim
    print(f"sim: {OmegaConf.to_container(cfg.task.sim, resolve=True)}")

    post: dict = {}
    own = s.bad_worlds

    def recording(max_speed):  # called after the physics, before resets
        post["qpos"], post["qvel"], post["xfrc"] = s.qpos.clone(), s.qvel.clone(), s.xfrc_applied.clone()
        return own(max_speed)

    s.bad_worlds = recording
    name = lambda m, i: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(i)) or str(int(i))
    speeds, nonfinite, deep, deep_by = [], 0, 0, {}
    onsets = {5.0: 0, 10.0: 0}
    prev_sp = torch.zeros(args.num_envs)
    prev_fast = torch.zeros(args.num_envs, dtype=torch.bool)
    events, saved = 0, []
    replay = None
    torch.manual_seed(args.seed)  # the policy's action noise: the same actions for the same states
    obs = env.get_observations()
    with torch.inference_mode():
        for t in range(args.steps):
            pre = {"qpos": s.qpos.clone(), "qvel": s.qvel.clone(), "warm": s.qacc_warmstart.clone(),
                   "grav": s.gravity.clone(), "fric": s.geom_friction.clone()}
            a = actor(obs, stochastic_output=True)
            obs, _, dones, _ = env.step(a)
            pre["ctrl"] = (env.default_q + env.cfg.action_scale * a.clamp(-env.cfg.clip_actions, env.cfg.clip_actions))
            pre["xfrc"] = post["xfrc"]  # the pulse applied during this step (written before the physics)
            q, v = post["qpos"], post["qvel"]
            fin = torch.isfinite(q).all(-1) & torch.isfinite(v).all(-1)
            nonfinite += int((~fin).sum())
            sp = torch.nan_to_num(v[:, :3].norm(dim=-1), 1e9, 1e9, 1e9)
            speeds.append(sp)
            for thr in onsets:  # a world crossing thr m/s from below (a new blow-up, not one that goes on)
                onsets[thr] += int(((sp > thr) & (prev_sp <= thr)).sum())
            prev_sp = torch.where(dones, torch.zeros_like(sp), sp)
            nc = int(s._nacon[0])
            dmask = s._con_dist[:nc] < -0.05  # contacts of the last substep deeper than 5 cm
            deep += int(dmask.sum())
            if dmask.any():
                g = s._con_geom[:nc][dmask].long()
                other = torch.where(g[:, 0] == s.terrain_geom, g[:, 1], g[:, 0])
                for gid, dd in zip(other.tolist(), s._con_dist[:nc][dmask].tolist()):
                    k = name(s.mjm, gid).split("_", 1)[-1].rstrip("0123456789_") or name(s.mjm, gid)
                    deep_by[k] = deep_by.get(k, []) + [dd]
            fast = (sp > args.thr) | ~fin
            onset = fast & ~prev_fast
            prev_fast = fast & ~dones
            if args.quiet:
                continue
            for w in onset.nonzero().flatten().tolist():
                if events >= args.max_events:
                    break
                events += 1
                saved.append({k: (x[w].clone() if x.dim() > 1 and x.shape[0] == args.num_envs else x.clone())
                              for k, x in pre.items()} | {"t": t, "world": w})
                if replay is None:
                    rc = replace(s.cfg, decimation=1, use_graph=False, nconmax=s.nconmax, njmax=s.njmax)
                    replay = Simulator(rc, 1, s.terrain, "cpu")
                r = replay
                r.set_state(pre["qpos"][w:w + 1], pre["qvel"][w:w + 1], pre["warm"][w:w + 1], pre["ctrl"][w:w + 1])
                r.gravity.copy_(pre["grav"][w:w + 1])
                r.geom_friction.copy_(pre["fric"][w:w + 1])
                xf = pre["xfrc"][w].clone()
                r.xfrc_applied.copy_(xf.unsqueeze(0))
                x0 = pre["qpos"][w]
                up = float(1 - 2 * (x0[4] ** 2 + x0[5] ** 2))
                print(f"\n=== t={t} world {w}: speed before {float(pre['qvel'][w, :3].norm()):.2f} m/s, after "
                      f"{float(sp[w]):.2f} m/s (max|qd| {float(v[w, 6:].abs().max()):.1f}, |w| {float(v[w, 3:6].norm()):.1f}); "
                      f"trunk z {float(x0[2]):.3f}, upright {up:.2f}, g {float(-pre['grav'][w % pre['grav'].shape[0], 2]):.2f}, "
                      f"xfrc {xf[s.trunk_body, :3].tolist()}")
                print(f"    terrain: {terrain_at(env, x0[:2].numpy())}")
                for k in range(s.decimation):
                    mjw.step(r.m, r.d)
                    nc = int(r.d.nacon.numpy()[0])
                    g = r.d.contact.geom.numpy()[:nc]
                    dist = r.d.contact.dist.numpy()[:nc]
                    fr = r.d.contact.frame.numpy()[:nc]
                    pos = r.d.contact.pos.numpy()[:nc]
                    con = []
                    for ci in range(nc):
                        other = g[ci, 1] if g[ci, 0] == s.terrain_geom else g[ci, 0]
                        con.append(f"{name(s.mjm, other)} d={dist[ci] * 100:.1f}cm n=({fr[ci, 0, 0]:.2f},{fr[ci, 0, 1]:.2f},{fr[ci, 0, 2]:.2f}) "
                                   f"p=({pos[ci, 0]:.3f},{pos[ci, 1]:.3f},{pos[ci, 2]:.3f})")
                    qacc = r.d.qacc.numpy()[0]
                    nefc = int(r.d.nefc.numpy()[0])
                    efc_f = r.d.efc.force.numpy()[0, :nefc]
                    print(f"  substep {k}: ncon {nc}, nefc {nefc}, solver iters {int(r.d.solver_niter.numpy()[0])}, "
                          f"max|qacc| lin {np.abs(qacc[:3]).max():.3g} joints {np.abs(qacc[6:]).max():.3g}, "
                          f"max|act force| {np.abs(r.d.actuator_force.numpy()[0]).max():.1f}, max|efc force| "
                          f"{np.abs(efc_f).max() if nefc else 0:.3g}, -> trunk speed {np.linalg.norm(r.d.qvel.numpy()[0, :3]):.2f}")
                    for c in con:
                        print(f"      {c}")
                mjw.kinematics(r.m, r.d)
                print(f"  replay after the step: speed {np.linalg.norm(r.d.qvel.numpy()[0, :3]):.2f} (recorded {float(sp[w]):.2f}); "
                      f"max|qpos diff| {np.abs(r.d.qpos.numpy()[0] - q[w].numpy()).max():.2g}")
                # the C engine from the same state
                m = s.mjm
                d = mujoco.MjData(m)
                d.qpos[:], d.qvel[:], d.ctrl[:] = pre["qpos"][w].numpy(), pre["qvel"][w].numpy(), pre["ctrl"][w].numpy()
                d.qacc_warmstart[:] = pre["warm"][w].numpy()
                m.opt.gravity[:] = pre["grav"][w % pre["grav"].shape[0]].numpy()
                fr0 = m.geom_friction.copy()
                m.geom_friction[:] = pre["fric"][w].numpy() if pre["fric"].dim() == 3 else pre["fric"].numpy()
                d.xfrc_applied[:] = xf.numpy()
                cs = []
                for k in range(s.decimation):
                    mujoco.mj_step(m, d)
                    cs.append(f"{np.linalg.norm(d.qvel[:3]):.2f}")
                m.geom_friction[:] = fr0
                print(f"  C engine, same step: trunk speed per substep {cs}; contacts at the end: "
                      + ", ".join(f"{name(m, c.geom[1] if c.geom[0] == s.terrain_geom else c.geom[0])} {c.dist * 100:.1f}cm" for c in d.contact[: d.ncon]))
    sp = torch.stack(speeds)
    n = sp.numel()
    print(f"\n{args.num_envs} worlds x {args.steps} steps = {n} world-steps, seed {args.seed}, {' '.join(args.set) or 'checkpoint settings'}")
    print(f"trunk speed > 5 m/s: {int((sp > 5).sum())}, > 10 m/s: {int((sp > 10).sum())}, > 50 m/s: {int((sp > 50).sum())}, "
          f"non-finite: {nonfinite}; speed q0.999 {float(torch.quantile(sp.flatten().clamp(max=1e3).double(), 0.999)):.2f}")
    print(f"onsets (a world crossing from below): > 5 m/s {onsets[5.0]}, > 10 m/s {onsets[10.0]}; contacts deeper than 5 cm "
          f"at the policy steps' last substep: {deep} ("
          + ", ".join(f"{k} {len(v)}, deepest {min(v) * 100:.1f} cm" for k, v in sorted(deep_by.items())) + ")")
    if args.save:
        torch.save({"events": saved, "sim": OmegaConf.to_container(cfg.task.sim, resolve=True),
                    "heights_m": torch.as_tensor(s.terrain.heights_m), "cell_size_m": s.terrain.cell_size_m}, args.save)


if __name__ == "__main__":
    main()
