"""From the Hydra config tree (configs/) to typed objects: EnvCfg, EstimatorCfg, the rsl-rl
runner dict. Every script goes through here, so a wrong key fails the same way everywhere:
at once, with the key's full name.

One source for each default: the dataclasses (EnvCfg, TerrainCfg, RewardCfg, Sim2RealCfg,
EstimatorCfg) are the defaults and the schema. ``register_schemas`` stores each one's defaults as
a Hydra config ``schema/<group>`` (ConfigStore), and each group's base option puts it first in its
defaults list (``- /schema/task@_here_``), so the YAML holds only what differs and every key is
in the composed tree (a plain ``key=value`` override of any key works, a misspelled one fails in
Hydra with its name; ``+key=value`` reaches ``from_dict``, which names it). The nodes are plain
dicts, not OmegaConf structured configs: ``from_dict`` stays the one validator (it knows Literal,
tuple and union fields, and our range checks), with the same error messages as before."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dhim.envs.config import EnvCfg, RewardCfg, Sim2RealCfg, gravity_dr_range
from dhim.paths import CONFIG_DIR  # noqa: F401  (re-exported: dhim.config.CONFIG_DIR)
from dhim.terrain.config import TerrainCfg
from dhim.utils.config import ConfigError, from_dict, to_dict

CPU_DEFAULT_NUM_ENVS = 16
GPU_DEFAULT_NUM_ENVS = 4096
TOP_LEVEL_KEYS = {"task", "terrain", "reward", "sim2real", "estimator", "algo", "num_envs", "max_iterations",
                  "seed", "device", "resume", "save_interval", "log_dir", "time_limit_min", "allow_unfixed_hfield",
                  "init", "init_std", "init_freeze_actor", "init_hold_inputs", "bc_coef", "bc_iterations", "bc_teacher", "bc_push_weight"}
#: the behaviour-cloning term of a PPO run (train.py bc_coef=..., DHPPO.set_bc_teacher)
BC_KEYS = ("bc_coef", "bc_iterations", "bc_teacher", "bc_push_weight")


#: fields of EnvCfg that are not keys of the task group: the top level and the other groups set them
NOT_IN_TASK = ("num_envs", "seed", "terrain", "reward", "sim2real")
#: fields that are not config keys: derived where they are used (the env allocates per-world
#: friction when task.domain_rand.friction_enabled)
NOT_CONFIG = {"task": ("sim.randomize_friction",)}
#: defaults derived from another key of the composed config: an interpolation in the schema node
#: (group -> {key: interpolation}), resolved with the config, so that overriding the key they
#: come from moves them too and an explicit value still wins. The gravity-DR range is the task's
#: gravity +- the MATRIX cable's fluctuation (dhim.envs.config.gravity_dr_range: [0.68, 2.56] at
#: the Moon's 1.62, exactly the dataclass default): task.sim.gravity_mps2=3.0 gives [2.06, 3.94].
DERIVED = {"sim2real": {"gravity.range_mps2": "${dhim.gravity_dr_range:${task.sim.gravity_mps2}}"}}


def _parent(node: dict, dotted: str) -> tuple[dict, str]:
    """(the dict that holds key ``dotted`` of ``node``, the key's last part)."""
    *parents, leaf = dotted.split(".")
    for k in parents:
        node = node[k]
    return node, leaf


def schema_nodes() -> dict[str, dict]:
    """name -> the defaults of a config group, from its dataclass (a plain nested dict):
    ``task`` (EnvCfg less NOT_IN_TASK), ``terrain``, ``terrain_scene`` (TerrainCfg less
    ``proportions``: for a scene preset that names its own terrain types), ``reward``,
    ``reward_coefficients`` (RewardCfg less ``scales``: for a variant that names its own terms),
    ``sim2real``, ``estimator``. (Hydra merges dicts, so a preset on the full node could not take a
    default type or term out: the two reduced nodes leave the dict to the preset.)"""
    from dhim.algo.imitation_config import ImitationCfg
    from dhim.estimator.config import EstimatorCfg

    task = {k: v for k, v in to_dict(EnvCfg()).items() if k not in NOT_IN_TASK}
    nodes = {"task": task, "terrain": to_dict(TerrainCfg()), "reward": to_dict(RewardCfg()),
             "sim2real": to_dict(Sim2RealCfg()), "estimator": to_dict(EstimatorCfg()),
             "imitation": to_dict(ImitationCfg())}
    nodes["terrain_scene"] = {k: v for k, v in nodes["terrain"].items() if k != "proportions"}
    nodes["reward_coefficients"] = {k: v for k, v in nodes["reward"].items() if k != "scales"}
    for group, paths in NOT_CONFIG.items():
        for dotted in paths:
            parent, leaf = _parent(nodes[group], dotted)
            del parent[leaf]
    for group, derived in DERIVED.items():
        for dotted, interpolation in derived.items():
            parent, leaf = _parent(nodes[group], dotted)
            parent[leaf] = interpolation
    return nodes


def register_resolvers() -> None:
    """The OmegaConf resolvers DERIVED's interpolations call (done at import, with the schemas)."""
    OmegaConf.register_new_resolver("dhim.gravity_dr_range", lambda g: gravity_dr_range(float(g)), replace=True)
    OmegaConf.register_new_resolver("dhim.run_dir", run_dir, replace=True)
    OmegaConf.register_new_resolver("dhim.output_subdir", lambda resume: None if resume else ".hydra", replace=True)


def run_dir(resume: str | None, log_dir: str | None, fresh: str) -> str:
    """The Hydra run dir of ``dhim-train`` (configs/config.yaml ``hydra.run.dir``), the dir
    dhim.train.train writes to: ``log_dir`` when set; else the run being continued when ``resume``
    is a run dir (a resume writes into the run it continues; nothing new is created); else
    ``fresh`` (a new run, or a resume from a checkpoint file, which continues in a run dir of its
    own)."""
    from pathlib import Path

    if log_dir is not None:
        return str(log_dir)
    if resume is not None and Path(str(resume)).is_dir():
        return str(resume)
    return fresh


def register_schemas() -> None:
    """Store ``schema_nodes`` in Hydra's ConfigStore as ``schema/<name>`` (done at import: every
    compose, and the Hydra app of dhim-train, import this module first)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for name, node in schema_nodes().items():
        cs.store(group="schema", name=name, node=node, provider="dhim")


register_resolvers()
register_schemas()


def compose(overrides: list[str] | None = None, config_name: str = "config") -> DictConfig:
    """The composed config for ``overrides`` (as on the command line), outside a Hydra app;
    ``config_name``: the primary config (``config``: dhim-train's, ``imitate``: dhim-imitate's)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = hydra_compose(config_name=config_name, overrides=list(overrides or []))
    return cfg


def group_options(group: str) -> list[str]:
    """The options of config group ``group`` (the files in configs/<group>/)."""
    return sorted(p.stem for p in (CONFIG_DIR / group).glob("*.yaml"))


def load_preset(group: str, name: str, overrides: list[str] | None = None) -> dict:
    """Option ``name`` of config group ``group`` (configs/<group>/<name>.yaml) as training
    composes it: its defaults list applied, interpolations resolved against the default config
    with ``overrides`` (e.g. the checkpoint's ``task.sim.gravity_mps2=...``, which the sim2real
    presets' gravity-DR range follows: DERIVED); a plain dict. The one loader of presets for every
    script (evaluate, play, MATRIX, sim2sim, render_terrain). An unknown option raises
    ConfigError naming it and the options."""
    options = group_options(group)
    if name not in options:
        raise ConfigError(f"unknown {group} preset {name!r} (options: {', '.join(options)})")
    return OmegaConf.to_container(compose([f"{group}={name}", *(overrides or [])])[group], resolve=True)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def reward_preset(reward: RewardCfg) -> str:
    """The reward preset (configs/reward/) a reward config is: the option whose RewardCfg equals
    it; else the nearest one with the keys that differ (``phase, changed: scales.peak``). Read from
    the config itself, so it is right for a resumed run's saved config and outside the Hydra app."""
    mine = _flat(to_dict(reward))
    diffs = {}
    for name in group_options("reward"):
        theirs = _flat(to_dict(from_dict(RewardCfg, load_preset("reward", name), f"reward[{name}]")))
        diffs[name] = sorted(k for k in mine.keys() | theirs.keys() if mine.get(k, _MISSING) != theirs.get(k, _MISSING))
    name = min(diffs, key=lambda n: (len(diffs[n]), n != "phase"))
    return name if not diffs[name] else f"{name}, changed: {', '.join(diffs[name])}"


_MISSING = object()


def terrain_preset(name: str) -> TerrainCfg:
    """The TerrainCfg of terrain preset ``name`` (configs/terrain/<name>.yaml)."""
    return from_dict(TerrainCfg, load_preset("terrain", name), f"terrain[{name}]")


def sim2real_preset(name: str, gravity_mps2: float, path: str | None = None):
    """The Sim2RealCfg of sim2real preset ``name`` (configs/sim2real/<name>.yaml), its gravity-DR
    range around ``gravity_mps2`` (an env's nominal gravity: DERIVED); ``path`` names it in errors."""
    from dhim.envs.config import Sim2RealCfg

    preset = load_preset("sim2real", name, [f"task.sim.gravity_mps2={gravity_mps2!r}"])
    return from_dict(Sim2RealCfg, preset, path or f"sim2real[{name}]")


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def check_top_level(cfg: DictConfig) -> None:
    unknown = sorted(set(cfg.keys()) - TOP_LEVEL_KEYS - {"hydra"})
    if unknown:
        raise ConfigError(f"unknown config key {unknown[0]!r} (top-level keys: {', '.join(sorted(TOP_LEVEL_KEYS))})")


def check_bc(cfg: DictConfig) -> None:
    """The behaviour-cloning keys (BC_KEYS): a ConfigError naming the first bad one."""
    from dhim.algo.imitation_config import TEACHERS

    coef = cfg.get("bc_coef") or 0.0
    if not isinstance(coef, (int, float)) or coef < 0:
        raise ConfigError(f"bc_coef must be a number >= 0 (0: no behaviour-cloning term), got {coef!r}")
    if coef == 0:
        return
    its = cfg.get("bc_iterations")
    if not isinstance(its, int) or its < 0:
        raise ConfigError(f"bc_iterations must be an integer >= 0 (0: the weight stays bc_coef), got {its!r}")
    if cfg.get("bc_teacher") not in TEACHERS:
        raise ConfigError(f"bc_teacher: {cfg.get('bc_teacher')!r} is not a scripted pronk ({', '.join(TEACHERS)})")
    w = cfg.get("bc_push_weight")
    if not isinstance(w, (int, float)) or not w > 0:
        raise ConfigError(f"bc_push_weight must be a number > 0, got {w!r}")


def resolve_device_and_envs(cfg: DictConfig) -> tuple[str, int]:
    """``device: auto`` -> cuda when available, else cpu (warns); ``num_envs: auto`` -> 4096 on a
    GPU, 16 on the CPU."""
    from dhim.sim.simulator import resolve_device

    device = resolve_device(str(cfg.device))
    n = cfg.num_envs
    if n in (None, "auto"):
        n = GPU_DEFAULT_NUM_ENVS if device.startswith("cuda") else CPU_DEFAULT_NUM_ENVS
    if isinstance(n, str) or isinstance(n, bool) or int(n) != n or int(n) < 1:
        raise ConfigError(f"num_envs must be a positive integer or 'auto', got {n!r}")
    if device == "cpu" and str(cfg.device) == "auto":
        warnings.warn(
            f"no CUDA GPU found: running on the CPU with num_envs={int(n)} (warp's CPU backend, ~1 k "
            "physics steps/s). This is a smoke run; train on a GPU for real results.", RuntimeWarning, stacklevel=2)
    return device, int(n)


def build_env_cfg(cfg: DictConfig, num_envs: int | None = None) -> EnvCfg:
    """EnvCfg from the ``task``, ``terrain``, ``reward`` and ``sim2real`` groups."""
    check_top_level(cfg)
    check_bc(cfg)
    task = dict(_plain(cfg.task))
    for k in ("terrain", "reward", "sim2real", "num_envs", "seed"):
        if k in task:
            raise ConfigError(f"task.{k} is not set in the task group: use the top-level '{k}' key/group")
    env = from_dict(EnvCfg, task, "task")
    if num_envs is None:
        _, num_envs = resolve_device_and_envs(cfg)
    env = dataclasses.replace(
        env,
        num_envs=int(num_envs),
        seed=int(cfg.seed),
        terrain=from_dict(TerrainCfg, _plain(cfg.terrain), "terrain"),
        reward=from_dict(RewardCfg, _plain(cfg.reward), "reward"),
        sim2real=from_dict(Sim2RealCfg, _plain(cfg.sim2real), "sim2real"),
    )
    env.validate()
    return env


def build_runner_cfg(cfg: DictConfig) -> dict:
    """The rsl-rl runner dict of ``algo`` with the chosen ``estimator`` put in place."""
    from dhim.algo import apply_estimator_cfg

    algo = dict(_plain(cfg.algo))
    runner = apply_estimator_cfg(algo, _plain(cfg.estimator))
    runner["save_interval"] = int(cfg.save_interval)
    runner["seed"] = int(cfg.seed)
    return runner
