"""On a GPU: is the heightfield witness-point fix (dhim/sim/mjw_fixes.py) in place on CUDA, and
does the A1 standing 3 cm deep 81 m from a heightfield's centre stay put? (tests/test_hfield_witness.py
on the CUDA device; the GPU host has no pytest.)  python dev/cuda_fix_check.py [--device cuda]"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--device", default="cuda")
    args = p.parse_args()
    import mujoco_warp as mjw
    from mujoco_warp._src import collision_gjk

    from dhim.sim import mjw_fixes
    from dhim.sim import simulator as S
    from dhim.sim.config import SimCfg
    from dhim.sim.model import HeightField

    h = np.zeros((1201, 1201), np.float32)
    h[0, 0] = -0.5
    cfg = SimCfg(decimation=1, use_graph=False, cone="pyramidal", impratio=1.0, foot_condim=3, iterations=15,
                 ls_iterations=10)
    sim = S.Simulator(cfg, 4, HeightField(h, 0.1), args.device)
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone()
    q[:, :2] = torch.tensor([(60.03, 60.01), (117.0, 116.98), (3.0, 3.04), (117.03, 2.99)], device=sim.device)
    mask = torch.ones(n, dtype=torch.bool, device=sim.device)
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))
    sole = sim.geom_xpos[:, sim.foot_geoms, 2].min(-1).values - float(sim.mjm.geom_size[sim.foot_geoms[0], 0])
    q[:, 2] -= sole + 0.03
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))
    mjw.step(sim.m, sim.d)
    speed = sim.qvel[:, :3].norm(dim=-1).cpu().tolist()
    nc = int(sim.d.nacon.numpy()[0])
    out = {"device": sim.device, "card": torch.cuda.get_device_name(0) if torch.cuda.is_available() else "cpu",
           "fix_applied": bool(S.MJW_HFIELD_FIX),
           "rebound": collision_gjk._tri_affine_coord is mjw_fixes.tri_affine_coord_local,
           "speed_after_one_step_mps": speed, "min_contact_dist_m": float(sim.d.contact.dist.numpy()[:nc].min())}
    out["ok"] = out["fix_applied"] and max(speed) < 0.5 and out["min_contact_dist_m"] > -0.06
    print(json.dumps(out))


if __name__ == "__main__":
    main()
