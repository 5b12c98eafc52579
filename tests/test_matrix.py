"""MATRIX, emulated: the digital-twin law (exact), the counterweight suspension, the cable's
slack, platform tilt and belt speed against real mujoco-warp physics on the CPU, the testbed
env, the Tables II-III protocol and its CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dhim.matrix import twin as T
from dhim.matrix.config import MatrixCfg, load_matrix_cfg

DX, DY = 0.3, 0.2


def heights_on_plane(a: float, b: float, c: float, center=(0.0, 0.0), yaw: float = 0.0, dx=DX, dy=DY) -> torch.Tensor:
    """F/B/L/R ray heights on the world plane z = a + b x + c y."""
    pts = T.ray_points(torch.tensor([center]), torch.tensor([yaw]), T.ray_offsets(dx, dy))[0].double()
    return (a + b * pts[:, 0] + c * pts[:, 1]).float().unsqueeze(0)


def law(h: torch.Tensor, dx=DX, dy=DY) -> tuple[float, float]:
    n = T.fit_normal(T.ray_offsets(dx, dy), h)
    phi, theta = T.tilt_from_normal(n)
    return float(phi), float(theta)


# ---------------------------------------------------------------- the law, exactly
@pytest.mark.parametrize("alpha_deg", [5.0, -12.0, 20.0])
def test_pitch_planes_give_their_pitch_with_sign(alpha_deg):
    """Terrain rising ahead by alpha (z = tan(alpha) x): theta = alpha (nose up), phi = 0."""
    a = math.radians(alpha_deg)
    phi, theta = law(heights_on_plane(0.3, math.tan(a), 0.0))
    assert theta == pytest.approx(a, abs=1e-6)
    assert phi == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("beta_deg", [7.0, -15.0])
def test_roll_planes_give_their_roll_with_sign(beta_deg):
    """Terrain rising to the right by beta (z = -tan(beta) y, y = left): phi = beta, theta = 0.
    n_y = sin(beta) > 0 for beta > 0, so phi = atan2(n_y, n_z) = beta."""
    b = math.radians(beta_deg)
    phi, theta = law(heights_on_plane(-0.1, 0.0, -math.tan(b)))
    assert phi == pytest.approx(b, abs=1e-6)
    assert theta == pytest.approx(0.0, abs=1e-7)


def test_combined_slope_matches_the_closed_form_and_yaw_frame():
    b, c = 0.25, -0.15  # z = b x + c y
    phi, theta = law(heights_on_plane(1.0, b, c, center=(3.0, -2.0)))
    # n = (-b, -c, 1)/|.|: phi = atan2(-c, 1), theta = atan2(b, sqrt(c^2 + 1))
    assert phi == pytest.approx(math.atan2(-c, 1.0), abs=1e-6)
    assert theta == pytest.approx(math.atan2(b, math.sqrt(c * c + 1.0)), abs=1e-6)
    # the rays are in the avatar's yaw frame: heading +y (yaw 90 deg) over z = b x, the terrain
    # rises to the avatar's right (world +x) and is level along its heading
    phi, theta = law(heights_on_plane(0.0, b, 0.0, yaw=math.pi / 2))
    assert phi == pytest.approx(math.atan(b), abs=1e-6)
    assert theta == pytest.approx(0.0, abs=1e-6)
    # heading -x (yaw 180 deg): the slope that rose ahead now falls ahead
    phi, theta = law(heights_on_plane(0.0, b, 0.0, yaw=math.pi))
    assert theta == pytest.approx(-math.atan(b), abs=1e-6) and phi == pytest.approx(0.0, abs=1e-6)


def test_flat_patch_gives_zero_tilt():
    h = torch.full((3, 4), 0.37)
    n = T.fit_normal(T.ray_offsets(DX, DY), h)
    phi, theta = T.tilt_from_normal(n)
    # a least-squares fit: exact in exact arithmetic, ~1e-17 off in floats (its rounding depends on
    # the CPU's BLAS kernels, so no bit pattern is asserted)
    torch.testing.assert_close(n, torch.tensor([[0.0, 0.0, 1.0]] * 3), rtol=0.0, atol=1e-6)
    torch.testing.assert_close(phi, torch.zeros_like(phi), rtol=0.0, atol=1e-6)
    torch.testing.assert_close(theta, torch.zeros_like(theta), rtol=0.0, atol=1e-6)


def test_heights_off_a_plane_give_the_least_squares_plane():
    off = T.ray_offsets(DX, DY)
    h = torch.tensor([[0.12, -0.03, 0.07, 0.01], [0.0, 0.0, 0.1, 0.0]])  # hF + hB != hL + hR: no plane fits
    coef = T.fit_plane(off, h)
    a_mat = np.c_[np.ones(4), off.numpy()]
    for i in range(2):
        ref = np.linalg.lstsq(a_mat, h[i].numpy().astype(np.float64), rcond=None)[0]
        np.testing.assert_allclose(coef[i].numpy(), ref, atol=1e-6)
        # the cross layout's closed form: a = mean, b = (hF - hB)/2dx, c = (hL - hR)/2dy
        hf, hb, hl, hr = h[i].tolist()
        np.testing.assert_allclose(coef[i].numpy(), [sum(h[i].tolist()) / 4, (hf - hb) / (2 * DX), (hl - hr) / (2 * DY)],
                                   atol=1e-6)
    resid = h - (torch.cat([torch.ones(4, 1), off], -1) @ coef.T).T
    assert resid.abs().max() > 1e-3  # it really was off-plane
    # N points with per-world offsets (the general path) agree with lstsq too
    g = torch.Generator().manual_seed(0)
    pts = torch.rand(2, 9, 2, generator=g) - 0.5
    hh = torch.rand(2, 9, generator=g)
    coef = T.fit_plane(pts, hh)
    for i in range(2):
        ref = np.linalg.lstsq(np.c_[np.ones(9), pts[i].numpy()], hh[i].numpy(), rcond=None)[0]
        np.testing.assert_allclose(coef[i].numpy(), ref, atol=1e-5)
    with pytest.raises(ValueError):
        T.plane_fit_matrix(torch.tensor([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))  # collinear rays


def test_tilt_angles_are_the_extrinsic_xy_rotation_that_levels_the_normal_and_the_platform_reproduces_it():
    g = torch.Generator().manual_seed(1)
    coef = (torch.rand(64, 3, generator=g) - 0.5) * torch.tensor([1.0, 0.8, 0.8])
    n = T.plane_normal(coef)
    phi, theta = T.tilt_from_normal(n)
    torch.testing.assert_close(T.normal_from_tilt(phi, theta), n, atol=1e-6, rtol=0)
    # R_y(theta) R_x(phi) n = e_z
    c, s = torch.cos(phi), torch.sin(phi)
    y1 = c * n[:, 1] - s * n[:, 2]
    z1 = s * n[:, 1] + c * n[:, 2]
    ct, st = torch.cos(theta), torch.sin(theta)
    x2 = ct * n[:, 0] + st * z1
    z2 = -st * n[:, 0] + ct * z1
    torch.testing.assert_close(torch.stack([x2, y1, z2], -1), torch.tensor([[0.0, 0.0, 1.0]]).expand(64, 3), atol=1e-6, rtol=0)
    # the platform quaternion's z axis is the terrain normal (the platform tilts like the terrain)
    from dhim.envs.math_utils import quat_rotate

    q = T.platform_quat(phi, theta)
    torch.testing.assert_close(quat_rotate(q, torch.tensor([[0.0, 0.0, 1.0]]).expand(64, 3)), n, atol=1e-6, rtol=0)


def test_counterweight_sizing():
    assert T.counterweight_mass(12.0, 9.81 / 6, 9.81) == pytest.approx(5.0)  # the paper's 5/12 m
    assert T.counterweight_mass(12.45) == pytest.approx(12.45 * (1 - 1.62 / 9.81) / 2)
    assert T.counterweight_mass(10.0, 9.81) == 0.0 and T.counterweight_mass(10.0, 0.0) == pytest.approx(5.0)
    m, g = 12.45, 1.62
    mcw = T.counterweight_mass(m, g)
    assert m * 9.81 - 2 * mcw * 9.81 == pytest.approx(m * g)  # 2:1 pulley: the pull is 2 m_cw g
    with pytest.raises(ValueError):
        T.counterweight_mass(12.0, 12.0)


def test_rate_limit():
    cur = torch.tensor([0.0, 0.5])
    out = T.rate_limit(cur, torch.tensor([1.0, 0.45]), 0.1)
    torch.testing.assert_close(out, torch.tensor([0.1, 0.45]))


# ---------------------------------------------------------------- the scene, real physics
N = 3


@pytest.fixture(scope="module")
def rig():
    from dhim.matrix.rig import MatrixRig
    from dhim.matrix.scene import MatrixScene
    from dhim.sim.config import SimCfg
    from dhim.sim.simulator import Simulator

    scene = MatrixScene(MatrixCfg())
    sim = Simulator(SimCfg(gravity_mps2=1.62), nworld=N, device="cpu", spec_hook=scene.spec_hook)  # the scene sets 9.81
    return MatrixRig(scene, sim)


def _stand(rig, tilt=None, speed=None):
    sim = rig.sim
    q = sim.stance_qpos_t.expand(N, -1).clone()
    v = torch.zeros_like(sim.qvel)
    rig.fill_reset(q, v)
    mask = torch.ones(N, dtype=torch.bool)
    rig.set_tilt(*(tilt if tilt is not None else (torch.zeros(N), torch.zeros(N))))
    rig.set_belt_speed(torch.zeros(N) if speed is None else speed)
    sim.reset_worlds(mask, q, v, sim.stance_ctrl_t.expand(N, -1))


def _step(rig, k=1):
    for _ in range(k):
        rig.apply_belt()
        rig.sim.step(rig.sim.stance_ctrl_t.expand(N, -1))


def _robot_com_z(sim):
    return sim.subtree_com[:, sim.trunk_body, 2].clone()


def _contact_fz(sim) -> torch.Tensor:
    """|sum of world-z contact forces| per world (mujoco-warp's contact_force)."""
    import mujoco_warp as mjw
    import warp as wp

    nacon = int(sim.d.nacon.numpy()[0])
    ids = wp.array(np.arange(nacon, dtype=np.int32), dtype=int)
    out = wp.zeros(nacon, dtype=wp.spatial_vector)
    mjw.contact_force(sim.m, sim.d, ids, True, out)
    f = wp.to_torch(out)[:, 2]
    w = wp.to_torch(sim.d.contact.worldid)[:nacon].long()
    return torch.zeros(N).index_add_(0, w, f).abs()


def test_scene_is_earth_gravity_with_the_sized_counterweight(rig):
    sim, sc = rig.sim, rig.scene
    torch.testing.assert_close(sim.gravity, torch.tensor([[0.0, 0.0, -9.81]]).expand(N, 3))
    cw_mass = float(sim.mjm.body_mass[rig.cw_body])
    assert cw_mass == pytest.approx(sc.robot_mass_kg * (1 - 1.62 / 9.81) / 2, rel=1e-6)
    assert sc.robot_mass_kg == pytest.approx(float(sim.mjm.body_subtreemass[sim.trunk_body]), rel=1e-9)
    # joint layout unchanged for the robot: free joint + 12 legs first, 12 actuators
    assert sim.mjm.nu == 12 and sim.joint_qposadr == list(range(7, 19))


def test_static_equilibrium_leaves_the_robot_at_lunar_weight(rig):
    """Frictionless pulley, robot standing still: the ground carries m * 1.62 and the cable
    pulls 2 m_cw g_earth, taut."""
    sim, sc = rig.sim, rig.scene
    fl = __import__("warp").to_torch(sim.m.dof_frictionloss)
    saved = fl[..., rig.cw_v].clone()
    fl[..., rig.cw_v] = 0.0
    try:
        _stand(rig)
        _step(rig, 100)  # 2 s
        z0 = _robot_com_z(sim)
        _step(rig, 5)
        m, g = sc.robot_mass_kg, 9.81
        f = rig.cable_force()
        assert torch.all(sim.qvel[:, :18].abs().amax(-1) < 5e-3), "robot not at rest"
        assert torch.all((_robot_com_z(sim) - z0).abs() < 1e-4)
        torch.testing.assert_close(f, torch.full((N,), 2 * sc.counterweight_kg * g), rtol=2e-3, atol=0)
        net = m * g - f  # net vertical force of gravity and cable on the robot
        torch.testing.assert_close(net, torch.full((N,), m * 1.62), rtol=1e-2, atol=0)
        torch.testing.assert_close(_contact_fz(sim), torch.full((N,), m * 1.62), rtol=2e-2, atol=0)
        assert torch.all(rig.cable_slack() < 0), "cable must be taut (stretched past L_max)"
        assert torch.all(rig.cable_slack() > -5e-3), "a few mm of elastic stretch, not more"
    finally:
        fl[..., rig.cw_v] = saved
    # with the pulley's dry friction F the counterweight sticks anywhere in 2 (m_cw g +- F)
    _stand(rig)
    _step(rig, 50)
    fr = rig.scene.cfg.suspension.pulley_friction_n
    f = rig.cable_force()
    assert torch.all(f >= 2 * (sc.counterweight_kg * 9.81 - fr) - 0.5) and torch.all(f <= 2 * (sc.counterweight_kg * 9.81 + fr) + 0.5)


def test_cable_goes_slack_when_the_trunk_is_lifted_faster_than_the_counterweight_can_follow(rig):
    sim, sc = rig.sim, rig.scene
    _stand(rig)
    _step(rig, 50)
    m = sc.robot_mass_kg
    lift = torch.tensor([0.0, 2.0, 1.2]) * m * 9.81  # world 0 control; 1: robot accelerates at +g; 2: at 0.2 g
    dt = sim.dt
    seen_f, seen_slack = [], []
    com_v, cw_v = [], []
    for k in range(40):
        on = k < 6  # a 0.12 s push
        sim.xfrc_applied[:, sim.trunk_body, 2] = lift if on else 0.0
        z_before = _robot_com_z(sim)
        _step(rig)
        com_v.append((_robot_com_z(sim) - z_before) / dt)
        cw_v.append(sim.qvel[:, rig.cw_v].clone())
        seen_f.append(rig.cable_force().clone())
        seen_slack.append(rig.cable_slack().clone())
    sim.xfrc_applied.zero_()
    f, slack = torch.stack(seen_f), torch.stack(seen_slack)
    # never pushes: no negative force ever, and exactly zero whenever the cable is slack
    assert torch.all(f >= 0.0)
    assert torch.all(f[slack > 1e-6] == 0.0)
    # world 1 (robot accelerating up at g, twice what a free-falling counterweight can follow
    # through the 2:1 block): slack during the push, zero tension
    assert torch.all(f[2:6, 1] == 0.0) and torch.all(slack[2:6, 1] > 0) and slack[5, 1] > slack[2, 1]
    # ... so the robot's CoM accelerates as the push and gravity alone say: a = F/m - g
    a_robot = (com_v[5][1] - com_v[2][1]) / (3 * dt)
    assert float(a_robot) == pytest.approx(2.0 * 9.81 - 9.81, rel=0.03)
    # ... and the counterweight falls freely (minus its friction), not faster than g
    mcw, fr, arm = sc.counterweight_kg, sc.cfg.suspension.pulley_friction_n, sc.cfg.suspension.pulley_inertia_kg
    a_cw = (cw_v[5][1] - cw_v[2][1]) / (3 * dt)
    assert float(a_cw) == pytest.approx(-(mcw * 9.81 - fr) / (mcw + arm), rel=0.03)
    # the cable re-tensions after the push (the robot falls back / the counterweight catches up)
    assert torch.any(f[10:, 1] > 0)
    # world 2 (a gentle 0.2 g lift the counterweight can follow): the cable stays taut
    assert torch.all(f[:, 2] > 0) and torch.all(f[:6, 2] < f[0, 0])
    # world 0 untouched: taut throughout
    assert torch.all(f[:, 0] > 0.9 * 2 * mcw * 9.81)


def test_platform_tilts_to_the_commanded_angles_and_the_belt_moves_at_the_commanded_speed(rig):
    sim = rig.sim
    phi = torch.tensor([0.0, 0.1, -0.2])
    theta = torch.tensor([0.0, -0.15, 0.2])
    speed = torch.tensor([0.5, 0.3, 0.7])
    _stand(rig, (phi, theta), speed)
    _step(rig, 3)
    n = rig.platform_normal()
    torch.testing.assert_close(n, T.normal_from_tilt(phi, theta), atol=1e-5, rtol=0)
    p2, t2 = T.tilt_from_normal(n)
    torch.testing.assert_close(p2, phi, atol=1e-5, rtol=0)
    torch.testing.assert_close(t2, theta, atol=1e-5, rtol=0)
    # the belt's surface moves along the tilted deck at the commanded speed, under load
    gid = rig.belt_geom
    x0 = sim.geom_xpos[:, gid].clone()
    k = 5
    _step(rig, k)
    v_belt = (sim.geom_xpos[:, gid] - x0) / (k * sim.dt)
    from dhim.envs.math_utils import quat_rotate

    ex = quat_rotate(rig.platform_quat(), torch.tensor([[1.0, 0.0, 0.0]]).expand(N, 3))
    torch.testing.assert_close(v_belt, -speed.unsqueeze(-1) * ex, atol=2e-3, rtol=0)
    torch.testing.assert_close(sim.qvel[:, rig.belt_v], -speed, atol=1e-3, rtol=0)
    # the belt drags the robot along: under lunar weight friction accelerates it at only
    # ~mu g_moon (~1.3 m/s^2) and the cable pulls it back toward the pulley, so the feet
    # first slip; on the 0.3 m/s belt they stick after ~0.3 s and ride at the belt's speed
    x_start = sim.qpos[:, 0].clone()
    _step(rig, 22)
    feet0 = sim.geom_xpos[:, sim.foot_geoms].clone()
    _step(rig, 3)
    v_feet = ((sim.geom_xpos[:, sim.foot_geoms] - feet0) / (3 * sim.dt))[..., 0]  # (N, 4) world x
    torch.testing.assert_close(v_feet[1], (-speed[1] * ex[1, 0]).expand(4), atol=0.03, rtol=0)
    assert torch.all(sim.qpos[:, 0] < x_start - 0.02)  # every robot carried backward
    assert torch.all(v_feet < 0.02)
    # slewing: the platform moves toward a new command at <= max_rate_dps
    step_max = math.radians(rig.cfg.platform.max_rate_dps) * sim.dt
    before = rig.tilt.clone()
    rig.slew_tilt(torch.full((N,), 0.4), torch.full((N,), -0.4), sim.dt)
    assert torch.all((rig.tilt - before).abs() <= step_max + 1e-7)
    assert torch.all((rig.tilt - before).abs().amax(-1) > 0.99 * step_max)
    # the belt wraps (endless) without moving the surface under the robot
    sim.qpos[:, rig.belt_q] = -rig.half_wrap - 0.05
    rig.apply_belt()
    assert torch.all(sim.qpos[:, rig.belt_q].abs() <= rig.half_wrap)


# ---------------------------------------------------------------- the testbed env
SLOPE_B, SLOPE_C = 0.2, 0.1  # the synthetic virtual scene: z = b x + c y


@pytest.fixture(scope="module")
def menv():
    from dhim.config import build_env_cfg, compose
    from dhim.matrix.env import MatrixEnv, Trials
    from dhim.matrix.virtual import VirtualTerrain
    from dhim.terrain import TerrainMap

    n_cells = 100
    x = np.arange(n_cells + 1) * 0.1
    h = (SLOPE_B * x[:, None] + SLOPE_C * x[None, :]).astype(np.float32)
    tm = TerrainMap(heights_m=h, cell_size_m=0.1, patch_origins=np.array([[[5.0, 5.0, 1.5]]], dtype=np.float32),
                    row_difficulty=np.array([0.0]), col_types=np.array([0]), size_m=(10.0, 10.0))
    flat = TerrainMap(heights_m=np.zeros_like(h), cell_size_m=0.1, patch_origins=np.array([[[5.0, 5.0, 0.0]]], dtype=np.float32),
                      row_difficulty=np.array([0.0]), col_types=np.array([0]), size_m=(10.0, 10.0))
    terrain = VirtualTerrain({"slope": tm, "flat": flat})
    trials = Trials(speed=torch.tensor([0.0, 0.0, 0.6]), h_cmd=torch.tensor([0.55, 0.55, 0.55]),
                    scene=torch.tensor([0, 1, 1]), start_xy=torch.tensor([[3.0, 4.0], [5.0, 5.0], [5.0, 5.0]]),
                    yaw=torch.zeros(3))
    ecfg = build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1)
    mcfg = load_matrix_cfg(None, {"protocol": {"duration_s": 4.0}})
    return MatrixEnv(ecfg, mcfg, trials, terrain, device="cpu")


def test_matrix_env_runs_the_policy_observations_and_the_twin_law(menv):
    from dhim.envs.lunar_pronk import OBS_DIM

    env = menv
    obs = env.get_observations()
    oc = env.cfg.obs
    assert obs["policy"].shape == (3, OBS_DIM)
    assert obs["short_hist"].shape == (3, oc.short_len * OBS_DIM) and obs["long_hist"].shape == (3, oc.long_len * OBS_DIM)
    # command slot: v_x^cmd = treadmill speed, h_cmd, scaled as in training (no noise on commands)
    torch.testing.assert_close(obs["policy"][:, 0], env.trials.speed * oc.lin_vel_scale)
    torch.testing.assert_close(obs["policy"][:, 2], env.trials.h_cmd * oc.h_cmd_scale)
    assert torch.all(env.sim.gravity[:, 2] == -9.81)
    zero = torch.zeros(3, 12)
    for _ in range(25):  # 0.5 s: the platform slews from level to the slope's tilt (~11 deg at 60 deg/s)
        obs, rew, dones, extras = env.step(zero)
    phi_exp = math.atan2(-SLOPE_C, 1.0)
    theta_exp = math.atan2(SLOPE_B, math.sqrt(1 + SLOPE_C ** 2))
    assert env.rig.tilt[0, 0].item() == pytest.approx(phi_exp, abs=1e-5)
    assert env.rig.tilt[0, 1].item() == pytest.approx(theta_exp, abs=1e-5)
    n_sim = env.rig.platform_normal()[0]
    torch.testing.assert_close(n_sim, T.plane_normal(torch.tensor([[0.0, SLOPE_B, SLOPE_C]]))[0], atol=1e-5, rtol=0)
    # flat scene: level (the twin's least-squares fit: zero to rounding, not bitwise on every CPU)
    torch.testing.assert_close(env.rig.tilt[1:], torch.zeros_like(env.rig.tilt[1:]), atol=1e-6, rtol=0)
    # fixed treadmill mode: the belt runs at the trial speed
    torch.testing.assert_close(-env.sim.qvel[:, env.rig.belt_v], env.trials.speed, atol=1e-3, rtol=0)
    # the cable holds the standing robot at ~lunar weight
    f = env.rig.cable_force()
    assert torch.all((f - env.scene.static_lift_n).abs() < 0.1 * env.scene.static_lift_n)
    # the robot standing on a moving belt is carried off it (or falls); standing still survives
    for _ in range(175):
        env.step(zero)
    res = env.trial_results()
    assert res["survival_s"][0] == pytest.approx(4.0) and res["survival_s"][1] == pytest.approx(4.0)
    assert res["reason"][0] == 1 and res["reason"][1] == 1  # time-out
    assert torch.equal(res["landings"], res["jumps"])  # matrix_trials.csv's "landings": the jump count
    assert res["survival_s"][2] < 4.0 and int(res["reason"][2]) in (2, 3, 4)
    assert res["cable_samples"][0] > 0 and res["lift_min_kg"][0] > 0  # taut while standing
    # avatar: a standing robot on a still belt stays put in the virtual world
    assert abs(float(res["avatar_distance_m"][1])) < 0.05
    # the logged episode statistics count the same seconds as the trials: worlds 0 and 1 timed
    # out at 4 s, world 2 fell at its trial survival (and runs a second episode since)
    ep = env.pop_episode_stats()
    t2 = float(res["survival_s"][2])
    assert ep["episode_s"] == pytest.approx((4.0 + 4.0 + t2) / 3, abs=1e-4)
    assert ep["survival_s"] == pytest.approx((4.0 + 4.0 + t2) / 3, abs=1e-4)
    assert ep["time_out"] == pytest.approx(2 / 3)


def test_checkpoint_policy_is_rebuilt_from_a_dhim_checkpoint(menv, tmp_path):
    """A runner's checkpoint (its config + weights) -> load_checkpoint_policy -> same actions."""
    from dhim.config import compose
    from dhim.matrix.evaluate import load_checkpoint_policy
    from dhim.train import make_runner

    cfg = compose(["terrain=plane", "device=cpu", "num_envs=3"])
    runner = make_runner(cfg, menv, log_dir=None, device="cpu")
    path = str(tmp_path / "model_0.pt")
    runner.save(path)
    pol = load_checkpoint_policy(path, menv)
    obs = menv.get_observations()
    with torch.inference_mode():
        runner.alg.eval_mode()
        ref = runner.alg.get_policy()(obs)
        got = pol(obs)
    torch.testing.assert_close(got, ref)
    assert got.shape == (3, 12) and torch.isfinite(got).all()


def test_protocol_cli_writes_tables_ii_and_iii(tmp_path):
    """The CLI end to end with the scripted stance policy: both tables, shared cells, files."""
    import csv

    from dhim.cli.matrix_eval import main

    out = tmp_path / "mx"
    rc = main(["--scripted", "zero", "--trials", "2", "--speeds", "0.0", "0.5", "--scenes", "mare_plains", "crater",
               "--duration", "0.6", "--device", "cpu", "--out", str(out), "--quiet"])
    assert rc == 0
    md = (out / "matrix_tables.md").read_text()
    assert "Table II" in md and "Table III" in md and "Crater Terrain" in md
    rows = list(csv.DictReader(open(out / "matrix_trials.csv")))
    # 2 speeds x 2 trials on mare plains (Tables II and III share them) + 2 x 2 on the crater
    assert len(rows) == 8
    assert {r["scene"] for r in rows} == {"mare_plains", "crater"}
    t2 = list(csv.DictReader(open(out / "table2.csv")))
    t3 = list(csv.DictReader(open(out / "table3.csv")))
    assert [r["policy"] for r in t2] == ["zero"] and [r["scene"] for r in t3] == ["mare_plains", "crater"]
    assert t2[0]["0_mean_s"] == t3[0]["0_mean_s"]  # the same trials
    assert float(t2[0]["0_mean_s"]) == pytest.approx(0.6)  # standing still on a still belt survives


def test_matrix_config_loads_and_rejects_unknown_keys():
    from dhim.utils.config import ConfigError

    cfg = load_matrix_cfg()
    assert cfg.protocol.speeds_mps == [0.3, 0.5, 0.7] and cfg.protocol.trials == 10
    assert cfg.protocol.scenes == ["mare_plains", "uneven_ground", "hilly", "crater"]
    with pytest.raises(ConfigError, match="suspension.pully"):
        load_matrix_cfg(None, {"suspension": {"pully": 1}})
    with pytest.raises(ConfigError, match="treadmill.mode"):
        load_matrix_cfg(None, {"treadmill": {"mode": "magic"}})
