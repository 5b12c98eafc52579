"""lunar_pronk: the reward against hand-computed values, histories, terminations, DR and
disturbances, and the rsl-rl VecEnv contract (CPU, real physics)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from dhim.config import build_env_cfg, compose
from dhim.envs import rewards
from dhim.envs.lunar_pronk import OBS_DIM, LunarPronkEnv


def make_env(*overrides: str, num_envs: int = 2, **replace) -> LunarPronkEnv:
    cfg = compose(["terrain=plane", "device=cpu", *overrides])
    ecfg = build_env_cfg(cfg, num_envs=num_envs)
    if replace:
        ecfg = dataclasses.replace(ecfg, **replace)
    return LunarPronkEnv(ecfg, device="cpu")


# ---------------------------------------------------------------- reward terms, by hand
def test_reward_terms_match_hand_computed_values():
    t = torch.tensor
    # v_thr = 0.5 sqrt(2 * 1.62 * (0.58 - 0.28)) = 0.5 * sqrt(0.972) = 0.492950...
    v_thr = rewards.takeoff_velocity_threshold(t([0.58]), 0.28, 1.62, 0.5)
    assert v_thr.item() == pytest.approx(0.5 * math.sqrt(2 * 1.62 * 0.30), rel=1e-6)
    assert rewards.takeoff_velocity_threshold(t([0.2]), 0.28, 1.62, 0.5).item() == 0.0  # below stance: no root of < 0
    assert rewards.velocity_tracking(t([0.5]), t([0.3]), 4.0).item() == pytest.approx(math.exp(-4 * 0.04))
    reg = rewards.regularization(t([[1.0, 2.0]]), t([[0.5, 0.0]]), t([[0.0, 1.0]]), t([[3.0, 0.0]]), 0.1, 0.01, 0.001)
    assert reg.item() == pytest.approx(0.1 * 5 + 0.01 * (0.25 + 1) + 0.001 * 9)
    assert rewards.takeoff_reward(t([1.0]), t([0.5]), 2.0).item() == pytest.approx(math.exp(-2 * 0.25))
    assert rewards.flight_reward(t([0.1]), t([-0.2]), 3.0).item() == pytest.approx(-3 * (0.01 + 0.04))
    landing = rewards.landing_reward(t([-0.8]), t([[0.01, 0.05, 0.02, 0.0]]), 2.0)
    assert landing.item() == pytest.approx(-0.64 - 2 * 0.05)


def test_gates_partition_takeoff_flight_landing():
    h_thr, v_thr = 0.36, torch.full((5,), 0.49)
    h = torch.tensor([0.50, 0.30, 0.30, 0.30, 0.50])
    v = torch.tensor([0.00, 0.80, -0.80, 0.10, 2.00])
    g, up, down = rewards.phase_indicators(h, v, h_thr, v_thr)
    w_to, w_fl, w_la = rewards.phase_weights(g, up, down)
    # above h_thr: only flight (even moving up fast); near ground: takeoff if v > v_thr,
    # landing if v < -v_thr, none in between
    assert w_to.tolist() == [0, 1, 0, 0, 0]
    assert w_fl.tolist() == [1, 0, 0, 0, 1]
    assert w_la.tolist() == [0, 0, 1, 0, 0]
    assert torch.all(w_to + w_fl + w_la <= 1)
    g_at_thr = rewards.phase_indicators(torch.tensor([0.36]), torch.tensor([0.0]), 0.36, torch.tensor([0.49]))[0]
    assert g_at_thr.item() == 1.0


def test_peak_bonus_is_paid_once_per_jump_and_only_within_tolerance():
    from dhim.envs.jumps import JumpState, jump_step

    h_thr, h_cmd, delta = 0.36, torch.tensor([0.58, 0.58]), 0.04
    # two worlds fly the same arc scaled to apexes 0.60 (hit) and 0.65 (miss); feet leave the
    # ground after the first sample and touch down at the last two
    arc = [0.30, 0.34, 0.40, 0.50, 0.57, 0.60, 0.58, 0.50, 0.40, 0.33, 0.30, 0.30]
    contact = [True] + [False] * 9 + [True, True]
    paid = torch.zeros(2)
    n_ended = torch.zeros(2)
    s = JumpState(torch.zeros(2, dtype=torch.long), torch.zeros(2), torch.zeros(2, dtype=torch.bool),
                  torch.zeros(2, dtype=torch.bool))
    for x, c in zip(arc, contact):
        h = torch.tensor([x, 0.30 + (x - 0.30) * (0.35 / 0.30)])
        s, ended = jump_step(s, h, torch.tensor([c, c]), h_thr, 5, torch)
        paid += rewards.peak_bonus(s.apex, h_cmd, delta, ended)
        n_ended += ended.float()
    assert n_ended.tolist() == [1, 1]
    assert s.apex[0].item() == pytest.approx(0.60) and s.apex[1].item() == pytest.approx(0.65)
    assert paid.tolist() == [1.0, 0.0]


def test_jump_rule_counts_only_real_flights():
    """A flight is >= 5 steps with no foot down that rises above h_thr, not the spawn's drop:
    rearing (CoM high, a foot down), a low hop and the spawn drop are no jump; torch and numpy
    (the C-MuJoCo runtime) run the same rule."""
    import numpy as np

    from dhim.envs.jumps import JumpState, jump_step

    h_thr = 0.36
    up, down = [0.45] * 8, [0.30]
    cases = {  # name: (heights, contacts, spawn drop, expected touchdowns)
        "jump": ([0.3] + up + down, [True] + [False] * 8 + [True], False, 1),
        "rear": ([0.3] + up + down, [True] * 10, False, 0),
        "low_hop": ([0.3] + [0.34] * 8 + down, [True] + [False] * 8 + [True], False, 0),
        "short": ([0.3] + [0.45] * 3 + down, [True] + [False] * 3 + [True], False, 0),
        "spawn_drop": (up + down, [False] * 8 + [True], True, 0),
    }
    for name, (hs, cs, spawn, expected) in cases.items():
        for xp in (torch, np):
            arr = (lambda v, **k: torch.tensor([v], **k)) if xp is torch else (lambda v, **k: np.asarray(v))
            s = JumpState(arr(0), arr(0.0), arr(False), arr(spawn))
            n = 0
            for h, c in zip(hs, cs):
                s, td = jump_step(s, arr(h), arr(c), h_thr, 5, xp)
                n += int(td.item() if xp is torch else td)
            assert n == expected, (name, xp.__name__, n)


# ---------------------------------------------------------------- the env
@pytest.fixture(scope="module")
def env():
    return make_env("sim2real=none", num_envs=2)


def test_observation_groups_and_shapes(env):
    obs = env.get_observations()
    assert obs["policy"].shape == (2, OBS_DIM)
    assert obs["short_hist"].shape == (2, 6 * OBS_DIM)
    assert obs["long_hist"].shape == (2, 15 * OBS_DIM)
    assert obs["est_target"].shape == (2, 4)
    assert obs["critic"].shape[1] > OBS_DIM
    # the values themselves, against quantities computed from the raw simulator state:
    # tests/test_env_whole.py::test_critic_observation_and_estimator_targets_match_independently_computed_quantities


def test_histories_hold_the_right_frames_and_only_the_current_episode(env):
    env.reset()
    frames = [env.get_observations()["policy"].clone()]
    for _ in range(50):
        obs, *_ = env.step(torch.zeros(2, 12))
        frames.append(obs["policy"].clone())
    obs = env.get_observations()
    t = len(frames) - 1
    short = obs["short_hist"].view(2, 6, OBS_DIM)
    long = obs["long_hist"].view(2, 15, OBS_DIM)
    assert torch.equal(short[:, -1], frames[t])
    for k in range(6):
        assert torch.equal(short[:, 5 - k], frames[t - k])
    for k in range(15):
        assert torch.equal(long[:, 14 - k], frames[t - 3 * k])
    # reset world 0 only: its windows hold its first frame 6 / 15 times, world 1 is untouched
    mask = torch.tensor([True, False])
    env._reset(mask)
    env._compute_obs(reset_mask=mask)
    obs = env.get_observations()
    first = obs["policy"][0]
    assert torch.equal(obs["short_hist"][0].view(6, OBS_DIM), first.expand(6, -1))
    assert torch.equal(obs["long_hist"][0].view(15, OBS_DIM), first.expand(15, -1))
    assert torch.equal(obs["short_hist"][1].view(6, OBS_DIM)[:-1], short[1, 1:])


def test_standing_still_times_out_at_20s_as_a_time_out(env):
    env.reset()
    n_steps = env.max_episode_length
    assert n_steps == int(round(20.0 / env.dt))
    for k in range(n_steps):
        obs, rew, dones, extras = env.step(torch.zeros(2, 12))
        if k < n_steps - 1:
            assert not dones.any(), f"fell at step {k}"
    assert dones.all() and extras["time_outs"].all()
    ep = extras["episode"]
    assert torch.allclose(ep["survival_s"], torch.full((2,), 20.0))
    assert torch.all(ep["time_out"] == 1.0)
    assert torch.isfinite(rew).all()
    assert env.episode_length_buf.eq(0).all()  # reset happened


def test_tilt_and_trunk_contact_terminate_without_time_out():
    env = make_env("sim2real=none", num_envs=2)
    q = env.sim.qpos.clone()
    q[1, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down, trunk on the ground
    q[1, 2] = 0.1
    env.sim.reset_worlds(torch.tensor([False, True]), q, torch.zeros_like(env.sim.qvel))
    _, _, dones, extras = env.step(torch.zeros(2, 12))
    assert dones.tolist() == [False, True]
    assert not extras["time_outs"].any()
    assert extras["episode"]["survival_s"].numel() == 1


def test_gravity_is_randomized_per_world_and_redrawn_at_reset():
    env = make_env("sim2real=dr", num_envs=8)
    lo, hi = env.cfg.sim2real.gravity.range_mps2
    g0 = env.gravity_mps2.clone()
    assert torch.all((g0 >= lo) & (g0 <= hi)) and g0.unique().numel() == 8
    assert torch.allclose(env.sim.gravity[:, 2], -g0)
    mask = torch.zeros(8, dtype=torch.bool)
    mask[[1, 5]] = True
    env._reset(mask)
    g1 = env.gravity_mps2
    assert torch.equal(g1[~mask], g0[~mask]) and not torch.any(g1[mask] == g0[mask])
    assert torch.allclose(env.sim.gravity[:, 2], -g1)
    # without DR every world has the nominal lunar gravity
    env2 = make_env("sim2real=none", num_envs=2)
    assert torch.allclose(env2.gravity_mps2, torch.full((2,), 1.62))


def test_disturbance_fires_exactly_when_a_world_enters_takeoff():
    env = make_env("sim2real=pd", "sim2real.disturbance.probability=1.0", num_envs=2)
    for _ in range(40):  # settle
        env.step(torch.zeros(2, 12))
    assert not (env.disturb_steps > 0).any()
    # world 0: near the ground, moving up faster than v_thr -> takeoff phase from the next step
    q, v = env.sim.qpos.clone(), env.sim.qvel.clone()
    v[0, 2] = 1.5
    env.sim.set_state(q, v)
    env.step(torch.zeros(2, 12))
    v_thr, g, up, down = env.phase()
    assert env.entered_phase.tolist() == [True, False]
    assert env.disturb_steps[0] >= 1 and env.disturb_steps[1] == 0
    f = env.disturb_force[0, 2].item()
    lo, hi = env.cfg.sim2real.disturbance.force_range_n
    assert -hi <= f <= -lo
    env.step(torch.zeros(2, 12))  # the pulse acts during this step, on world 0 only
    assert env.disturb_active.tolist() == [True, False]
    trunk = env.sim.trunk_body
    assert env.sim.xfrc_applied[1, trunk].abs().sum() == 0


def test_commands_come_from_the_configured_choices():
    env = make_env("sim2real=none", "task.commands.vx_choices_mps=[0.0,0.3,0.5,0.7]", num_envs=16)
    choices = torch.tensor([0.0, 0.3, 0.5, 0.7])
    assert torch.all((env.vx_cmd.unsqueeze(-1) - choices).abs().amin(-1) < 1e-6)
    lo, hi = env.cfg.commands.h_cmd_range_m
    assert torch.all((env.h_cmd >= lo) & (env.h_cmd <= hi))
    assert torch.allclose(env.get_observations()["critic"][:, 0], env.vx_cmd * 2.0)


def test_stock_rsl_rl_runner_runs_one_iteration_on_the_env():
    from rsl_rl.runners import OnPolicyRunner

    env = make_env("sim2real=dr_pd", num_envs=4)
    train_cfg = {
        "num_steps_per_env": 8, "save_interval": 10, "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2},
        "actor": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu",
                  "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0}},
        "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu"},
    }
    runner = OnPolicyRunner(env, train_cfg, log_dir=None, device="cpu")
    before = [p.clone() for p in runner.alg.actor.parameters()]
    runner.learn(1)
    after = list(runner.alg.actor.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(after, before))


def test_default_buffers_hold_random_motion_on_the_curriculum_terrain():
    """The auto-sized contact pool and row limits never overflow under flailing (a pool that
    misses the broadphase pairs flags every world at every step)."""
    cfg = compose(["terrain=curriculum", "device=cpu", "sim2real=dr_pd"])
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=8), device="cpu", episode_extras="accumulate")
    g = torch.Generator().manual_seed(0)
    for _ in range(60):
        env.step(torch.randn(8, 12, generator=g))
    stats = env.pop_episode_stats()
    assert stats["reset_overflow_worlds"] == 0 and stats["reset_nonfinite_worlds"] == 0
    assert not env.sim.overflow_report().get("BROADPHASE") and not env.sim.overflow_report().get("NARROWPHASE")


def test_sized_buffers_keep_their_margin_over_landings_on_the_hardest_patches():
    """The constraint rows are sized from the measured worst case (Simulator.default_buffer_sizes,
    dhim-contact-budget): worlds on the d = 1 patch of every terrain type, spawned in the
    air anywhere on the patch and pronking (real hops and landings, some falls), stay well
    inside them: no overflow, and at least 1.5x headroom over the most rows any world needed."""
    from dhim.envs.scripted import ScriptedController

    cfg = compose(["terrain=curriculum", "device=cpu", "sim2real=dr_pd", "task.spawn.air_fraction=1.0",
                   "task.spawn.xy_noise_m=3.5"])
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=18), device="cpu", episode_extras="accumulate")
    cur = env.curriculum
    types = torch.as_tensor(env.terrain_map.col_types)
    first_col = torch.stack([torch.nonzero(types == t)[0, 0] for t in range(int(types.max()) + 1)])
    assert first_col.numel() == 9
    cur.cols[:] = first_col.repeat_interleave(2)  # two worlds per type
    cur.levels[:] = cur.num_rows - 1
    env.reset()
    ctrl = ScriptedController(env, ["pronk"] * 18)
    ctrl.reset(torch.ones(18, dtype=torch.bool))
    max_con = torch.zeros(18, dtype=torch.long)
    max_rows = torch.zeros(18, dtype=torch.long)
    touched_down = torch.zeros(18, dtype=torch.bool)
    for _ in range(75):
        _, _, dones, _ = env.step(ctrl())
        con, rows = env.sim.per_world_counts()
        max_con, max_rows = torch.maximum(max_con, con), torch.maximum(max_rows, rows)
        # the spawn's drop ends at its touchdown (no jump, no landing for the stats, but an impact)
        touched_down |= ~env.jump_state.spawn
        ctrl.reset(dones)
    stats = env.pop_episode_stats()
    assert stats["reset_overflow_worlds"] == 0 and stats["reset_nonfinite_worlds"] == 0
    assert touched_down.float().mean() > 0.8 and max_con.max() >= 12  # multi-contact landings happened
    assert 1.5 * int(max_rows.max()) <= env.sim.njmax, (max_con.tolist(), max_rows.tolist(), env.sim.njmax)
    # and the sizing keeps 1.5x over the worst the measurement found (a fall: 137 rows default, 141 with
    # the fast pyramidal settings), for both settings
    assert env.sim.njmax >= 1.5 * 141
    fast = dataclasses.replace(env.cfg.sim, cone="pyramidal", foot_condim=3, impratio=1.0)
    assert LunarPronkEnv(dataclasses.replace(build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1),
                                             sim=fast), device="cpu").sim.njmax >= 1.5 * 141


def test_spawn_puts_no_foot_inside_the_ground_on_the_hardest_patches():
    """Worlds spawn above the highest terrain under the CoM and the four feet: on the d = 1
    patch of every terrain type, anywhere on the patch, with random yaw, no foot sphere starts
    more than 2 mm inside the heightfield (before: the CoM's height only, feet up to 11 mm in
    at levels 0-3 and deeper on steep, bumpy patches). Checked against the simulator's own foot
    positions and ray casts of the terrain around each foot, not the env's height query."""
    cfg = compose(["terrain=curriculum", "device=cpu", "sim2real=none", "task.spawn.xy_noise_m=3.5"])
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=36), device="cpu", episode_extras="accumulate")
    cur = env.curriculum
    types = torch.as_tensor(env.terrain_map.col_types)
    first_col = torch.stack([torch.nonzero(types == t)[0, 0] for t in range(int(types.max()) + 1)])
    cur.cols[:] = first_col.repeat_interleave(4)  # four worlds per type
    cur.levels[:] = cur.num_rows - 1
    worst = []
    for _ in range(3):  # three random spawns per world
        env.reset()
        s = env.sim
        feet = s.geom_xpos[:, env.foot_geoms]  # (N, 4, 3)
        r = env.foot_radius
        # terrain under each foot sphere: rays at its centre and on a ring of its radius
        ang = torch.arange(8) * (math.pi / 4)
        ring = torch.stack([torch.cos(ang), torch.sin(ang)], -1) * r
        pts = torch.cat([feet[..., None, :2], feet[..., None, :2] + ring], 2)  # (N, 4, 9, 2)
        ground = s.ray_heights(pts.reshape(env.num_envs, -1, 2)).reshape(env.num_envs, 4, 9)
        depth = ground.amax(-1) - (feet[..., 2] - r)  # > 0: inside the ground
        worst.append(depth.amax(-1))
    worst = torch.stack(worst).amax(0)
    assert torch.isfinite(worst).all()
    assert worst.max() < 0.002, worst.view(9, 4)


def test_the_env_package_names_its_modules_plainly():
    """No one-letter module aliases (``rewards as R``) in dhim/envs/: a reader greps for the name."""
    import re
    from pathlib import Path

    import dhim.envs.lunar_pronk as env_module

    for path in Path(env_module.__file__).parent.glob("*.py"):
        assert not re.search(r"^\s*(from\s+\S+\s+)?import\s+\S+\s+as\s+[A-Z]\b", path.read_text(), re.M), path.name


def test_failed_landings_are_counted_by_their_cause():
    """Pronking on the plane under dr_pd (some landings fail): the env counts each landing beyond the
    tolerance by its cause exactly as its touchdown attitude says, per world and episode; every failed
    landing has a cause; and the evaluation's shares are those counts per landing."""
    from dhim.envs.jumps import LANDING_FAILS, landing_fail_summary
    from dhim.envs.scripted import ScriptedController

    n = 16
    env = make_env("sim2real=dr_pd", num_envs=n)
    env.reset()
    ctrl = ScriptedController(env, ["pronk_fwd"] * n)
    ctrl.reset(torch.ones(n, dtype=torch.bool))
    tol = env.cfg.landing.roll_pitch_tol_rad
    mine = {k: torch.zeros(n) for k in LANDING_FAILS}
    failed_seen = 0.0
    with torch.inference_mode():
        for _ in range(500):
            _, _, dones, _ = env.step(ctrl())
            ctrl.reset(dones)
            td, roll, pitch = env.last_jump_ended, env.touchdown_roll, env.touchdown_pitch
            mine["landings_nose_up"] += (td & (pitch < -tol)).float()
            mine["landings_nose_down"] += (td & (pitch > tol)).float()
            mine["landings_rolled"] += (td & (roll.abs() > tol)).float()
            failed_seen += float((td & ((roll.abs() > tol) | (pitch.abs() > tol))).sum())
            for k in mine:
                mine[k] = torch.where(dones, torch.zeros_like(mine[k]), mine[k])
    assert failed_seen > 0, "no landing failed: the test saw nothing to count"
    for k in LANDING_FAILS:
        assert torch.equal(getattr(env, k), mine[k]), k
    failed = env.jump_count - env.landing_successes
    causes = sum(getattr(env, k) for k in LANDING_FAILS)
    assert bool((causes >= failed).all()) and all(bool((getattr(env, k) <= failed).all()) for k in LANDING_FAILS)
    shares = landing_fail_summary(4, {"landings_nose_up": 1, "landings_nose_down": 0, "landings_rolled": 2})
    assert list(shares.values()) == [25.0, 0.0, 50.0]
    assert all(math.isnan(v) for v in landing_fail_summary(0, dict.fromkeys(LANDING_FAILS, 0)).values())
