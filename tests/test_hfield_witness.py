"""mujoco-warp's heightfield witness points (4.0.0 and 4.1.0), as fixed by dhim/sim/mjw_fixes.py,
on the CPU and, where there is one, on a CUDA device.

Without the fix (``DHIM_MJW_HFIELD_FIX=0 pytest tests/test_hfield_witness.py``) every test here
fails: the affine coordinates come out ~5 % off 80 m from the terrain's centre, and the A1
standing 3 cm deep there leaves at 27-150 m/s after one 5 ms step with contacts of 10-14 m
"penetration".

On a GPU host without pytest the same checks run as a script and print one JSON line per device:
``python tests/test_hfield_witness.py [--device cuda]`` (exit status 1 when a check fails).
"""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

try:  # the script form below runs without pytest (a GPU host's bare environment)
    import pytest
except ImportError:  # pragma: no cover
    pytest = None

import mujoco_warp as mjw
from mujoco_warp._src import collision_gjk

from dhim.sim import mjw_fixes
from dhim.sim import simulator as simulator_module
from dhim.sim.config import SimCfg
from dhim.sim.model import HeightField
from dhim.sim.simulator import Simulator

#: the feet 3 cm deep at the centre and ~81 m from it; the speed after one step must stay below
#: this (fixed: 0.07-0.31 m/s; unfixed: 27-150 m/s) and no contact may claim more than 6 cm
MAX_SPEED_MPS, MIN_DIST_M = 0.5, -0.06
FAR_XY = [(60.03, 60.01), (117.0, 116.98), (3.0, 3.04), (117.03, 2.99)]


def _cuda_usable() -> bool:
    return torch.cuda.is_available() and wp.get_cuda_device_count() > 0


if pytest is not None:
    DEVICES = ["cpu", pytest.param("cuda:0", marks=pytest.mark.skipif(not _cuda_usable(), reason="no CUDA device"))]
    parametrize_devices = pytest.mark.parametrize("device", DEVICES)
else:  # pragma: no cover
    def parametrize_devices(f):
        return f


def test_fixes_are_in_place():
    assert simulator_module.MJW_HFIELD_FIX, f"the fix is not in place: {simulator_module.MJW_HFIELD_FIX_STATUS}"
    assert collision_gjk._tri_affine_coord is mjw_fixes.tri_affine_coord_local
    assert collision_gjk._inflate is mjw_fixes.inflate_lower_end
    assert collision_gjk._epa_witness is mjw_fixes.epa_witness_lower_end


@wp.kernel
def _affine_kernel(tri: wp.array(dtype=wp.vec3), p: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    # the function mujoco-warp's kernels call now (resolved at build time, after the fix)
    out[i] = collision_gjk._tri_affine_coord(tri[3 * i], tri[3 * i + 1], tri[3 * i + 2], p[i])


def affine_coordinate_errors(device: str) -> np.ndarray:
    """A heightfield top triangle (0.1 m cell) at (-27.7, 51.3) m from the terrain's centre, as in
    the first blow-up caught (dhim-blowup-probe), at the far corner of a 100 x 180 m terrain and
    near the centre: the error of the coordinates of a point inside it, against float64."""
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
    tri = wp.array(np.array(tris, np.float32), dtype=wp.vec3, device=device)
    p = wp.array(np.array(pts, np.float32), dtype=wp.vec3, device=device)
    out = wp.zeros(len(pts), dtype=wp.vec3, device=device)
    wp.launch(_affine_kernel, dim=len(pts), inputs=[tri, p, out], device=device)
    return np.abs(out.numpy() - np.array(ref)).max(-1)


@parametrize_devices
def test_affine_coordinates_exact_far_from_the_heightfield_centre(device):
    err = affine_coordinate_errors(device)
    # float32 rounding of the inputs alone allows ~1e-4 here (|p| ~ 100 m, cell 0.1 m); the
    # unfixed function is off by 1e-2 - 1e-1
    assert (err < 2e-3).all(), err


def far_sim(device: str) -> Simulator:
    """A1 worlds on a flat 120 m x 120 m heightfield (0.1 m cells, prisms ~0.5 m tall as on the
    curriculum terrain), one 5 ms physics step per call, the GPU runs' fast contact settings."""
    h = np.zeros((1201, 1201), np.float32)
    h[0, 0] = -0.5
    cfg = SimCfg(decimation=1, use_graph=False, cone="pyramidal", impratio=1.0, foot_condim=3, iterations=15,
                 ls_iterations=10)
    return Simulator(cfg, len(FAR_XY), HeightField(h, 0.1), device)


def stand_feet_in(sim: Simulator, xy: list[tuple[float, float]], depth: float, yaw: float = 0.0) -> None:
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone()
    q[:, :2] = torch.tensor(xy, device=sim.device)
    q[:, 3:7] = torch.tensor([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], device=sim.device)
    mask = torch.ones(n, dtype=torch.bool, device=sim.device)
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))
    sole = sim.geom_xpos[:, sim.foot_geoms, 2].min(-1).values - float(sim.mjm.geom_size[sim.foot_geoms[0], 0])
    q[:, 2] -= sole + depth
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))


def feet_deep_in_far_from_the_centre(device: str) -> dict:
    """Feet 3 cm into the ground (the sphere centres 1 cm under it: mujoco-warp's EPA path) at
    the centre and 81 m from it, one 5 ms step: the trunks' speeds and the deepest contact."""
    sim = far_sim(device)
    stand_feet_in(sim, FAR_XY, depth=0.03)
    mjw.step(sim.m, sim.d)
    speed = sim.qvel[:, :3].norm(dim=-1).cpu()
    nc = int(sim.d.nacon.numpy()[0])
    return {"speed_after_one_step_mps": speed.tolist(),
            "min_contact_dist_m": float(sim.d.contact.dist.numpy()[:nc].min())}


@parametrize_devices
def test_feet_deep_in_far_from_the_centre_do_not_explode(device):
    """Unfixed: 27-150 m/s after one step (contacts of -10 to -14 m)."""
    out = feet_deep_in_far_from_the_centre(device)
    assert max(out["speed_after_one_step_mps"]) < MAX_SPEED_MPS, out
    # the feet: 3 cm + the 1 mm margin; the calves' lower ends 2.15 cm (the test below); unfixed:
    # -10 to -14 m
    assert out["min_contact_dist_m"] > MIN_DIST_M, out


def calf_contacts_of_feet_sunk_in(device: str) -> dict:
    """Feet 3 cm into the flat heightfield at the centre and far from it, facing +x and -x: the
    calves' lower capsules (r 1 cm, ending at the foot's centre, 2 cm above its sole) are 2 cm into
    the ground (mujoco-warp's EPA path). The deepest calf contact per world, as mujoco-warp's
    collision makes them (no step)."""
    sim = far_sim(device)
    calves = set(sim.geoms_by_class["calf"])
    deepest = []
    for yaw in (0.0, np.pi):
        stand_feet_in(sim, FAR_XY, depth=0.03, yaw=yaw)
        mjw.forward(sim.m, sim.d)
        nc = int(sim.d.nacon.numpy()[0])
        geom, dist, world = (sim.d.contact.geom.numpy()[:nc], sim.d.contact.dist.numpy()[:nc],
                             sim.d.contact.worldid.numpy()[:nc])
        for w in range(sim.nworld):
            d = [float(x) for g, x, wi in zip(geom, dist, world) if wi == w and (int(g[0]) in calves or int(g[1]) in calves)]
            deepest.append(min(d) if d else None)
    return {"calf_deepest_m": deepest}


@parametrize_devices
def test_a_capsule_on_the_heightfield_is_measured_from_its_lower_end(device):
    """mujoco-warp takes a capsule's deepest point along the witness position, i.e. the end farther
    from the terrain's centre: a calf 2 cm into the ground got a contact 4.5-6 cm deep measured from
    its upper end in half the worlds (normal down: it glued the hind legs to the ground in push-offs,
    docs/simulator.md). Fixed: every calf's from its lower end (2.15 cm)."""
    deepest = calf_contacts_of_feet_sunk_in(device)["calf_deepest_m"]
    assert all(d is not None for d in deepest), deepest  # every world's calves touch
    assert min(deepest) > -0.03, deepest  # unfixed: -0.045 to -0.058 in 3-4 of the 8


def main() -> int:  # pragma: no cover  (the script form: python tests/test_hfield_witness.py)
    import argparse
    import json

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", nargs="+", default=["cuda:0" if _cuda_usable() else "cpu"])
    args = p.parse_args()
    ok_all = True
    for device in args.device:
        device = "cuda:0" if device == "cuda" else device
        out = {"device": device, "card": torch.cuda.get_device_name(0) if device.startswith("cuda") else "cpu",
               "mujoco_warp": mjw_fixes.mujoco_warp_version(), "fix": simulator_module.MJW_HFIELD_FIX_STATUS.as_dict(),
               "rebound": collision_gjk._tri_affine_coord is mjw_fixes.tri_affine_coord_local,
               "affine_max_err": float(affine_coordinate_errors(device).max()),
               **feet_deep_in_far_from_the_centre(device), **calf_contacts_of_feet_sunk_in(device)}
        out["ok"] = bool(out["fix"]["applied"] and out["affine_max_err"] < 2e-3
                         and max(out["speed_after_one_step_mps"]) < MAX_SPEED_MPS
                         and out["min_contact_dist_m"] > MIN_DIST_M
                         and all(d is not None and d > -0.03 for d in out["calf_deepest_m"]))
        ok_all &= out["ok"]
        print(json.dumps(out), flush=True)
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
