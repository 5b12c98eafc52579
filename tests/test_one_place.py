"""Issue 17, "one place for each thing": the task's physical constants come from their one
source, a reward term is one registered function plus one weight in ``reward.scales``, old
checkpoints' configs migrate to today's layout, and the MATRIX env runs the base env's step
through its hooks (CPU, real physics)."""

from __future__ import annotations

import pytest

from dhim.config import build_env_cfg, compose


# ------------------------------------------------------------------ physical constants
def test_stance_and_threshold_heights_are_derived_from_the_mjcf_by_the_documented_rule():
    from dhim.envs.config import H_THR_MARGIN_M, derived_heights
    from dhim.sim.model import robot_com_heights

    stance, extended = robot_com_heights("assets/a1/a1.xml")
    assert 0.28 < stance < 0.29 and 0.34 < extended < 0.35  # the MJCF's CoM: standing, legs straight
    # the values the reward was tuned with, exactly
    assert derived_heights("assets/a1/a1.xml") == (0.28, 0.36)
    assert 0.36 - H_THR_MARGIN_M >= extended  # a full push-off stays "near the ground"
    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=1)
    assert ecfg.reward.h_stance_m is None and ecfg.reward.h_thr_m is None  # null = derived
    assert ecfg.task_heights() == (0.28, 0.36)
    over = build_env_cfg(compose(["device=cpu", "terrain=plane", "reward.h_thr_m=0.4"]), num_envs=1)
    assert over.task_heights() == (0.28, 0.4)  # an override is still possible


def test_lunar_gravity_has_one_source_the_task_sim_config():
    from dhim.matrix.config import load_matrix_cfg
    from dhim.matrix.scene import MatrixScene

    cfg = compose(["device=cpu", "terrain=plane"])
    assert "g_moon_mps2" not in cfg.reward
    assert load_matrix_cfg().suspension.target_gravity_mps2 is None  # null: the task's
    assert MatrixScene(load_matrix_cfg(), task_gravity_mps2=1.3).target_gravity_mps2 == 1.3
    assert MatrixScene(load_matrix_cfg(None, {"suspension": {"target_gravity_mps2": 1.1}}),
                       task_gravity_mps2=1.3).target_gravity_mps2 == 1.1
    assert MatrixScene(load_matrix_cfg()).target_gravity_mps2 == pytest.approx(1.62)



# ------------------------------------------------------------------ reward terms by name
def test_an_unknown_reward_scale_is_a_config_error_naming_the_key():
    import dataclasses

    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match=r"reward\.scales\.velocty"):
        build_env_cfg(compose(["device=cpu", "terrain=plane", "+reward.scales.velocty=1.0"]), num_envs=1)
    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=1)
    bad = dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales={**ecfg.reward.scales, "bogus": 1.0}))
    with pytest.raises(ConfigError, match=r"reward\.scales\.bogus"):  # also when built in code
        LunarPronkEnv(bad, device="cpu")
    with pytest.raises(ConfigError, match="lists no reward term"):
        LunarPronkEnv(dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales={})), device="cpu")


@pytest.fixture
def dummy_term():
    """A reward term registered for one test: 0.1 + h_cmd per step (known exactly)."""
    from dhim.envs import rewards as R

    @R.term("dummy")
    def _dummy(c: R.RewardContext):
        return 0.1 + c.env.h_cmd

    yield "dummy"
    del R.TERMS["dummy"]


def test_a_term_is_one_registered_function_plus_one_scale(dummy_term):
    import torch

    from dhim.envs.lunar_pronk import LunarPronkEnv

    h = 0.6
    over = ["device=cpu", "terrain=plane", "sim2real=none", f"task.commands.h_cmd_range_m=[{h},{h}]",
            "task.episode_length_s=0.1"]  # 5 steps: one episode ends by time-out
    base = LunarPronkEnv(build_env_cfg(compose(over), num_envs=2), device="cpu", episode_extras="accumulate")
    env = LunarPronkEnv(build_env_cfg(compose([*over, f"+reward.scales.{dummy_term}=0.5"]), num_envs=2),
                        device="cpu", episode_extras="accumulate")
    assert env.reward_names == (*base.reward_names, "dummy") and "dummy" not in base.reward_names
    zero = torch.zeros(2, 12)
    for _ in range(5):
        _, rew_base, _, _ = base.step(zero)
        _, rew, dones, _ = env.step(zero)
        torch.testing.assert_close(env.reward_terms["dummy"], torch.full((2,), 0.5 * (0.1 + h)))
        torch.testing.assert_close(rew, rew_base + 0.5 * (0.1 + h))  # in the sum, weighted; the rest unchanged
    assert dones.all()
    stats, stats_base = env.pop_episode_stats(), base.pop_episode_stats()
    assert stats["rew_dummy"] == pytest.approx(0.5 * (0.1 + h) / env.dt, rel=1e-5)  # logged, per second
    assert "rew_dummy" not in stats_base
    assert {k for k in stats if k.startswith("rew_")} == {f"rew_{k}" for k in env.reward_names}


def test_a_term_left_out_of_scales_is_off():
    import dataclasses

    import torch

    from dhim.envs.lunar_pronk import LunarPronkEnv

    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane", "sim2real=none"]), num_envs=2)
    scales = {k: v for k, v in ecfg.reward.scales.items() if k != "termination"}
    env = LunarPronkEnv(dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales=scales)), device="cpu")
    assert "termination" not in env.reward_names and "termination" not in env.episode_sums
    env.step(torch.zeros(2, 12))
    assert set(env.reward_terms) == set(scales)


# ------------------------------------------------------------------ checkpoint config migration
#: the reward group as checkpoints before issue 17 saved it (configs/reward/phase.yaml then)
OLD_REWARD = {"gated": True, "g_moon_mps2": 1.62, "h_stance_m": 0.28, "h_thr_m": 0.36, "alpha": 0.5, "w_v": 1.0,
              "k_v": 4.0, "w_r": 1.0, "c_torque": 1.0e-4, "c_action_rate": 0.01, "c_joint_vel": 0.0, "w_peak": 10.0,
              "delta_h_m": 0.04, "w_apex": 2.0, "apex_sigma_m": 0.1, "k_z": 4.0, "w_f": 4.0, "w_h": 1.0,
              "takeoff_scale": 1.0, "flight_scale": 1.0, "land_scale": 1.0, "termination": 0.0}


def _new_layout() -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(compose(["device=cpu"]), resolve=True)


def test_the_reward_migration_turns_the_old_layout_into_the_new_and_is_idempotent():
    import copy

    from dhim.checkpoint import CONFIG_MIGRATIONS, migrate_config, migrate_reward_scales
    from dhim.utils.config import ConfigError

    assert migrate_reward_scales in CONFIG_MIGRATIONS
    new = _new_layout()
    old = copy.deepcopy(new)
    old["reward"] = dict(OLD_REWARD)
    migrated = migrate_reward_scales(copy.deepcopy(old))
    # today's layout; the old explicit heights stay as (valid) overrides, equal to the derived ones
    assert migrated == {**new, "reward": {**new["reward"], "h_stance_m": 0.28, "h_thr_m": 0.36}}
    assert migrate_reward_scales(copy.deepcopy(migrated)) == migrated  # idempotent
    assert migrate_config(copy.deepcopy(new)) == new  # today's layout passes through unchanged
    # the old keys' weights land under their term names
    odd = copy.deepcopy(old)
    odd["reward"].update(w_v=1.3, w_r=0.7, w_peak=9.0, w_apex=2.5, takeoff_scale=1.2, flight_scale=0.9,
                         land_scale=1.1, termination=-3.0)
    assert migrate_reward_scales(odd)["reward"]["scales"] == {
        "velocity": 1.3, "regularization": 0.7, "peak": 9.0, "apex": 2.5, "takeoff": 1.2, "flight": 0.9, "land": 1.1,
        "termination": -3.0}
    # a key that the old RewardCfg defaulted gets that default ...
    del odd["reward"]["w_peak"]
    assert migrate_reward_scales(odd)["reward"]["scales"]["peak"] == 10.0
    # ... but a config without w_apex predates R_apex: it had no such term, so it gets none
    del odd["reward"]["w_apex"]
    assert migrate_reward_scales(odd)["reward"]["scales"]["apex"] == 0.0
    # a g_moon that is not the task's gravity cannot be represented today
    old["reward"]["g_moon_mps2"] = 1.0
    with pytest.raises(ConfigError, match="g_moon_mps2"):
        migrate_reward_scales(old)


def test_the_committed_old_layout_checkpoint_loads_into_the_same_env_config():
    import torch
    from omegaconf import OmegaConf

    from dhim.checkpoint import load_checkpoint

    raw = torch.load("tests/data/smoke_checkpoint_a4aded8.pt", map_location="cpu", weights_only=False)["config"]
    assert "w_v" in raw["reward"] and "scales" not in raw["reward"]  # written in the old layout
    ck = load_checkpoint("tests/data/smoke_checkpoint_a4aded8.pt")
    ecfg = build_env_cfg(OmegaConf.create(ck["config"]), num_envs=1)
    today = build_env_cfg(compose(["device=cpu"]), num_envs=1)
    assert ecfg.reward.scales == today.reward.scales
    assert ecfg.task_heights() == today.task_heights() == (0.28, 0.36)
    assert {k: v for k, v in vars(ecfg.reward).items() if not k.startswith("h_")} == \
        {k: v for k, v in vars(today.reward).items() if not k.startswith("h_")}


# ------------------------------------------------------------------ MATRIX through the base step
def test_matrix_env_runs_the_base_step_and_counts_bad_worlds_like_it():
    import numpy as np
    import torch

    from dhim.matrix.config import load_matrix_cfg
    from dhim.matrix.env import REASONS, MatrixEnv, Trials
    from dhim.matrix.virtual import VirtualTerrain
    from dhim.terrain import TerrainMap

    flat = TerrainMap(heights_m=np.zeros((41, 41), dtype=np.float32), cell_size_m=0.1,
                      patch_origins=np.array([[[2.0, 2.0, 0.0]]], dtype=np.float32),
                      row_difficulty=np.array([0.0]), col_types=np.array([0]), size_m=(4.0, 4.0))
    trials = Trials(speed=torch.zeros(2), h_cmd=torch.full((2,), 0.55), scene=torch.zeros(2, dtype=torch.long),
                    start_xy=torch.full((2, 2), 2.0), yaw=torch.zeros(2))
    ecfg = build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1)
    env = MatrixEnv(ecfg, load_matrix_cfg(None, {"protocol": {"duration_s": 2.0}}), trials,
                    VirtualTerrain({"flat": flat}), device="cpu")
    assert env.g_nominal_mps2 == pytest.approx(1.62) and env.h_thr_m == 0.36  # the task's, not the lab's 9.81
    zero = torch.zeros(2, 12)
    for _ in range(5):
        env.step(zero)
    assert env.alive_steps.tolist() == [5, 5] and env.episode_length_buf.tolist() == [5, 5]
    env.sim.qvel[1, 0:3] = 1.0e6  # world 1 explodes
    _, rew, dones, _ = env.step(zero)
    assert dones.tolist() == [False, True] and torch.equal(rew, torch.zeros(2))  # the testbed pays nothing
    assert env.alive_steps.tolist() == [6, 0]  # world 1 was reset and keeps running, its trial is over
    assert env.trial_over.tolist() == [False, True]
    assert int(env.trial_reason[1]) == REASONS.index("nonfinite")
    assert env.trial_survival_s[1].item() == pytest.approx(6 * env.dt)
    stats = env.pop_episode_stats()  # the base env's bad-world counters, now on the testbed too
    assert stats["reset_nonfinite_worlds"] == 1.0 and stats["reset_overflow_worlds"] == 0.0
    assert env.pop_episode_stats()["reset_nonfinite_worlds"] == 0.0
