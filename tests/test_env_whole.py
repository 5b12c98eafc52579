"""lunar_pronk as a whole (CPU, real mujoco-warp physics, a few worlds): what ``env.step``
returns against quantities recomputed in the test from the simulator's raw state (qpos, qvel,
subtree CoM, geom positions, actuator forces, ray casts) with the formulas written out here,
not with dhim.envs.rewards / math_utils. Covers the reward (gated and ungated), jump and
landing bookkeeping, the curriculum moving on real episode outcomes, friction DR, the
phase-triggered disturbance, tilt terminations, the critic observation and the step path's
freedom from host syncs."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from dhim.config import build_env_cfg, compose
from dhim.envs.lunar_pronk import OBS_DIM, LunarPronkEnv
from dhim.envs.scripted import ScriptedController

H_CMD, VX_CMD = 0.58, 0.3
#: fixed commands, no observation noise (observations are not under test here)
FIXED = [f"task.commands.vx_range_mps=[{VX_CMD},{VX_CMD}]", f"task.commands.h_cmd_range_m=[{H_CMD},{H_CMD}]",
         "task.obs.noise.enabled=false", "task.spawn.random_yaw=false"]


def make_env(*overrides: str, num_envs: int, terrain: str = "plane", **replace) -> LunarPronkEnv:
    cfg = compose([f"terrain={terrain}", "device=cpu", *overrides])
    ecfg = build_env_cfg(cfg, num_envs=num_envs)
    if replace:
        ecfg = dataclasses.replace(ecfg, **replace)
    return LunarPronkEnv(ecfg, device="cpu", episode_extras="accumulate")


# ------------------------------------------------------------------ independent kinematics
def rotation(q: torch.Tensor) -> torch.Tensor:
    """(N, 3, 3) rotation matrices (body -> world) of (w, x, y, z) unit quaternions."""
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def roll_pitch(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """ZYX Euler roll and pitch read off the rotation matrix: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r = rotation(q)
    return torch.atan2(r[:, 2, 1], r[:, 2, 2]), -torch.asin(r[:, 2, 0].clamp(-1, 1))


def quat_from_roll_pitch(roll: float, pitch: float) -> torch.Tensor:
    """q = q_y(pitch) * q_x(roll) (yaw 0), written out."""
    cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    return torch.tensor([cp * cr, cp * sr, sp * cr, -sp * sr])


def touching(env: LunarPronkEnv, foot_h: torch.Tensor) -> torch.Tensor:
    """A foot touches the plane: mujoco-warp makes a contact below the pair's margin, and the
    env counts it below contact_dist_threshold_m; the smaller of the two decides."""
    m = env.sim.mjm
    margin = max(float(m.geom_margin[env.sim.terrain_geom]), float(m.geom_margin[env.sim.foot_geoms[0]]))
    return foot_h < min(margin, env.sim.cfg.contact_dist_threshold_m)


def raw(env: LunarPronkEnv) -> dict[str, torch.Tensor]:
    """The quantities the task is defined on, from the simulator's raw state (plane: ground z = 0)."""
    s = env.sim
    q, v = s.qpos, s.qvel
    r = rotation(q[:, 3:7])
    roll, pitch = roll_pitch(q[:, 3:7])
    radius = float(s.mjm.geom_size[s.foot_geoms[0], 0])
    feet = s.geom_xpos[:, s.foot_geoms]
    return {
        "h": s.subtree_com[:, s.trunk_body, 2].clone(),  # CoM of the whole robot (the trunk is the root)
        "com": s.subtree_com[:, s.trunk_body].clone(),
        "v_z": v[:, 2].clone(),
        "v_body": torch.einsum("nji,nj->ni", r, v[:, 0:3]),  # R^T v
        "roll": roll, "pitch": pitch,
        "tilt_cos": r[:, 2, 2].clone(),  # cos of the angle between the trunk's z axis and vertical
        "foot_h": feet[..., 2] - radius,  # sphere bottoms above the plane
        "foot_xy": feet[..., :2].clone(),
        "tau": s.actuator_force.clone(),
        "qd": v[:, 6:18].clone(),
    }


# ------------------------------------------------------------------ 1. the reward R_t
#: weights unlike the defaults and unlike each other, so that a term reading the wrong weight shows:
#: the coefficients inside the formulas (reward.<key>) and the terms' outer weights (reward.scales.<term>)
W = {"k_v": 3.0, "c_torque": 2e-4, "c_action_rate": 0.03, "c_joint_vel": 1e-3, "delta_h_m": 0.04, "apex_sigma_m": 0.12,
     "k_z": 3.5, "w_f": 2.5, "w_h": 1.7}
S = {"velocity": 1.3, "regularization": 0.7, "peak": 9.0, "apex": 2.5, "takeoff": 1.2, "flight": 0.9, "land": 1.1,
     "termination": -3.0}
H_THR, H_STANCE, G_MOON, ALPHA = 0.36, 0.28, 1.62, 0.5


def hand_flight(contact: torch.Tensor, h: torch.Tensor, before: tuple) -> tuple[tuple, torch.Tensor]:
    """The jump rule written out: a flight is a run of steps with no foot on the ground; it is a
    jump that lands (counted, R_peak) at the first contact after >= 5 airborne steps if the CoM
    rose above h_thr during it. ``before`` = (airborne steps, flight apex, rose above h_thr)."""
    air, apex, high = before
    up = ~contact
    start = up & (air == 0)
    apex = torch.where(start, h, torch.where(up, torch.maximum(apex, h), apex))
    landed = contact & (air >= 5) & high
    high = torch.where(start, h > H_THR, high | (up & (h > H_THR)))
    air = torch.where(contact, torch.zeros_like(air), air + 1)
    return (air, apex, high), landed


def hand_reward(x: dict, a, a_prev, contact, before: tuple, gated: bool):
    """R_t of SPEC §4 (+ our dense apex term, paid only airborne: docs/task.md) for the post-step
    state ``x`` and foot contact ``contact``; returns (terms, flight state, gates)."""
    h, vz = x["h"], x["v_z"]
    v_thr = ALPHA * math.sqrt(2 * G_MOON * (H_CMD - H_STANCE))
    g = (h <= H_THR).float()
    up, down = (vz > v_thr).float(), (vz < -v_thr).float()
    if gated:
        w_to, w_fl, w_la = g * up, 1 - g, g * down
    else:
        w_to = w_fl = w_la = torch.ones_like(h)
    state, landed = hand_flight(contact, h, before)
    airborne = ~contact
    apex = state[1]
    ballistic = h + vz.clamp(min=0) ** 2 / (2 * G_MOON)
    pred = torch.where(airborne, torch.maximum(apex, ballistic), ballistic)
    reg = W["c_torque"] * (x["tau"] ** 2).sum(-1) + W["c_action_rate"] * ((a - a_prev) ** 2).sum(-1) \
        + W["c_joint_vel"] * (x["qd"] ** 2).sum(-1)
    terms = {
        "velocity": S["velocity"] * torch.exp(-W["k_v"] * (x["v_body"][:, 0] - VX_CMD) ** 2),
        "regularization": -S["regularization"] * reg,
        "peak": S["peak"] * ((apex - H_CMD).abs() <= W["delta_h_m"]).float() * landed.float(),
        "apex": S["apex"] * w_fl * airborne.float() * torch.exp(-(((pred - H_CMD) / W["apex_sigma_m"]) ** 2)),
        "takeoff": S["takeoff"] * w_to * torch.exp(-W["k_z"] * (vz - v_thr) ** 2),
        "flight": S["flight"] * w_fl * (-W["w_f"] * (x["roll"] ** 2 + x["pitch"] ** 2)),
        "land": S["land"] * w_la * (-vz ** 2 - W["w_h"] * x["foot_h"].clamp(min=0).amax(-1)),
    }
    return terms, state, (w_to, w_fl, w_la)


@pytest.mark.parametrize("reward", ["phase", "no_phase"])
def test_step_reward_equals_the_hand_computed_R_t_through_takeoff_flight_and_landing(reward):
    env = make_env(f"reward={reward}", "sim2real=none", *FIXED, *[f"reward.{k}={v}" for k, v in W.items()],
                   *[f"reward.scales.{k}={v}" for k, v in S.items()],
                   "task.domain_rand.friction_enabled=false", num_envs=3)
    gated = reward == "phase"
    for _ in range(30):  # settle on the ground
        env.step(torch.zeros(3, 12))
    assert env.foot_contact.any(-1).all()
    q, v = env.sim.qpos.clone(), env.sim.qvel.clone()
    com_off = float(env.sim.subtree_com[0, env.sim.trunk_body, 2] - q[0, 2])  # CoM below the base origin
    # world 0 near the ground, moving up fast (takeoff); world 1 in the air at h = 0.56 m rising
    # at 0.3 m/s, rolled and pitched (flight; its apex 0.588 is within delta_h of h_cmd);
    # world 2 with its feet 1 cm above the ground, falling at 1 m/s (landing)
    v[0, 2] = 0.8
    q[1, 2] = 0.56 - com_off
    q[1, 3:7] = quat_from_roll_pitch(0.15, -0.1)
    v[1, 2] = 0.3
    q[2, 2] += 0.01
    v[2, 2] = -1.0
    env.sim.set_state(q, v)
    a_prev = torch.zeros(3, 12)
    flight = (torch.zeros(3, dtype=torch.long), torch.zeros(3), torch.zeros(3, dtype=torch.bool))
    paid_peak = torch.zeros(3)
    covered = torch.zeros(3, 3)  # (world, gate) ever active
    for t in range(75):
        a = 0.3 * torch.sin(0.4 * t + torch.arange(36, dtype=torch.float32).view(3, 12))
        _, rew, dones, _ = env.step(a)
        assert not dones.any(), f"a world ended at step {t}"
        x = raw(env)
        # contact as the simulator reports it (its detection is tested against the geometry below)
        terms, flight, gates = hand_reward(x, a, a_prev, env.foot_contact.any(-1), flight, gated)
        for k, val in terms.items():
            torch.testing.assert_close(env.reward_terms[k], val, rtol=1e-4, atol=1e-5, msg=f"{k} at step {t}")
        torch.testing.assert_close(rew, sum(terms.values()), rtol=1e-4, atol=1e-5)
        if t == 0:  # the three states are where they were meant to be
            w_to, w_fl, w_la = gates
            if gated:
                assert w_to.tolist() == [1, 0, 0] and w_fl.tolist() == [0, 1, 0] and w_la.tolist() == [0, 0, 1]
            assert terms["takeoff"][0] > 0.5 and terms["flight"][1] < -0.05 and terms["land"][2] < -0.5
        covered += torch.stack(gates, -1)
        paid_peak += terms["peak"]
        a_prev = a
    # world 1 landed from an apex within delta_h: R_peak paid once; world 0 flew too high
    assert paid_peak.tolist() == [0.0, S["peak"], 0.0]
    assert (covered.sum(0) > 0).all()  # takeoff, flight and landing gates were each active at some step


# ------------------------------------------------------------------ 2. jumps and landings
def test_air_spawn_drop_is_no_jump_no_landing_and_unpaid_but_a_real_flight_lands_judged_by_roll_and_pitch():
    env = make_env("sim2real=none", *FIXED, "task.spawn.air_fraction=1.0", "task.spawn.xy_noise_m=0.0",
                   "task.domain_rand.friction_enabled=false", num_envs=3)
    assert env.jump_state.spawn.all()
    x0 = raw(env)
    assert torch.allclose(x0["h"], torch.full((3,), H_CMD), atol=0.02)  # spawned at the apex of a jump to h_cmd
    # the spawn's drop: ~0.63 s of free fall from 0.3 m under 1.62 m/s^2, then standing
    apex_paid = torch.zeros(3)
    flight_paid = torch.zeros(3)
    for t in range(60):
        _, _, dones, _ = env.step(torch.zeros(3, 12))
        assert not dones.any()
        apex_paid += env.reward_terms["apex"].abs()
        flight_paid += env.reward_terms["flight"].abs()
    assert raw(env)["h"].max() < H_THR and env.foot_contact.any(-1).all()  # it has landed
    assert env.jump_count.tolist() == [0, 0, 0]  # nor a landing: a landing is a jump's touchdown
    assert apex_paid.tolist() == [0, 0, 0]  # R_apex pays no spawn drop ...
    assert (flight_paid > 0).all()  # ... while the paper's flight term saw it (it is in the air: 1 - G = 1)
    assert not env.jump_state.spawn.any()

    # now a flight of the policy's: each world lifted to h_cmd from standing; world 1 rolled
    # 0.4 rad, world 2 pitched 0.35 rad (both beyond the 0.25 rad tolerance)
    q = env.sim.qpos.clone()
    q[:, 2] += H_CMD - raw(env)["h"]
    q[1, 3:7] = quat_from_roll_pitch(0.4, 0.0)
    q[2, 3:7] = quat_from_roll_pitch(0.0, 0.35)
    env.sim.set_state(q, torch.zeros_like(env.sim.qvel))
    # the env's contact flags come from the collision detection of the last physics substep,
    # i.e. of the state one substep (sim.timestep) before the step's final positions: look there
    sub_dt = env.cfg.sim.timestep_s
    touchdown_step = torch.full((3,), -1)
    rp_at_touchdown = torch.zeros(3, 2)
    airborne = torch.zeros(3, dtype=torch.long)
    apex_paid = torch.zeros(3)
    for t in range(60):
        _, _, dones, _ = env.step(torch.zeros(3, 12))
        assert not dones.any()
        x = raw(env)
        contact = touching(env, x["foot_h"] - sub_dt * env.sim.qvel[:, 2:3]).any(-1)
        first = contact & (touchdown_step < 0) & (airborne >= 5)
        touchdown_step = torch.where(first, torch.full_like(touchdown_step, t), touchdown_step)
        rp_at_touchdown[first] = torch.stack([x["roll"], x["pitch"]], -1)[first]
        airborne = torch.where(contact, torch.zeros_like(airborne), airborne + 1)
        apex_paid += env.reward_terms["apex"]
        # the env counts the jump (its landing) at the same step as the contact appears, never before
        torch.testing.assert_close(env.jump_count, (touchdown_step >= 0).float())
    assert (touchdown_step > 20).all()
    assert env.jump_count.tolist() == [1, 1, 1]  # a real flight above h_thr: a jump
    assert (apex_paid > 0).all()
    assert env.landing_successes.tolist() == [1, 0, 0]
    assert rp_at_touchdown[0].abs().max() < 0.05
    assert rp_at_touchdown[1, 0] > 0.3 and rp_at_touchdown[2, 1] > 0.3
    torch.testing.assert_close(env.touchdown_roll, rp_at_touchdown[:, 0], atol=1e-5, rtol=0)
    torch.testing.assert_close(env.touchdown_pitch, rp_at_touchdown[:, 1], atol=1e-5, rtol=0)


def test_rearing_on_the_hind_legs_is_no_flight_and_earns_no_apex():
    """CoM above h_thr with the hind feet on the ground: the paper's G alone calls it flight."""
    env = make_env("sim2real=none", *FIXED, "task.domain_rand.friction_enabled=false", num_envs=2)
    ctrl = ScriptedController(env, ["rear", "rear"])
    ctrl.reset(torch.ones(2, dtype=torch.bool))
    reared = torch.zeros(2)
    apex_paid_rearing = torch.zeros(2)
    for _ in range(250):
        _, _, dones, _ = env.step(ctrl())
        rearing = (raw(env)["h"] > H_THR) & env.foot_contact.any(-1) & ~dones
        reared += rearing.float()
        apex_paid_rearing += torch.where(rearing, env.reward_terms["apex"].abs(), torch.zeros(2))
        # a foot on the ground: no flight, so no touchdown can be counted at the next contact
        assert (env.jump_state.air_steps[rearing] == 0).all()
    assert (reared >= 10).all(), reared  # it does rear above h_thr
    assert apex_paid_rearing.tolist() == [0, 0]


def test_scripted_hops_are_counted_as_jumps_with_their_apex_and_landings():
    env = make_env("sim2real=none", *FIXED, "task.domain_rand.friction_enabled=false", num_envs=2)
    ctrl = ScriptedController(env, ["pronk", "pronk"])
    ctrl.reset(torch.ones(2, dtype=torch.bool))
    sub_dt = env.cfg.sim.timestep_s
    flight = (torch.zeros(2, dtype=torch.long), torch.zeros(2), torch.zeros(2, dtype=torch.bool))
    jumps, err, good = torch.zeros(2), torch.zeros(2), torch.zeros(2)
    for t in range(350):
        _, _, dones, _ = env.step(ctrl())
        assert not dones.any()
        x = raw(env)
        # foot contact from the geometry (as the last substep's collision detection saw it)
        contact = touching(env, x["foot_h"] - sub_dt * env.sim.qvel[:, 2:3]).any(-1)
        flight, landed = hand_flight(contact, x["h"], flight)
        jumps += landed.float()
        err += torch.where(landed, (flight[1] - H_CMD).abs(), torch.zeros(2))
        good += (landed & (x["roll"].abs() <= 0.25) & (x["pitch"].abs() <= 0.25)).float()
    assert (jumps >= 3).all(), jumps  # real hops
    assert env.jump_count.tolist() == jumps.tolist()  # every jump ends in a landing, and only jumps do
    torch.testing.assert_close(env.apex_err_sum, err, atol=1e-5, rtol=0)
    assert env.landing_successes.tolist() == good.tolist()


# ------------------------------------------------------------------ 3. the curriculum, in the env
def test_curriculum_promotes_a_world_that_pronks_and_demotes_one_that_stands_after_its_spawn_drop_or_falls():
    env = make_env("sim2real=none", *FIXED, "task.episode_length_s=4.0", "task.spawn.air_fraction=0.0", "terrain.num_rows=3", "terrain.num_cols=3",
                   "terrain.curriculum.promote_min_jumps=2",
                   "~terrain.proportions", "+terrain.proportions={pure_flat:1}", "task.domain_rand.friction_enabled=false",
                   num_envs=3, terrain="curriculum")
    cur = env.curriculum
    cur.levels[:] = 1
    # world 1 stands after dropping from the air (the spawn's drop: no jump, no landing)
    env.cfg.spawn.air_fraction = 1.0
    env._reset(torch.tensor([False, True, False]))
    env.cfg.spawn.air_fraction = 0.0
    assert env.jump_state.spawn.tolist() == [False, True, False]
    # world 2: upside down on the ground (falls at once); world 0 pronks
    q = env.sim.qpos.clone()
    q[2, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])
    q[2, 2] = float(env.sim.heights.height_at(q[2:3, :2])[0]) + 0.1
    env.sim.set_state(q, env.sim.qvel.clone())
    ctrl = ScriptedController(env, ["pronk", "stand", "stand"])
    ctrl.reset(torch.ones(3, dtype=torch.bool))
    _, _, dones, _ = env.step(ctrl())
    assert dones.tolist() == [False, False, True]
    assert cur.levels.tolist() == [1, 1, 0]  # demoted on a fall
    while True:
        _, _, dones, extras = env.step(ctrl())
        if dones[0]:
            break
    assert dones[:2].tolist() == [True, True] and extras["time_outs"][:2].tolist() == [True, True], (dones, extras, env.alive_steps, env.last_episode["jumps"])
    last = env.last_episode
    assert last["jumps"][0] >= 2 and last["landing_success"][0] >= 0.8
    assert last["jumps"][1] == 0  # the spawn's drop is no jump, so no landing
    assert torch.equal(last["landings"], last["jumps"])  # "landings": the jump count under its other name
    assert cur.levels[:2].tolist() == [2, 0]  # the pronk is promoted; standing is sent down
    # and it was respawned on its new patch: row 2 of its column, within the spawn noise
    origin = cur.patch_origins[2, cur.cols[0]]
    assert (env.sim.qpos[0, :2] - origin[:2]).abs().max() <= env.cfg.spawn.xy_noise_m + 1e-5


# ------------------------------------------------------------------ 4. friction, disturbance, tilt
def test_foot_friction_randomization_changes_how_far_the_feet_slip_under_the_same_push():
    env = make_env("sim2real=none", *FIXED, "task.domain_rand.friction_range=[0.05,1.25]", num_envs=8)
    mu = env.friction.clone()
    assert mu.unique().numel() == 8 and mu.min() >= 0.05 and mu.max() <= 1.25
    for g in env.sim.foot_geoms:  # the draw reached the simulator, per world
        torch.testing.assert_close(env.sim.geom_friction[:, g, 0], mu)
    torch.testing.assert_close(env.get_observations()["critic"][:, 45 + 3 + 1 + 1 + 3], mu)
    for _ in range(30):
        env.step(torch.zeros(8, 12))
    # every world in world 0's settled state, then the same push: 0.8 m/s forward
    q = env.sim.qpos[0:1].expand(8, -1).clone()
    v = env.sim.qvel[0:1].expand(8, -1).clone()
    v[:, 0] = 0.8
    env.sim.set_state(q, v, env.sim.qacc_warmstart[0:1].expand(8, -1).clone())
    feet0 = raw(env)["foot_xy"]
    base0 = env.sim.qpos[:, 0].clone()
    for _ in range(25):
        _, _, dones, _ = env.step(torch.zeros(8, 12))
    slip = (raw(env)["foot_xy"] - feet0).norm(dim=-1).mean(-1)
    base = env.sim.qpos[:, 0] - base0
    lo, hi = int(mu.argmin()), int(mu.argmax())
    assert slip[lo] > 1.8 * slip[hi] and slip[lo] > 0.1, (mu, slip)
    assert base[lo] > base[hi], (mu, base)
    # more friction, less slip, in the order of the eight draws (rank correlation)
    rank = lambda t: t.argsort().argsort().float()  # noqa: E731
    assert torch.corrcoef(torch.stack([rank(mu), rank(slip)]))[0, 1] < -0.95, (mu, slip)


def test_phase_triggered_pulse_pushes_the_right_trunk_and_changes_its_motion_against_a_twin():
    ov = [*FIXED, "task.domain_rand.friction_enabled=false"]
    env = make_env("sim2real=pd", "sim2real.disturbance.probability=1.0", *ov, num_envs=2)
    twin = make_env("sim2real=none", *ov, num_envs=2)
    for _ in range(30):
        env.step(torch.zeros(2, 12))
    q, v = env.sim.qpos.clone(), env.sim.qvel.clone()
    v[0, 2] = 1.5  # world 0 takes off; world 1 keeps standing
    state = (q, v, env.sim.qacc_warmstart.clone(), env.sim.ctrl.clone())
    env.sim.set_state(*state)
    twin.sim.set_state(*state)
    trunk = env.sim.trunk_body
    env.step(torch.zeros(2, 12))
    twin.step(torch.zeros(2, 12))
    assert env.entered_phase.tolist() == [True, False]
    n_steps = int(env.disturb_steps[0])
    f = -float(env.disturb_force[0, 2])
    lo, hi = env.cfg.sim2real.disturbance.force_range_n
    assert lo <= f <= hi and n_steps >= 1
    com_a, com_b = [raw(env)["com"]], [raw(twin)["com"]]
    for k in range(n_steps + 2):
        env.step(torch.zeros(2, 12))
        twin.step(torch.zeros(2, 12))
        xf = env.sim.xfrc_applied
        if k < n_steps:  # exactly on world 0's trunk, downward, for the drawn number of steps
            expect = torch.zeros_like(xf)
            expect[0, trunk, 2] = -f
            torch.testing.assert_close(xf, expect)
        else:
            assert xf.abs().sum() == 0
        assert twin.sim.xfrc_applied.abs().sum() == 0
        com_a.append(raw(env)["com"])
        com_b.append(raw(twin)["com"])
    # after the pulse: the CoM velocity differs from the twin's by the impulse over the mass
    # (the robot is in the air: gravity and internal forces are the same in both)
    mass = float(env.sim.mjm.body_subtreemass[trunk])
    dv = ((com_a[-1] - com_a[-2]) - (com_b[-1] - com_b[-2])) / env.dt
    assert dv[0, 2] == pytest.approx(-f * n_steps * env.dt / mass, rel=0.02)
    assert dv[0, :2].abs().max() < 1e-3
    torch.testing.assert_close(com_a[-1][1], com_b[-1][1])  # world 1: no pulse, same motion as its twin


def test_tilt_beyond_the_limit_terminates_without_any_contact_and_not_as_a_time_out():
    env = make_env("sim2real=none", *FIXED, "task.domain_rand.friction_enabled=false", num_envs=4)
    limit = env.cfg.termination.tilt_limit_rad
    q = env.sim.qpos.clone()
    q[:, 2] = 1.5  # high in the air, at rest: nothing can touch the ground this step
    for i, (r, p) in enumerate([(limit - 0.1, 0.0), (limit + 0.1, 0.0), (0.0, limit + 0.1), (0.0, limit - 0.1)]):
        q[i, 3:7] = quat_from_roll_pitch(r, p)
    env.sim.set_state(q, torch.zeros_like(env.sim.qvel))
    assert (env.sim.geom_xpos[:, env.sim.colliding_geoms, 2] > 1.0).all()
    tilt = torch.acos(raw(env)["tilt_cos"])
    assert ((tilt > limit).tolist()) == [False, True, True, False]
    _, _, dones, extras = env.step(torch.zeros(4, 12))
    assert dones.tolist() == [False, True, True, False]
    assert not extras["time_outs"].any() and env.last_episode["time_out"].sum() == 0
    assert not env.sim.geom_in_contact(env.sim.colliding_geoms)[[0, 3]].any()  # the survivors touch nothing


# ------------------------------------------------------------------ 5. the critic observation
def test_critic_observation_and_estimator_targets_match_independently_computed_quantities():
    env = make_env("sim2real=dr", *FIXED, "task.obs.noise.enabled=true", num_envs=3, terrain="curriculum")
    # d = 1 patches of the Perlin types (no flat spawn platform): a non-trivial height scan
    env.curriculum.levels[:] = env.curriculum.num_rows - 1
    types = torch.as_tensor(env.terrain_map.col_types)
    env.curriculum.cols[:] = torch.stack([torch.nonzero(types == t)[0, 0] for t in (2, 5, 8)])
    env.reset()
    g = torch.Generator().manual_seed(0)
    for _ in range(12):
        a = 0.5 * torch.randn(3, 12, generator=g)
        obs, _, dones, _ = env.step(a)
    assert not dones.any()
    s, oc, n = env.sim, env.cfg.obs, 3
    x = raw(env)
    r = rotation(s.qpos[:, 3:7])
    ground = lambda xy: s.ray_heights(xy).view(n, -1)  # noqa: E731  mujoco-warp ray casts
    com = x["com"]
    h = com[:, 2] - ground(com[:, None, :2])[:, 0]
    cmd = torch.stack([torch.full((n,), VX_CMD * oc.lin_vel_scale), torch.zeros(n), torch.full((n,), H_CMD)], -1)
    proprio = torch.cat([cmd, s.qvel[:, 3:6] * oc.ang_vel_scale, -r[:, 2, :],
                         s.qpos[:, 7:19] - torch.tensor(env.cfg.default_joint_pos),
                         s.qvel[:, 6:18] * oc.joint_vel_scale, a], -1)
    radius = float(s.mjm.geom_size[s.foot_geoms[0], 0])
    feet = s.geom_xpos[:, s.foot_geoms]
    foot_h = (feet[..., 2] - radius - ground(feet[..., :2])).clamp(-1, 1)
    # foot contacts read off the contact pool here (geom pair with the terrain, distance < threshold)
    contact = torch.zeros(n, 4, dtype=torch.bool)
    d = s.d
    for i in range(int(d.nacon.numpy()[0])):
        g1, g2 = (int(v) for v in d.contact.geom.numpy()[i])
        other = g2 if g1 == s.terrain_geom else g1
        if other in s.foot_geoms and float(d.contact.dist.numpy()[i]) < s.cfg.contact_dist_threshold_m:
            contact[int(d.contact.worldid.numpy()[i]), s.foot_geoms.index(other)] = True
    k = oc.scan_points
    ax = [(i - (k - 1) / 2) * oc.scan_spacing_m for i in range(k)]
    yaw = torch.atan2(r[:, 1, 0], r[:, 0, 0])
    pts = torch.tensor([[gx, gy] for gx in ax for gy in ax])  # row-major over (x, y)
    c, sn = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
    world_pts = com[:, None, :2] + torch.stack([c * pts[:, 0] - sn * pts[:, 1], sn * pts[:, 0] + c * pts[:, 1]], -1)
    scan = (com[:, 2:3] - ground(world_pts) - H_STANCE).clamp(-1, 1)
    gravity = -s.gravity[:, 2]
    assert gravity.unique().numel() == 3  # gravity DR: the critic must tell the worlds apart
    expected = torch.cat([
        proprio, x["v_body"] * oc.lin_vel_scale, h[:, None], (gravity / G_MOON)[:, None],
        torch.zeros(n, 3),  # no disturbance under sim2real=dr
        s.geom_friction[:, s.foot_geoms[0], 0:1], contact.float(), foot_h, scan], -1)
    critic = obs["critic"]
    assert critic.shape == (n, 45 + 3 + 1 + 1 + 3 + 1 + 4 + 4 + k * k)
    assert scan.std() > 0.01  # rough ground under the scan
    torch.testing.assert_close(critic, expected, atol=2e-4, rtol=1e-4)
    torch.testing.assert_close(obs["est_target"], torch.cat([x["v_body"], h[:, None]], -1), atol=2e-4, rtol=1e-4)
    # the actor sees o_t with noise, within the configured bound per entry
    bound = torch.zeros(OBS_DIM)
    nz = oc.noise
    bound[3:6], bound[6:9] = nz.ang_vel * oc.ang_vel_scale, nz.gravity
    bound[9:21], bound[21:33] = nz.joint_pos * oc.joint_pos_scale, nz.joint_vel * oc.joint_vel_scale
    diff = (obs["policy"] - proprio).abs()
    assert (diff <= bound * nz.level + 1e-4).all() and (diff[:, 3:33] > 0).float().mean() > 0.9


# ------------------------------------------------------------------ 6. no host sync on the step path
def test_env_step_makes_no_host_sync_call_through_resets_curriculum_and_disturbances():
    """What torch's sync debug mode checks on CUDA, on the CPU: every torch call of env.step,
    recorded under a TorchFunctionMode (dhim.utils.sync_check), while worlds time out, fall,
    respawn (some in the air), move on the curriculum and get pulses."""
    from dhim.utils.sync_check import HostSyncRecorder

    env = make_env("sim2real=dr_pd", "sim2real.disturbance.probability=1.0", "task.episode_length_s=0.8",
                   "task.spawn.air_fraction=1.0", num_envs=4, terrain="curriculum")
    g = torch.Generator().manual_seed(0)
    q = env.sim.qpos.clone()
    q[3, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # world 3 upside down: a fall in the first step
    env.sim.set_state(q, env.sim.qvel.clone())
    levels0 = env.curriculum.levels.clone()
    ends = torch.zeros(4)
    pulses = torch.zeros(4)
    with HostSyncRecorder() as rec:
        for _ in range(60):
            _, _, dones, extras = env.step(0.5 * torch.randn(4, 12, generator=g))
            ends = ends + dones.float()
            pulses = pulses + env.disturb_active.float()
    assert rec.events == [], rec.events[:5]
    # the recorded steps went through the paths that matter
    assert (ends >= 1).all() and pulses.sum() > 0 and not torch.equal(env.curriculum.levels, levels0)
    # and the recorder is not blind: a host read inside the curriculum update is caught
    update = env.curriculum.update

    def update_with_a_sync(done, *args):
        if done.any():  # bool() of a tensor: the host waits for the device
            pass
        return update(done, *args)

    env.curriculum.update = update_with_a_sync
    with HostSyncRecorder() as rec:
        env.step(torch.zeros(4, 12))
    assert len(rec.events) == 1 and "__bool__" in rec.events[0][0] and "update_with_a_sync" in rec.events[0][1]
