"""The config layout of issue 17 ("one place for each thing") composes to exactly what the old
layout did: every variant of a group is its base plus a difference, and the resolved values
equal a snapshot of the old files' resolved values (tests/data/config_snapshot_a4aded8.json,
taken at commit a4aded8, before the layout changed)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from dhim.config import (
    build_env_cfg,
    build_runner_cfg,
    compose,
    group_options,
    load_preset,
)
from dhim.utils.config import ConfigError, to_dict

ROOT = Path(__file__).resolve().parents[1]
OLD = json.loads((ROOT / "tests" / "data" / "config_snapshot_a4aded8.json").read_text())


def _group(cfg, key: str) -> dict:
    return OmegaConf.to_container(cfg[key], resolve=True)


@pytest.mark.parametrize("variant", ["dual", "short_only", "long_only", "none"])
def test_estimator_variants_resolve_as_before(variant):
    cfg = compose([f"estimator={variant}", "device=cpu"])
    assert _group(cfg, "estimator") == OLD["estimator"][variant]
    # the runner dict: the same, less the algorithm's copy of the estimator config
    old = copy.deepcopy(OLD["runner"][variant])
    old["algorithm"].pop("estimator")
    assert build_runner_cfg(cfg) == old


@pytest.mark.parametrize("variant", ["none", "dr", "pd", "dr_pd"])
def test_sim2real_variants_resolve_as_before(variant):
    cfg = compose([f"sim2real={variant}", "device=cpu"])
    assert _group(cfg, "sim2real") == OLD["sim2real"][variant]
    assert to_dict(build_env_cfg(cfg, num_envs=1).sim2real) == OLD["env_sim2real"][variant]


#: deliberate value changes made after the snapshot (key path in the task group -> new value)
CHANGED_SINCE_SNAPSHOT = {
    # 2026-12-15: 50 m/s let states on the way to a solver blow-up be paid (see TerminationCfg)
    ("termination", "max_speed_mps"): 10.0,
    # 2026-12-21: heightfield contacts against the surface, not the prisms' sides (dhim/sim/hfield_contacts.py)
    ("sim", "hfield_surface_contacts"): True,
}


def test_the_task_group_is_unchanged():
    old = copy.deepcopy(OLD["task"])
    for (*path, key), value in CHANGED_SINCE_SNAPSHOT.items():
        node = old
        for k in path:
            node = node[k]
        node[key] = value
    assert _group(compose(["device=cpu"]), "task") == old


@pytest.mark.parametrize("group,base", [("estimator", "dual"), ("sim2real", "dr_pd")])
def test_variants_are_a_difference_on_top_of_the_base(group, base):
    """Each non-base option file says only what differs (a defaults list on the base), so a value
    changed in the base reaches every variant."""
    import yaml

    for name in group_options(group):
        raw = yaml.safe_load((ROOT / "configs" / group / f"{name}.yaml").read_text())
        if name == base or raw.get("defaults") is None:
            continue
        assert raw["defaults"] == [base, "_self_"], name
        assert len(raw) <= 4, (name, raw)  # defaults + at most a name/variant and two switches
    key = "tau" if group == "estimator" else "gravity.range_mps2"
    value = 0.33 if group == "estimator" else [1.0, 2.0]
    for name in group_options(group):
        if name == "none" and group == "estimator":
            continue  # plain PPO: no estimator fields to inherit
        cfg = compose([f"{group}={name}", f"{group}.{key}={value}"])
        assert OmegaConf.select(cfg, f"{group}.{key}") == value


def test_load_preset_composes_defaults_lists_and_names_an_unknown_option():
    assert load_preset("sim2real", "pd") == OLD["sim2real"]["pd"]
    assert load_preset("estimator", "long_only") == OLD["estimator"]["long_only"]
    with pytest.raises(ConfigError, match=r"unknown sim2real preset 'dr_typo' \(options: dr, dr_pd, none, pd\)"):
        load_preset("sim2real", "dr_typo")
