"""The batched simulator against physics we can compute by hand (CPU, real mujoco-warp)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dhim.sim.config import SimCfg
from dhim.sim.model import HeightField, build_model
from dhim.sim.simulator import Simulator


def _stance(sim: Simulator, z_above_ground: float) -> torch.Tensor:
    q = sim.stance_qpos_t.expand(sim.nworld, -1).clone()
    q[:, 2] = sim.stance_qpos_t[2] + z_above_ground
    return q


def _reset_all(sim: Simulator, qpos: torch.Tensor) -> None:
    mask = torch.ones(sim.nworld, dtype=torch.bool)
    sim.reset_worlds(mask, qpos, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(sim.nworld, -1))


def _first_contact_time(sim: Simulator, max_steps: int) -> np.ndarray:
    t = np.full(sim.nworld, np.nan)
    for k in range(1, max_steps + 1):
        sim.step()
        c = sim.geom_in_contact(sim.foot_geoms).any(-1).numpy()
        for w in range(sim.nworld):
            if c[w] and np.isnan(t[w]):
                t[w] = k * sim.dt
        if not np.isnan(t).any():
            break
    return t


def test_drop_follows_ballistics_per_world_gravity(sim_plane):
    sim = sim_plane
    drop = 0.5  # feet start this far above the plane (+ the keyframe's exact touch height)
    _reset_all(sim, _stance(sim, drop))
    g = torch.tensor([1.62, 9.81, 1.62, 3.71])
    sim.gravity[:, 2] = -g
    com0 = sim.subtree_com[:, sim.trunk_body, 2].clone()
    # free flight: internal (PD) forces cannot move the CoM, which follows semi-implicit Euler
    # ballistics exactly: after n steps of h, z = z0 - g h^2 n (n + 1) / 2 (-> z0 - g t^2 / 2)
    steps = 5
    for _ in range(steps):
        sim.step()
    n, h = steps * sim.decimation, sim.cfg.timestep_s
    com = sim.subtree_com[:, sim.trunk_body, 2]
    expected = com0 - g * h * h * n * (n + 1) / 2
    assert torch.allclose(com, expected, atol=3e-5), (com, expected)
    assert torch.allclose(com, com0 - 0.5 * g * (n * h) ** 2, atol=3e-3)

    _reset_all(sim, _stance(sim, drop))
    t_meas = _first_contact_time(sim, 60)
    # contact within the foot margin: the fall height is `drop` (front feet touch at z = 0 in the keyframe)
    t_pred = np.sqrt(2 * drop / g.numpy())
    # contact is seen at the end of the policy step in which it happens; the collision pass of
    # a physics step sees the state before that step's integration (one substep, h, later)
    h = sim.cfg.timestep_s
    assert np.all((t_meas >= t_pred - h) & (t_meas <= t_pred + sim.dt + h)), (t_meas, t_pred)
    assert t_meas[1] < t_meas[0] and t_meas[3] < t_meas[0]  # 9.81 and 3.71 land sooner than 1.62
    assert t_meas[0] == t_meas[2]  # same gravity, same fall
    sim.gravity[:, 2] = -1.62


@pytest.mark.parametrize("fixture", ["sim_plane", "sim_rough"])
def test_pd_holds_stance_for_5s(fixture, request):
    sim = request.getfixturevalue(fixture)
    sim.gravity[:, 2] = -1.62
    q = _stance(sim, 0.01)
    q[:, 2] += sim.heights.height_at(q[:, :2])
    _reset_all(sim, q)
    trunk_geoms = sim.geoms_by_class["trunk"] + sim.geoms_by_class["thigh"]
    x0 = sim.qpos[:, :2].clone()
    for _ in range(int(round(5.0 / sim.dt))):
        sim.step(sim.stance_ctrl_t.expand(sim.nworld, -1))
        assert not sim.geom_in_contact(trunk_geoms).any()
    ground = sim.heights.height_at(sim.qpos[:, :2])
    height = sim.qpos[:, 2] - ground
    assert torch.all((height > 0.25) & (height < 0.31)), height
    # upright: trunk z axis within ~5 degrees of vertical; feet all on the ground; no drift
    w, x, y, z = sim.qpos[:, 3:7].unbind(-1)
    up_z = 1 - 2 * (x * x + y * y)
    assert torch.all(up_z > math.cos(math.radians(5)))
    assert sim.geom_in_contact(sim.foot_geoms).all()
    assert torch.all((sim.qpos[:, :2] - x0).norm(dim=-1) < 0.05)
    assert sim.qvel.abs().max() < 0.05


def test_masked_reset_and_forces_are_per_world(sim_plane):
    sim = sim_plane
    sim.gravity[:, 2] = -1.62
    _reset_all(sim, _stance(sim, 0.0))
    for _ in range(10):
        sim.step()
    before_q, before_v = sim.qpos.clone(), sim.qvel.clone()
    target = _stance(sim, 0.3)
    target[:, 0] = 5.0
    mask = torch.tensor([False, True, False, False])
    sim.reset_worlds(mask, target, torch.ones_like(sim.qvel) * 0.1)
    assert torch.equal(sim.qpos[1], target[1])
    assert torch.allclose(sim.qvel[1], torch.full_like(sim.qvel[1], 0.1))
    for w in (0, 2, 3):
        assert torch.equal(sim.qpos[w], before_q[w]) and torch.equal(sim.qvel[w], before_v[w])
    # kinematics follow the reset: world 1's trunk is at x = 5
    assert abs(float(sim.xpos[1, sim.trunk_body, 0]) - 5.0) < 1e-5

    # a lateral force on the trunk of world 2 moves only world 2
    _reset_all(sim, _stance(sim, 0.0))
    for _ in range(5):
        sim.step()
    y0 = sim.qpos[:, 1].clone()
    sim.xfrc_applied[2, sim.trunk_body, 1] = 30.0
    for _ in range(10):
        sim.step()
    sim.xfrc_applied.zero_()
    dy = (sim.qpos[:, 1] - y0).abs()
    assert dy[2] > 0.02
    assert torch.all(dy[[0, 1, 3]] < 1e-3), dy


def test_height_queries_match_the_array(sim_rough, rough_heights):
    sim, hf = sim_rough, rough_heights
    rng = np.random.default_rng(3)
    # at vertices the query returns the array value exactly
    i = rng.integers(0, hf.heights_m.shape[0], 50)
    j = rng.integers(0, hf.heights_m.shape[1], 50)
    xy = torch.tensor(np.stack([hf.x0 + i * hf.cell_size_m, hf.y0 + j * hf.cell_size_m], -1), dtype=torch.float32)
    assert torch.allclose(sim.heights.height_at(xy), torch.tensor(hf.heights_m[i, j]), atol=1e-6)
    # anywhere, the torch query and mujoco-warp's ray casts agree (same triangles)
    pts = torch.tensor(rng.uniform(-3.9, 3.9, (100, 2)), dtype=torch.float32)
    rays = sim.ray_heights(pts)
    assert torch.allclose(rays[0], sim.heights.height_at(pts), atol=2e-4)
    assert torch.allclose(rays[0, :50], torch.tensor(
        [float(sim.heights.height_at(p.view(1, 2))) for p in pts[:50]]), atol=2e-4)
    with pytest.raises(ValueError):
        HeightField(np.full((3, 3), np.nan, np.float32), 0.1)


def test_undersized_contact_buffer_is_reported():
    sim = Simulator(SimCfg(nconmax=1), nworld=4, device="cpu")
    for _ in range(3):
        sim.step()
    rep = sim.overflow_report()
    assert rep, "an undersized contact pool must set overflow flags"
    _, overflow = sim.bad_worlds()
    assert overflow.any()
    with pytest.warns(RuntimeWarning, match="overflow"):
        sim.check_overflow()
    # a reset clears the flags of the reset worlds only
    mask = torch.tensor([True, False, False, False])
    sim.reset_worlds(mask, sim.qpos.clone(), sim.qvel.clone())
    assert int(sim.overflow[0]) == 0


def test_model_options_and_collision_filter():
    cfg = SimCfg(cone="pyramidal", impratio=1.0, foot_condim=3, terrain_collision_classes=["foot", "trunk"])
    m = build_model(cfg)
    import mujoco

    assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and m.opt.impratio == 1.0
    thigh = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "FR_thigh_0")
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "FR_foot")
    assert m.geom_contype[thigh] == 0 and m.geom_conaffinity[thigh] == 0
    assert m.geom_condim[foot] == 3 and m.geom_conaffinity[foot] == 1
    # no two robot geoms can collide: every robot geom has contype 0
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    assert all(m.geom_contype[g] == 0 for g in robot)
    assert m.actuator_gainprm[0, 0] == 40.0 and m.actuator_biasprm[0, 2] == -1.0
    from dhim.utils.config import ConfigError, from_dict

    with pytest.raises(ConfigError, match="terrain_collision_classes"):
        from_dict(SimCfg, {"terrain_collision_classes": ["foot", "tail"]})
    with pytest.raises(ConfigError, match="sim.kpp"):
        from_dict(SimCfg, {"kpp": 3}, "sim")


def test_generated_terrain_reads_back_through_the_simulator():
    """The terrain generator's array is what the simulator's heightfield holds."""
    import dataclasses

    from dhim.terrain import TERRAIN_TYPES, TerrainCfg, generate_terrain

    cfg = dataclasses.replace(TerrainCfg(), num_rows=2, num_cols=len(TERRAIN_TYPES), border_m=2.0)
    tm = generate_terrain(cfg, seed=3)
    hf = HeightField(tm.heights_m, tm.cell_size_m)
    sim = Simulator(SimCfg(), nworld=1, terrain=hf, device="cpu")
    rng = np.random.default_rng(0)
    nx, ny = tm.heights_m.shape
    i, j = rng.integers(0, nx, 200), rng.integers(0, ny, 200)
    xy = torch.tensor(np.stack([i, j], -1) * tm.cell_size_m, dtype=torch.float32)
    want = torch.tensor(tm.heights_m[i, j])
    err_q = (sim.heights.height_at(xy) - want).abs().max()
    err_r = (sim.ray_heights(xy)[0] - want).abs().max()
    assert err_q < 1e-5 and err_r < 5e-5, (err_q, err_r)  # float32 coordinates
    # spawn points sit on the surface
    o = torch.tensor(tm.patch_origins.reshape(-1, 3))
    assert torch.allclose(sim.ray_heights(o[:, :2])[0], o[:, 2], atol=2e-4)


@pytest.mark.parametrize("device", [
    "cpu",
    pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")),
])
def test_two_simulators_in_one_process_step_as_if_alone(device):
    """Multirun jobs and evaluation during training build several simulators in one process:
    stepping two of them alternately (different nworld) gives each the trajectory it has alone,
    and building them leaves torch's current stream as it was."""
    if device == "cuda":
        before = torch.cuda.current_stream().cuda_stream
    sims = [Simulator(SimCfg(), nworld=n, device=device) for n in (3, 5)]
    if device == "cuda":
        assert torch.cuda.current_stream().cuda_stream == before
    steps = 12
    ctrls = []
    for i, s in enumerate(sims):
        g = torch.Generator().manual_seed(i)
        ctrls.append([(s.stance_ctrl_t.cpu() + 0.3 * torch.randn(s.nworld, 12, generator=g)).to(s.device)
                      for _ in range(steps)])

    def step(s, c, t):
        s.step(c[t])
        if t == steps // 2:  # a masked reset of world 0 mid-way (the kinematics graph)
            mask = torch.zeros(s.nworld, dtype=torch.bool, device=s.device)
            mask[0] = True
            s.reset_worlds(mask, s.stance_qpos_t.expand(s.nworld, -1), torch.zeros_like(s.qvel))
        return torch.cat([s.qpos, s.qvel, s.xpos.flatten(1)], -1).cpu()

    alone = []
    for s, c in zip(sims, ctrls):
        alone.append(torch.stack([step(s, c, t) for t in range(steps)]))
        s.reset_all()
    together = [[], []]
    for t in range(steps):
        for k, (s, c) in enumerate(zip(sims, ctrls)):
            together[k].append(step(s, c, t))
    for k in range(2):
        assert torch.isfinite(alone[k]).all()
        assert (alone[k][-1, :, :3] - alone[k][0, :, :3]).abs().max() > 1e-4  # they did move
        torch.testing.assert_close(torch.stack(together[k]), alone[k], rtol=0, atol=0)
    if device == "cuda":
        assert torch.cuda.current_stream().cuda_stream == before


def test_diagnostics_read_the_simulator_through_public_methods():
    """What the diagnostic commands (dhim-blowup-probe, dhim-contact-budget) read: an observer
    called after every physics substep with that substep's contacts current, the contact pool,
    and the buffer sizing rule whatever the config overrides."""
    sim = Simulator(SimCfg(njmax=500, nconmax=60), nworld=2, device="cpu")
    assert (sim.nconmax, sim.njmax) == (60, 500)  # the configured sizes are used ...
    ref = Simulator(SimCfg(), nworld=1, device="cpu")
    assert sim.default_buffer_sizes() == ref.default_buffer_sizes() == (ref.nconmax, ref.njmax)  # ... the rule is not
    assert ref.njmax == 236  # the documented default (48 contacts' rows + joint-limit and friction-loss rows)
    _reset_all(sim, _stance(sim, 0.0))
    seen = []
    sim.observe_substeps(lambda s: seen.append((s.qpos[:, 2].clone(), s.per_world_counts()[0].clone(),
                                                s.active_contacts())))
    sim.step()
    assert len(seen) == sim.decimation
    geoms, dist, world = seen[-1][2]
    n = geoms.shape[0]
    assert n > 0 and dist.shape == world.shape == (n,)  # standing: the feet touch the plane
    assert (geoms == sim.terrain_geom).any(-1).all() and set(world.tolist()) == {0, 1}
    assert torch.equal(torch.bincount(world, minlength=2), seen[-1][1])  # the per-world counts, by world
    assert set(geoms[(geoms != sim.terrain_geom)].tolist()) <= set(sim.colliding_geoms)
    assert n == sim.contact_counts()[0]
    sim.observe_substeps(None)
    sim.step()
    assert len(seen) == sim.decimation  # removed
