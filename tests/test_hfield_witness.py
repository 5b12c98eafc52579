"""mujoco-warp 4.0.0's heightfield witness points, as fixed by dhim/sim/mjw_fixes.py (CPU).

Without the fix (``DHIM_MJW_HFIELD_FIX=0 pytest tests/test_hfield_witness.py``) every test here
fails: the affine coordinates come out ~5 % off 80 m from the terrain's centre, and the A1
standing 3 cm deep there leaves at 27-150 m/s after one 5 ms step with contacts of 10-14 m
"penetration".
"""

from __future__ import annotations

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import torch
import warp as wp
from mujoco_warp._src import collision_gjk

from dhim.sim import mjw_fixes
from dhim.sim import simulator as simulator_module
from dhim.sim.config import SimCfg
from dhim.sim.model import HeightField
from dhim.sim.simulator import Simulator


def test_fixes_are_in_place():
    assert simulator_module.MJW_HFIELD_FIX, "dhim.sim.mjw_fixes.apply() did not run or refused (see its warning)"
    assert collision_gjk._tri_affine_coord is mjw_fixes.tri_affine_coord_local


@wp.kernel
def _affine_kernel(tri: wp.array(dtype=wp.vec3), p: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    # the function mujoco-warp's kernels call now (resolved at build time, after the fix)
    out[i] = collision_gjk._tri_affine_coord(tri[3 * i], tri[3 * i + 1], tri[3 * i + 2], p[i])


def test_affine_coordinates_exact_far_from_the_heightfield_centre():
    """A heightfield top triangle (0.1 m cell) at (-27.7, 51.3) m from the terrain's centre, as in
    the first blow-up caught (dev/blowup_probe.py), and at the far corner of a 100 x 180 m
    terrain: the coordinates of a point inside it, against float64."""
    corners = [(-27.7, 51.3, 0.02), (49.9, 89.9, -0.31), (3.0, 4.0, 0.1)]
    tris, pts, ref = [], [], []
    for x, y, z in corners:
        a = np.array([x, y, z])
        b, c = a + [0.1, 0.0, 0.004], a + [0.0, 0.1, -0.003]
        lam = np.array([0.2, 0.3, 0.5])
        p = lam[0] * a + lam[1] * b + lam[2] * c + [0.0, 0.0, -0.012]  # 1.2 cm below the triangle
        tris += [a, b, c]
        pts.append(p)
        ref.append(lam)
    tri = wp.array(np.array(tris, np.float32), dtype=wp.vec3, device="cpu")
    p = wp.array(np.array(pts, np.float32), dtype=wp.vec3, device="cpu")
    out = wp.zeros(len(pts), dtype=wp.vec3, device="cpu")
    wp.launch(_affine_kernel, dim=len(pts), inputs=[tri, p, out], device="cpu")
    err = np.abs(out.numpy() - np.array(ref)).max(-1)
    # float32 rounding of the inputs alone allows ~1e-4 here (|p| ~ 100 m, cell 0.1 m); the
    # unfixed function is off by 1e-2 - 1e-1
    assert (err < 2e-3).all(), err


@pytest.fixture(scope="module")
def far_sim():
    """A1 worlds on a flat 120 m x 120 m heightfield (0.1 m cells, prisms ~0.5 m tall as on the
    curriculum terrain), one 5 ms physics step per call, the GPU runs' fast contact settings."""
    h = np.zeros((1201, 1201), np.float32)
    h[0, 0] = -0.5
    cfg = SimCfg(decimation=1, use_graph=False, cone="pyramidal", impratio=1.0, foot_condim=3, iterations=15,
                 ls_iterations=10)
    return Simulator(cfg, 4, HeightField(h, 0.1), "cpu")


def _stand_feet_in(sim: Simulator, xy: list[tuple[float, float]], depth: float) -> None:
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone()
    q[:, :2] = torch.tensor(xy)
    mask = torch.ones(n, dtype=torch.bool)
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))
    sole = sim.geom_xpos[:, sim.foot_geoms, 2].min(-1).values - float(sim.mjm.geom_size[sim.foot_geoms[0], 0])
    q[:, 2] -= sole + depth
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))


def test_feet_deep_in_far_from_the_centre_do_not_explode(far_sim):
    """Feet 3 cm into the ground (the sphere centres 1 cm under it: mujoco-warp's EPA path) at
    the centre and 81 m from it. Unfixed: 27-150 m/s after one step (contacts of -10 to -14 m)."""
    sim = far_sim
    _stand_feet_in(sim, [(60.03, 60.01), (117.0, 116.98), (3.0, 3.04), (117.03, 2.99)], depth=0.03)
    mjw.step(sim.m, sim.d)
    speed = sim.qvel[:, :3].norm(dim=-1)
    nc = int(sim.d.nacon.numpy()[0])
    dist = sim.d.contact.dist.numpy()[:nc]
    assert (speed < 0.5).all(), speed
    # the feet: 3 cm + the 1 mm margin; the calves: up to ~4.5 cm, measured from their upper end
    # (the capsule fault not fixed here, dhim/sim/mjw_fixes.py); unfixed: -10 to -14 m
    assert dist.min() > -0.06, dist.min()
