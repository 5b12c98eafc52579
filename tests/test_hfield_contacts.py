"""A foot on a heightfield touches its surface, as on the plane (dhim/sim/hfield_contacts.py).

MuJoCo collides a sphere with the prisms under a heightfield's triangles; near a prism's edge the
neighbouring prism's side gives a contact whose normal leans (on level ground: 36 % of the scripted
pronk's foot contacts more than 25 degrees). Here the same standing pose, feet sunk into level
ground at points on and near the cells' edges and diagonals, must give on the heightfield the
plane's contacts: one per foot, vertical, as deep; the calves' capsules (which touch when a foot
sinks > 1 cm) theirs from their ends. With ``hfield_surface_contacts=False`` (MuJoCo's contacts) the
first test's leaning normals are asserted, so the check is not vacuous.
"""

from __future__ import annotations

import mujoco_warp as mjw
import numpy as np
import pytest
import torch

from dhim.sim.config import SimCfg
from dhim.sim.model import HeightField
from dhim.sim.simulator import Simulator

#: trunk positions: on a grid vertex, near edges, on a diagonal, inside a cell; and yaws
XY = [(0.0, 0.0), (0.013, 0.091), (0.05, 0.05), (0.097, 0.004)]
YAW = [0.0, 0.7, 1.9, -2.6]
CONSTRAINT = 1


def level_heights(slope: float = 0.0) -> HeightField:
    """8 m x 8 m at 0.1 m cells, level at z = 0 (one corner 0.5 m down, far from the robots, so the
    prisms are as tall as on the curriculum terrain), or rising along x by ``slope``."""
    x = np.arange(81) * 0.1 - 4.0
    h = np.tile((slope * x)[:, None], (1, 81)).astype(np.float32)
    h[0, 0] -= 0.5
    return HeightField(h, 0.1, x0=-4.0, y0=-4.0)


def rough_heights() -> HeightField:
    """Level ground with +-1 cm of noise at every vertex: no cell is planar, so the diagonal each is
    split along matters (by up to ~1 cm)."""
    h = level_heights().heights_m.copy()
    h[1:, 1:] += np.random.default_rng(3).uniform(-0.01, 0.01, size=(80, 80)).astype(np.float32)
    return HeightField(h, 0.1, x0=-4.0, y0=-4.0)


@pytest.fixture(scope="module")
def sims():
    cfg, raw = SimCfg(use_graph=False), SimCfg(use_graph=False, hfield_surface_contacts=False)
    return {"plane": Simulator(cfg, len(XY), device="cpu"),
            "hfield": Simulator(cfg, len(XY), level_heights(), device="cpu"),
            "mujoco": Simulator(raw, len(XY), level_heights(), device="cpu"),
            "slope": Simulator(cfg, len(XY), level_heights(0.2), device="cpu"),
            "rough": Simulator(cfg, len(XY), rough_heights(), device="cpu"),
            "rough_mujoco": Simulator(raw, len(XY), rough_heights(), device="cpu")}


def stand(sim: Simulator, depth: float, ground=lambda x: 0.0 * x) -> None:
    """The stance pose at XY / YAW with the lowest foot's sole ``depth`` under the ground there."""
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone()
    q[:, :2] = torch.tensor(XY, device=sim.device)
    yaw = torch.tensor(YAW)
    q[:, 3:7] = torch.stack([torch.cos(yaw / 2), 0 * yaw, 0 * yaw, torch.sin(yaw / 2)], -1)
    mask = torch.ones(n, dtype=torch.bool)
    ctrl = sim.stance_ctrl_t.expand(n, -1)
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=ctrl)
    feet = sim.geom_xpos[:, sim.foot_geoms]
    sole = (feet[..., 2] - ground(feet[..., 0])).min(-1).values - float(sim.mjm.geom_size[sim.foot_geoms[0], 0])
    q[:, 2] -= sole + depth
    sim.reset_worlds(mask, q, torch.zeros_like(sim.qvel), ctrl=ctrl)
    mjw.forward(sim.m, sim.d)


def contacts(sim: Simulator, cls: str) -> dict[tuple[int, int], list[tuple[float, np.ndarray]]]:
    """(world, robot geom) -> [(dist, normal pointing from the ground to the robot)] of the
    constraint contacts of the class ``cls`` with the terrain."""
    geoms = set(sim.geoms_by_class[cls])
    c = sim.d.contact
    nc = int(sim.d.nacon.numpy()[0])
    out: dict = {}
    for g, dist, frame, w, t in zip(c.geom.numpy()[:nc], c.dist.numpy()[:nc], c.frame.numpy()[:nc],
                                    c.worldid.numpy()[:nc], c.type.numpy()[:nc]):
        g0, g1 = int(g[0]), int(g[1])
        if not (t & CONSTRAINT) or (g0 not in geoms and g1 not in geoms):
            continue
        n = frame[0] if g1 in geoms else -frame[0]
        out.setdefault((int(w), g1 if g1 in geoms else g0), []).append((float(dist), n))
    return out


def test_feet_on_a_level_heightfield_get_the_planes_contacts(sims):
    ref, got, raw = {}, {}, {}
    for name, store in (("plane", ref), ("hfield", got), ("mujoco", raw)):
        stand(sims[name], 0.015)
        store.update(contacts(sims[name], "foot"))
    assert len(ref) == 4 * len(XY)  # every foot touches the plane once
    for key, (plane_c,) in ((k, v) for k, v in ref.items()):
        assert key in got, f"foot {key} has no contact on the heightfield"
        assert len(got[key]) == 1, got[key]  # one, not one per prism
        dist, n = got[key][0]
        assert n[2] > 0.9999, n
        assert abs(dist - plane_c[0]) < 1e-4, (dist, plane_c[0])
    # MuJoCo's own contacts on the same ground: several per foot, some leaning
    normals = np.array([n for v in raw.values() for _, n in v])
    assert sum(len(v) for v in raw.values()) > len(raw), raw
    assert (normals[:, 2] < 0.9).any(), normals[:, 2]


def test_a_foot_on_a_slope_gets_the_slopes_normal(sims):
    """A level stance on ground rising 0.2 m per m along x, the lowest sole 1 cm under the ground."""
    sim = sims["slope"]
    stand(sim, 0.01, ground=lambda x: 0.2 * x)
    got = contacts(sim, "foot")
    assert {w for w, _ in got} == set(range(len(XY))), sorted(got)  # every world's lowest foot touches
    cos = 1.0 / np.sqrt(1.04)
    expect = np.array([-0.2, 0.0, 1.0]) * cos
    r = float(sim.mjm.geom_size[sim.foot_geoms[0], 0])
    for key, v in got.items():
        assert len(v) == 1, v
        assert np.abs(v[0][1] - expect).max() < 1e-3, (key, v[0][1])
    for w in range(len(XY)):
        deepest = min(v[0][0] for (wi, _), v in got.items() if wi == w)
        # the centre r - 1 cm above the ground vertically: (r - 1 cm) cos - r along the normal
        assert abs(deepest - ((r - 0.01) * cos - r)) < 2e-4, (w, deepest)


def test_sunk_calves_touch_from_their_ends_as_on_the_plane(sims):
    """Feet 3 cm deep: the calves' lower capsules (r 1 cm, ending at the feet's centres, 1 cm
    under the ground) touch 2 cm deep at their lower ends, vertically, on both grounds."""
    ref, got = {}, {}
    for name, store in (("plane", ref), ("hfield", got)):
        stand(sims[name], 0.03)
        store.update(contacts(sims[name], "calf"))
    assert ref, "no calf touches the plane"
    assert set(got) == set(ref), (sorted(got), sorted(ref))
    for key in ref:
        assert len(got[key]) <= 2, got[key]
        deepest_ref = min(d for d, _ in ref[key])
        deepest = min(d for d, _ in got[key])
        assert abs(deepest - deepest_ref) < 1e-3, (key, deepest, deepest_ref)
        assert all(n[2] > 0.9999 for _, n in got[key]), got[key]


def test_on_rough_ground_the_surface_is_mujocos_triangles(sims):
    """Where MuJoCo's deepest contact of a foot is its prism's top face (the normal of a triangle of
    the surface, not a side's), the surface contact is that one: the same normal, and the depth less
    mujoco-warp's constant offset (its heightfield contacts come out 1.5 mm deeper than the plane's,
    level ground below). Against the other diagonal of the cells, most feet would match none."""
    level, level_raw = {}, {}
    for name, store in (("hfield", level), ("mujoco", level_raw)):
        stand(sims[name], 0.01)
        store.update(contacts(sims[name], "foot"))
    offset = np.median([min(level_raw[k], key=lambda c: c[0])[0] - v[0][0] for k, v in level.items()])
    got, raw = {}, {}
    for name, store in (("rough", got), ("rough_mujoco", raw)):
        stand(sims[name], 0.01)
        store.update(contacts(sims[name], "foot"))
    matched = 0
    for key, v in got.items():
        assert len(v) == 1, v
        dist, n = v[0]
        deepest = min(raw.get(key, []), key=lambda c: c[0], default=None)
        if deepest is not None and np.abs(deepest[1] - n).max() < 1e-3:
            assert abs(deepest[0] - dist - offset) < 1e-4, (key, dist, deepest, offset)
            matched += 1
    assert len(got) >= len(XY), got  # every world touches
    assert matched >= 0.75 * len(got), (matched, len(got))
