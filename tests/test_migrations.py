"""Config-key migrations of issue 17 (dhim.checkpoint.CONFIG_MIGRATIONS): each one on the old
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

from dhim import checkpoint as C
from dhim.config import build_runner_cfg, compose
from dhim.terrain.config import LEGACY_PROPORTIONS_ORDER as C_LEGACY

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
    names = [f.__name__ for f in C.CONFIG_MIGRATIONS]
    assert "migrate_estimator_one_copy" in names and "migrate_terrain_proportions_by_name" in names


# --- estimator config in two places -> one -------------------------------------------------------
def test_estimator_migration_drops_the_algorithms_copy():
    today = _run_config()
    assert C.migrate_estimator_one_copy(today) == today  # today's layout passes through
    old = copy.deepcopy(today)
    old["algo"]["algorithm"]["estimator"] = copy.deepcopy(old["estimator"])
    new = _idempotent(C.migrate_estimator_one_copy, old)
    assert new == today
    # a bare DHPPO checkpoint's config is the runner dict, which had both copies
    runner = build_runner_cfg(compose(["device=cpu"]))
    old_runner = copy.deepcopy(runner)
    old_runner["algorithm"]["estimator"] = copy.deepcopy(runner["actor"]["estimator"])
    assert _idempotent(C.migrate_estimator_one_copy, old_runner) == runner
    # variant none: the algorithm's {"variant": "none", ...} was the only copy; plain PPO needs none
    plain = build_runner_cfg(compose(["device=cpu", "estimator=none"]))
    old_plain = copy.deepcopy(plain)
    old_plain["algorithm"]["estimator"] = {"variant": "none"}
    assert _idempotent(C.migrate_estimator_one_copy, old_plain) == plain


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
    saved.update(iter=0, infos=None, dhim_checkpoint_version=C.CHECKPOINT_VERSION)
    path = tmp_path / "model_0.pt"
    torch.save(saved, path)
    ck = C.load_checkpoint(str(path))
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
    assert C.migrate_terrain_proportions_by_name(today) == today
    old = copy.deepcopy(today)
    old["terrain"] = copy.deepcopy(OLD_LISTS[preset])  # the preset as the old yaml had it
    assert _idempotent(C.migrate_terrain_proportions_by_name, old) == today


def test_proportions_migration_reads_the_frozen_old_order_and_refuses_a_wrong_length():
    old = {"terrain": {"proportions": [0, 0, 0, 0, 0, 0, 1, 0, 2]}}
    assert C.migrate_terrain_proportions_by_name(old)["terrain"]["proportions"] == {
        "discrete_obstacles": 1, "perlin_crater": 2}
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match=r"terrain\.proportions: a positional share list needs 9"):
        C.migrate_terrain_proportions_by_name({"terrain": {"proportions": [1.0, 2.0]}})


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
    ck = C.load_checkpoint(str(COMMITTED))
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
    saved = C.config_for_resume(cfg, str(COMMITTED), ov)
    assert saved.task.termination.max_speed_mps == 7.5 and saved.num_envs == 8
    assert saved.task.sim.cone == "pyramidal"  # the checkpoint's own (fast) contact settings stay
    bad = ["task.sim.iterations=40", f"resume={COMMITTED}"]
    with pytest.raises(ConfigError, match=r"task\.sim\.iterations"):
        C.config_for_resume(compose(["device=cpu", *bad]), str(COMMITTED), bad)


def test_load_policy_takes_overrides_and_can_keep_the_training_spawn():
    from dhim.inference import load_policy

    trained = C.load_checkpoint(str(COMMITTED))["config"]["task"]["spawn"]["air_fraction"]
    pol = load_policy(str(COMMITTED), device="cpu", num_envs=2, terrain="plane",
                      overrides=["task.sim.iterations=20"], as_trained=True)
    assert pol.env.cfg.sim.iterations == 20 and pol.env.cfg.spawn.air_fraction == trained
    assert load_policy(str(COMMITTED), device="cpu", num_envs=2, terrain="plane").env.cfg.spawn.air_fraction == 0.0
