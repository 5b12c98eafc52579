"""dhim/config.py: one source for each default. The dataclasses are the defaults and the schema;
the composed default config is exactly them; the YAML options hold only what differs; every key
of the schema is in the composed tree (a plain override works); a misspelled key fails naming it;
the derived constants are derived."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from dhim.config import build_env_cfg, compose, load_preset, schema_nodes, terrain_preset
from dhim.utils.config import ConfigError, from_dict

ROOT = Path(__file__).resolve().parents[1]


def test_the_dataclass_defaults_are_the_composed_default_config():
    from dhim.envs.config import EnvCfg
    from dhim.estimator.config import EstimatorCfg
    from dhim.matrix.config import MatrixCfg, load_matrix_cfg
    from dhim.terrain.config import TerrainCfg

    # EnvCfg() built in code is the trained task (air spawns, dr_pd, the phase reward's weights)
    assert build_env_cfg(compose(["device=cpu"]), num_envs=EnvCfg().num_envs) == EnvCfg()
    assert EnvCfg().spawn.air_fraction == 0.25
    assert terrain_preset("curriculum") == TerrainCfg()
    assert from_dict(EstimatorCfg, load_preset("estimator", "dual")) == EstimatorCfg()
    assert load_matrix_cfg() == MatrixCfg()


def _leaves(node: dict, prefix: str = ""):
    for k, v in node.items():
        if isinstance(v, dict) and v and k not in ("scales", "proportions"):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


#: the base option of each group (the one that puts the schema in its defaults list)
BASES = {"task": "lunar_pronk", "terrain": "curriculum", "reward": "phase", "sim2real": "dr_pd", "estimator": "dual"}


@pytest.mark.parametrize("group", sorted(BASES))
def test_a_yaml_option_repeats_no_default(group):
    """No value of configs/<group>/*.yaml equals the schema's default for its key (a copy of a
    default is a second default waiting to disagree)."""
    schema = dict(_leaves(schema_nodes()[group]))
    raw = yaml.safe_load((ROOT / "configs" / group / f"{BASES[group]}.yaml").read_text())
    assert f"/schema/{group}@_here_" in raw["defaults"]
    for path in (ROOT / "configs" / group).glob("*.yaml"):
        raw = yaml.safe_load(path.read_text()) or {}
        if path.read_text().startswith("# @package _global_"):
            raw = raw.get(group, {})
        raw.pop("defaults", None)
        repeated = [k for k, v in _leaves(raw) if k in schema and schema[k] == v and k not in ("variant", "name")]
        assert not repeated, (path.name, repeated)


@pytest.mark.parametrize("group", sorted(BASES))
def test_every_schema_key_takes_a_plain_override(group):
    """Each key of the dataclass is in the composed tree, so ``group.key=value`` (no +) works."""
    cfg = compose(["device=cpu"])
    for key, _ in _leaves(schema_nodes()[group]):
        assert OmegaConf.select(cfg, f"{group}.{key}", default="<absent>") != "<absent>", f"{group}.{key}"
    # one removed line per group, overridden
    over = {"task": ("task.spawn.xy_noise_m", 0.3), "terrain": ("terrain.crater_rim_falloff_m", 0.4),
            "reward": ("reward.k_v", 2.5), "sim2real": ("sim2real.disturbance.probability", 0.25),
            "estimator": ("estimator.tau", 0.3)}[group]
    assert OmegaConf.select(compose(["device=cpu", f"{over[0]}={over[1]}"]), over[0]) == over[1]


@pytest.mark.parametrize("preset", ["plane", "mare_plains", "uneven_ground", "hilly", "crater"])
def test_a_terrain_preset_takes_a_plain_override_of_any_schema_key(preset):
    """The scene presets compose on the terrain schema too (schema/terrain_scene: less the
    proportions, which each scene names in full), so ``terrain=<scene> terrain.<key>=v`` needs no +."""
    from dhim.config import group_options

    assert preset in group_options("terrain")
    cfg = compose(["device=cpu", f"terrain={preset}"])
    for key, _ in _leaves(schema_nodes()["terrain"]):
        assert OmegaConf.select(cfg, f"terrain.{key}", default="<absent>") != "<absent>", (preset, key)
    over = compose(["device=cpu", f"terrain={preset}", "terrain.crater_rim_falloff_m=0.4", "terrain.seed=3",
                    "terrain.curriculum.promote_min_jumps=9"])
    t = build_env_cfg(over, num_envs=1).terrain
    assert (t.crater_rim_falloff_m, t.seed, t.curriculum.promote_min_jumps) == (0.4, 3, 9)
    # a scene keeps its own types only (the schema's nine shares are not merged into its dict)
    assert t.proportions == terrain_preset(preset).proportions
    if preset == "mare_plains":
        assert t.proportions == {"flat": 0.25, "perlin_flat": 0.75}


def test_the_paper_reward_takes_the_coefficient_overrides_and_keeps_its_own_terms():
    env = build_env_cfg(compose(["device=cpu", "reward=paper", "reward.k_v=2.0"]), num_envs=1)
    assert env.reward.k_v == 2.0 and env.reward.w_f == 1.0 and env.spawn.air_fraction == 0.0
    assert sorted(env.reward.scales) == ["flight", "land", "peak", "regularization", "takeoff", "velocity"]


def test_a_misspelled_key_fails_naming_it():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException, match=r"task\.spawn\.air_fractoin"):
        compose(["device=cpu", "task.spawn.air_fractoin=0.5"])
    with pytest.raises(ConfigError, match=r"unknown config key 'task\.spawn\.air_fractoin'"):
        build_env_cfg(compose(["device=cpu", "+task.spawn.air_fractoin=0.5"]), num_envs=1)
    with pytest.raises(ConfigError, match=r"unknown config key 'reward\.kv'"):
        build_env_cfg(compose(["device=cpu", "+reward.kv=1.0"]), num_envs=1)


def test_derived_values_are_derived_from_one_declaration():
    from dhim.envs.config import (
        CABLE_FLUCTUATION_KG,
        PAPER_ROBOT_MASS_KG,
        DisturbanceCfg,
        GravityDRCfg,
        cable_fluctuation_mps2,
        gravity_dr_range,
    )
    from dhim.matrix.config import SuspensionCfg
    from dhim.matrix.twin import G_EARTH
    from dhim.sim.config import G_EARTH_MPS2, G_MOON_MPS2, SimCfg

    assert (G_MOON_MPS2, G_EARTH_MPS2) == (1.62, 9.81)
    assert SimCfg().gravity_mps2 == G_MOON_MPS2 and SuspensionCfg().earth_gravity_mps2 == G_EARTH == G_EARTH_MPS2
    assert cable_fluctuation_mps2() == pytest.approx(CABLE_FLUCTUATION_KG * 9.81 / PAPER_ROBOT_MASS_KG)
    assert round(cable_fluctuation_mps2(), 2) == 0.94
    assert GravityDRCfg().range_mps2 == gravity_dr_range() == [0.68, 2.56]  # the trained range, exactly
    assert gravity_dr_range(3.0) == [2.06, 3.94]
    assert DisturbanceCfg().force_range_n == [3.0, 11.8]
    # no second declaration of either number in the code, no hand-computed range in a YAML
    decl = re.compile(r"^\s*[\w.]+\s*(:\s*[\w|\[\] ]+)?=\s*(9\.81|1\.62)\b")
    hits = [str(p.relative_to(ROOT)) for p in (ROOT / "dhim").rglob("*.py") for line in p.read_text().splitlines()
            if decl.match(line)]
    assert hits == ["dhim/sim/config.py", "dhim/sim/config.py"], hits
    assert not [p for p in (ROOT / "configs").rglob("*.yaml") if "0.68" in p.read_text() or "11.8" in p.read_text()]


@pytest.mark.parametrize("preset", ["dr_pd", "dr", "pd", "none"])
def test_the_gravity_dr_range_follows_the_tasks_gravity(preset):
    """sim2real.gravity.range_mps2 is derived from task.sim.gravity_mps2 (dhim.config.DERIVED):
    exactly the trained [0.68, 2.56] at the Moon's gravity, centred on an overridden one, and an
    explicit range still wins."""
    from dhim.envs.config import GravityDRCfg, gravity_dr_range

    default = compose(["device=cpu", f"sim2real={preset}"])
    assert OmegaConf.to_container(default, resolve=True)["sim2real"]["gravity"]["range_mps2"] == [0.68, 2.56]
    assert build_env_cfg(default, num_envs=1).sim2real.gravity.range_mps2 == GravityDRCfg().range_mps2
    moved = build_env_cfg(compose(["device=cpu", f"sim2real={preset}", "task.sim.gravity_mps2=3.0"]), num_envs=1)
    assert moved.sim.gravity_mps2 == 3.0 and moved.sim2real.gravity.range_mps2 == gravity_dr_range(3.0) == [2.06, 3.94]
    assert load_preset("sim2real", preset, ["task.sim.gravity_mps2=3.0"])["gravity"]["range_mps2"] == [2.06, 3.94]
    given = compose(["device=cpu", f"sim2real={preset}", "task.sim.gravity_mps2=3.0", "sim2real.gravity.range_mps2=[1.0,2.0]"])
    assert build_env_cfg(given, num_envs=1).sim2real.gravity.range_mps2 == [1.0, 2.0]


def test_an_evaluation_sim2real_preset_takes_the_checkpoints_gravity():
    """load_policy(sim2real=...) builds the preset's range around the checkpoint's gravity, not the Moon's."""
    from dhim.inference import load_policy

    class Built(Exception):
        pass

    def stop(env_cfg):  # before any simulator is built
        raise Built(env_cfg)

    with pytest.raises(Built) as e:
        load_policy(str(ROOT / "tests" / "data" / "smoke_checkpoint_a4aded8.pt"), device="cpu", sim2real="dr",
                    overrides=["task.sim.gravity_mps2=3.0"], env_cfg_edit=stop)
    env_cfg = e.value.args[0]
    assert env_cfg.sim.gravity_mps2 == 3.0 and env_cfg.sim2real.gravity.range_mps2 == [2.06, 3.94]


def test_a_matrix_yaml_holds_only_its_differences(tmp_path):
    from dhim.matrix.config import MatrixCfg, load_matrix_cfg

    p = tmp_path / "lab.yaml"
    p.write_text("suspension:\n  pulley_friction_n: 0.0\n")
    cfg = load_matrix_cfg(str(p), {"protocol": {"trials": 3}})
    assert cfg.suspension.pulley_friction_n == 0.0 and cfg.protocol.trials == 3
    assert cfg.platform == MatrixCfg().platform
    assert not (ROOT / "configs" / "matrix").exists()  # no YAML repeats MatrixCfg's defaults
