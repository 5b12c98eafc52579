"""Config-key migrations (dhim.checkpoint.CONFIG_MIGRATIONS): each one on the old
layout, on today's (unchanged), applied twice (idempotent); and the committed old-layout
checkpoint of then (the 30-iteration CPU smoke checkpoint, kept as
tests/data/smoke_checkpoint_a4aded8.pt) loading, acting and planning an evaluation exactly as it
did before the layout changed (tests/data/lunar_pronk_dual_outputs_a4aded8.json)."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import pytest
import torch

from dhim import checkpoint
from dhim.config import build_env_cfg, build_runner_cfg, compose
from dhim.terrain.config import LEGACY_PROPORTIONS_ORDER as C_LEGACY
from dhim.terrain.config import TerrainCfg
from dhim.utils.config import from_dict

ROOT = Path(__file__).resolve().parents[1]
#: the old-layout checkpoint the outputs below were recorded with (checkpoints/lunar_pronk_dual.pt
#: at a4aded8, sha256 7fe660ee...; that path now holds the trained policy), kept without its two
#: optimizer states (2.4 MB instead of 7.1: the tree must fit a GPU call beside the packages;
#: evaluation and play never load optimizers)
COMMITTED = ROOT / "tests" / "data" / "smoke_checkpoint_a4aded8.pt"
COMMITTED_SHA256 = "ecb452ca64b4f064b42397a0acb40a3776e7dded232ff2924b9d07e1c96cc889"
OUTPUTS = json.loads((ROOT / "tests" / "data" / "lunar_pronk_dual_outputs_a4aded8.json").read_text())


def _run_config(*overrides: str) -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(compose(["device=cpu", *overrides]), resolve=True)


def _idempotent(fn, cfg: dict) -> dict:
    before = copy.deepcopy(cfg)
    once = fn(cfg)
    assert cfg == before  # the argument is left alone
    assert fn(copy.deepcopy(once)) == once
    return once


def test_every_migration_is_registered_in_order():
    names = [f.__name__ for f in checkpoint.CONFIG_MIGRATIONS]
    assert "migrate_estimator_one_copy" in names and "migrate_terrain_proportions_by_name" in names


# --- estimator config in two places -> one -------------------------------------------------------
def test_estimator_migration_drops_the_algorithms_copy():
    today = _run_config()
    assert checkpoint.migrate_estimator_one_copy(today) == today  # today's layout passes through
    old = copy.deepcopy(today)
    old["algo"]["algorithm"]["estimator"] = copy.deepcopy(old["estimator"])
    new = _idempotent(checkpoint.migrate_estimator_one_copy, old)
    assert new == today
    # a bare DHPPO checkpoint's config is the runner dict, which had both copies
    runner = build_runner_cfg(compose(["device=cpu"]))
    old_runner = copy.deepcopy(runner)
    old_runner["algorithm"]["estimator"] = copy.deepcopy(runner["actor"]["estimator"])
    assert _idempotent(checkpoint.migrate_estimator_one_copy, old_runner) == runner
    # variant none: the algorithm's {"variant": "none", ...} was the only copy; plain PPO needs none
    plain = build_runner_cfg(compose(["device=cpu", "estimator=none"]))
    old_plain = copy.deepcopy(plain)
    old_plain["algorithm"]["estimator"] = {"variant": "none"}
    assert _idempotent(checkpoint.migrate_estimator_one_copy, old_plain) == plain


def test_a_checkpoint_with_both_copies_still_loads_into_dhppo(tmp_path):
    """A DHPPO checkpoint saved with algorithm.estimator in its config (the old layout) loads,
    and its config comes back migrated."""
    from types import SimpleNamespace

    from tensordict import TensorDict

    from dhim.algo.ppo import DHPPO

    runner = build_runner_cfg(compose(["device=cpu", "algo.num_steps_per_env=8"]))
    runner["actor"]["hidden_dims"] = runner["critic"]["hidden_dims"] = [16]
    runner["multi_gpu"] = None
    g = torch.Generator().manual_seed(0)
    obs = TensorDict({"policy": torch.randn(4, 45, generator=g), "critic": torch.randn(4, 20, generator=g),
                      "short_hist": torch.randn(4, 270, generator=g), "long_hist": torch.randn(4, 675, generator=g),
                      "est_target": torch.randn(4, 4, generator=g)}, batch_size=[4])
    env = SimpleNamespace(num_envs=4, num_actions=12)
    alg = DHPPO.construct_algorithm(obs, env, copy.deepcopy(runner), "cpu")
    saved = alg.save()
    saved["config"]["algorithm"]["estimator"] = copy.deepcopy(saved["config"]["actor"]["estimator"])
    saved.update(iter=0, infos=None, dhim_checkpoint_version=checkpoint.CHECKPOINT_VERSION)
    path = tmp_path / "model_0.pt"
    torch.save(saved, path)
    ck = checkpoint.load_checkpoint(str(path))
    assert "estimator" not in ck["config"]["algorithm"]
    other = DHPPO.construct_algorithm(obs, env, copy.deepcopy(runner), "cpu")
    assert other.load(ck, None, True)
    for k, v in alg.actor.state_dict().items():
        assert torch.equal(v, other.actor.state_dict()[k]), k


# --- terrain proportions: positional list -> shares by type name ---------------------------------
OLD_LISTS = json.loads((ROOT / "tests" / "data" / "config_snapshot_a4aded8.json").read_text())["terrain"]


@pytest.mark.parametrize("preset", ["curriculum", "mare_plains", "uneven_ground", "hilly", "crater", "plane"])
def test_proportions_migration_gives_todays_preset(preset):
    today = _run_config(f"terrain={preset}")
    assert checkpoint.migrate_terrain_proportions_by_name(today) == today
    old = copy.deepcopy(today)
    old["terrain"] = copy.deepcopy(OLD_LISTS[preset])  # the preset as the old yaml had it
    # the curriculum's rules changed since (promote_min_jumps: a jump-free episode no longer climbs),
    # which this migration does not touch
    if "curriculum" in old["terrain"]:
        old["terrain"]["curriculum"] = copy.deepcopy(today["terrain"]["curriculum"])
    migrated = _idempotent(checkpoint.migrate_terrain_proportions_by_name, old)
    # the scene presets list only their differences, as they always did; today they compose on the
    # terrain schema, so today's run config holds every key: the same TerrainCfg either way
    assert {**migrated, "terrain": None} == {**today, "terrain": None}
    assert from_dict(TerrainCfg, migrated["terrain"]) == from_dict(TerrainCfg, today["terrain"])
    assert migrated["terrain"] == {k: today["terrain"][k] for k in migrated["terrain"]}


def test_proportions_migration_reads_the_frozen_old_order_and_refuses_a_wrong_length():
    old = {"terrain": {"proportions": [0, 0, 0, 0, 0, 0, 1, 0, 2]}}
    assert checkpoint.migrate_terrain_proportions_by_name(old)["terrain"]["proportions"] == {
        "discrete_obstacles": 1, "perlin_crater": 2}
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match=r"terrain\.proportions: a positional share list needs 9"):
        checkpoint.migrate_terrain_proportions_by_name({"terrain": {"proportions": [1.0, 2.0]}})


def test_a_policy_json_with_the_positional_list_still_builds_its_terrain():
    import hashlib

    from dhim.deploy.mujoco_runtime import terrain_cfg_for
    from dhim.terrain import generate_terrain

    cfg = terrain_cfg_for({"terrain": copy.deepcopy(OLD_LISTS["mare_plains"])}, None)
    assert cfg.proportions == {"flat": 0.25, "perlin_flat": 0.75}
    m = generate_terrain(cfg)
    want = json.loads((ROOT / "tests" / "data" / "config_snapshot_a4aded8.json").read_text())
    assert hashlib.sha256(m.heights_m.tobytes()).hexdigest() == want["terrain_gen"]["mare_plains"]["heights_sha256"]


# --- the committed old-layout checkpoint ---------------------------------------------------------
def test_the_old_layout_checkpoint_loads_acts_and_plans_as_before():
    from tensordict import TensorDict

    from dhim.eval.evaluate import EvalSpec, plan_evaluation
    from dhim.inference import load_policy

    raw = torch.load(COMMITTED, weights_only=False)["config"]
    ck = checkpoint.load_checkpoint(str(COMMITTED))
    if isinstance(raw["terrain"].get("proportions"), list):  # the old layout: migrated on load
        assert ck["config"]["terrain"]["proportions"] == {
            n: v for n, v in zip(C_LEGACY, raw["terrain"]["proportions"]) if v}
    pol = load_policy(str(COMMITTED), device="cpu", num_envs=2, terrain="plane")
    plan = plan_evaluation(str(COMMITTED), EvalSpec())  # its own (curriculum) terrain, by name
    assert hashlib.sha256(COMMITTED.read_bytes()).hexdigest() == COMMITTED_SHA256
    assert int(pol.ckpt["iter"]) == OUTPUTS["iter"]
    assert plan.types == OUTPUTS["plan_types"] and plan.num_rows == OUTPUTS["plan_rows"]
    g = torch.Generator().manual_seed(OUTPUTS["obs_seed"])
    td = TensorDict({k: torch.randn(shape, generator=g) for k, shape in OUTPUTS["obs_shapes"].items()},
                    batch_size=[2])
    actions = pol.act(td)
    torch.testing.assert_close(actions, torch.tensor(OUTPUTS["actions"]), atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(pol.estimates(), torch.tensor(OUTPUTS["estimates"]), atol=1e-6, rtol=1e-6)


def test_a_resumed_run_may_change_the_safety_limits_and_nothing_of_the_task():
    """resume= keeps the checkpoint's config; of the overrides, the run-control keys and the
    safety limits (RESUME_MUTABLE, dotted keys included) are applied, any other difference is
    refused by name."""
    from dhim.utils.config import ConfigError

    ov = ["task.termination.max_speed_mps=7.5", "num_envs=8", f"resume={COMMITTED}"]
    cfg = compose(["device=cpu", *ov])
    saved = checkpoint.config_for_resume(cfg, str(COMMITTED), ov)
    assert saved.task.termination.max_speed_mps == 7.5 and saved.num_envs == 8
    assert saved.task.sim.cone == "pyramidal"  # the checkpoint's own (fast) contact settings stay
    bad = ["task.sim.iterations=40", f"resume={COMMITTED}"]
    with pytest.raises(ConfigError, match=r"task\.sim\.iterations"):
        checkpoint.config_for_resume(compose(["device=cpu", *bad]), str(COMMITTED), bad)



# --- reward scales (dhim.checkpoint.migrate_reward_scales) ----------------------------------------
#: the reward group as checkpoints before the reward-scales layout saved it (configs/reward/phase.yaml then)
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
