"""dhim checkpoints: find one, load it with a clear error, and the config a resumed run uses.

A checkpoint (written by ``dhim.train.DhimRunner.save``) holds the actor (with estimator and
normalizers), critic, both optimizers, the estimator config, the resolved run config
(``config``), the number of completed iterations (``iter``) and ``dhim_checkpoint_version``.
Training, evaluation, MATRIX and export all read checkpoints through this module.
"""

from __future__ import annotations

import glob
import re
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from dhim.sim.config import G_MOON_MPS2
from dhim.utils.config import ConfigError

CHECKPOINT_VERSION = 1
#: safety limits and this machine's opt-outs, not the task: where a world counts as blown up, the
#: contact buffers, training without mujoco-warp's heightfield fix, the heightfield contacts measured against
#: the surface (a physics correction, dhim/sim/hfield_contacts.py). A resumed run takes today's
#: values of these (the composed config: today's defaults and the command line), not the
#: checkpoint's, and prints those that differ; pass the checkpoint's value to keep it.
RESUME_TODAY = ("task.termination.max_speed_mps", "task.sim.njmax", "task.sim.nconmax", "allow_unfixed_hfield",
                "task.sim.hfield_surface_contacts")
#: config keys a resumed run may change (everything else must match the checkpoint)
RESUME_MUTABLE = ("max_iterations", "device", "num_envs", "resume", "log_dir", "save_interval", "time_limit_min",
                  *RESUME_TODAY)


_ABSENT = object()


def _resume_mutable(key: str) -> bool:
    return key in RESUME_MUTABLE or key.split(".")[0] in RESUME_MUTABLE

#: Config-key migrations for checkpoints written before a config layout change. Each takes the
#: saved run config (a plain dict) and returns it in today's layout; each must be idempotent
#: (a config already in today's layout passes through unchanged), so they are applied in order
#: to every checkpoint that is loaded, whatever its version.
CONFIG_MIGRATIONS: list = []


def migrate_config(cfg: dict) -> dict:
    """A saved run config in today's layout (every CONFIG_MIGRATIONS entry applied in order)."""
    for fn in CONFIG_MIGRATIONS:
        cfg = fn(cfg)
    return cfg


def load_checkpoint(path: str, map_location: str | None = "cpu") -> dict:
    """Load a dhim checkpoint; a clear error when it is missing or not one of ours."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"checkpoint not found: {p}")
    try:
        ck = torch.load(str(p), map_location=map_location, weights_only=False)
    except Exception as e:  # a truncated or foreign file
        raise ValueError(f"{p} is not a readable torch checkpoint: {e}") from e
    need = ("actor_state_dict", "iter", "config", "dhim_checkpoint_version")
    missing = [k for k in need if not isinstance(ck, dict) or k not in ck]
    if missing:
        raise ValueError(f"{p} is not a dhim checkpoint (missing {', '.join(missing)})")
    if ck["dhim_checkpoint_version"] > CHECKPOINT_VERSION:
        raise ValueError(f"{p} was written by a newer dhim (checkpoint version {ck['dhim_checkpoint_version']})")
    cfg = ck["config"]
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=False)
    ck["config"] = migrate_config(cfg)
    return ck


def find_checkpoint(path: str) -> str:
    """A run dir -> its latest model_<k>.pt; a file -> itself."""
    p = Path(path)
    if p.is_dir():
        found = glob.glob(str(p / "model_*.pt"))
        if not found:
            raise FileNotFoundError(f"no model_*.pt checkpoint in run dir {p}")
        return max(found, key=lambda f: int(re.search(r"model_(\d+)\.pt$", f).group(1)))
    if not p.is_file():
        raise FileNotFoundError(f"resume: {p} is neither a run dir nor a checkpoint file")
    return str(p)


def config_for_resume(cfg: DictConfig, ckpt_path: str, overrides: list[str] | None = None,
                      verbose: bool = True) -> DictConfig:
    """The checkpoint's config. Of the command-line ``overrides``, keys in RESUME_MUTABLE are
    applied; any other override must agree with the checkpoint, else an error names it. The
    safety limits (RESUME_TODAY) are today's (``cfg``'s) whether overridden or not; those that
    differ from the checkpoint's are printed."""
    ck = load_checkpoint(ckpt_path)
    saved = OmegaConf.create(ck["config"])
    conflicts = []
    for ov in overrides or []:
        key = ov.lstrip("+~").split("=", 1)[0]
        if _resume_mutable(key) or key.startswith("hydra"):
            continue
        now, then = OmegaConf.select(cfg, key, default=None), OmegaConf.select(saved, key, default=None)
        if isinstance(now, DictConfig):
            now = OmegaConf.to_container(now, resolve=True)
        if isinstance(then, DictConfig):
            then = OmegaConf.to_container(then, resolve=True)
        if now != then:
            conflicts.append(key)
    if conflicts:
        raise ConfigError(
            f"resume continues {ckpt_path} with its own config; these overrides differ from it: "
            f"{', '.join(conflicts)} (only {', '.join(RESUME_MUTABLE)} may change)")
    for ov in overrides or []:
        key = ov.lstrip("+~").split("=", 1)[0]
        if _resume_mutable(key):
            OmegaConf.update(saved, key, OmegaConf.select(cfg, key), merge=False)
    for key in RESUME_TODAY:
        now, then = OmegaConf.select(cfg, key, default=_ABSENT), OmegaConf.select(saved, key, default=None)
        if now is not _ABSENT and now != then:
            if verbose:
                print(f"[dhim] resume: {key}={now} (today's; the checkpoint had {then}; pass {key}={then} to keep it)",
                      flush=True)
            OmegaConf.update(saved, key, now, merge=False, force_add=True)
    saved.resume = cfg.resume
    return saved



# ==================================================================== migration: reward scales
# (issue 17) The reward's old layout -> today's: the outer weights w_v, w_r, w_peak, w_apex,
# takeoff_scale, flight_scale, land_scale and termination become ``reward.scales`` keyed by term
# name; g_moon_mps2 goes (the task's gravity, task.sim.gravity_mps2, is the one source). The
# paper's coefficients (k_v, c_*, delta_h_m, apex_sigma_m, k_z, w_f, w_h, alpha), ``gated`` and
# explicit h_stance_m / h_thr_m (valid overrides today) are kept as they are.

#: old outer-weight key -> term name, with the weight a config that lacks the key was trained with:
#: the old RewardCfg default, but for w_apex: a config without it predates R_apex and had no such
#: term, so it gets weight 0 (a new term never changes an old reward)
_OLD_REWARD_WEIGHTS = {"w_v": ("velocity", 1.0), "w_r": ("regularization", 1.0), "w_peak": ("peak", 10.0),
                       "w_apex": ("apex", 0.0), "takeoff_scale": ("takeoff", 1.0), "flight_scale": ("flight", 1.0),
                       "land_scale": ("land", 1.0), "termination": ("termination", 0.0)}


def migrate_reward_scales(cfg: dict) -> dict:
    """A run config with the old reward keys in today's layout; idempotent (a config with
    ``reward.scales`` is returned unchanged). An old ``reward.g_moon_mps2`` must equal
    ``task.sim.gravity_mps2`` (it always did), else the config cannot be represented today."""
    reward = cfg.get("reward") if isinstance(cfg, dict) else None
    if not isinstance(reward, dict) or "scales" in reward:
        return cfg
    reward = dict(reward)
    g_moon = reward.pop("g_moon_mps2", None)
    g_task = ((cfg.get("task") or {}).get("sim") or {}).get("gravity_mps2", G_MOON_MPS2)
    if g_moon is not None and float(g_moon) != float(g_task):
        raise ConfigError(f"this checkpoint's reward.g_moon_mps2 ({g_moon}) differs from its task.sim.gravity_mps2 "
                          f"({g_task}); today v_thr uses the task's gravity, so it cannot be loaded as it was trained")
    reward["scales"] = {name: reward.pop(old, default) for old, (name, default) in _OLD_REWARD_WEIGHTS.items()}
    return {**cfg, "reward": reward}


CONFIG_MIGRATIONS.append(migrate_reward_scales)
# ================================================================ end migration: reward scales

# ==================================================================================================
# Issue 17 ("one place for each thing", branch refac-cfg): config-key migrations.
# Each is idempotent (today's layout passes through unchanged) and returns a new dict.
# ==================================================================================================


def migrate_estimator_one_copy(cfg: dict) -> dict:
    """The estimator config has one place, ``actor.estimator`` (DHPPO reads it from the actor):
    drop the algorithm's copy — ``algo.algorithm.estimator`` in a run config, ``algorithm.estimator``
    in a runner dict saved as a bare DHPPO's ``config``. DHPPO refused the two copies to differ,
    so the actor's (or, in a run config, the ``estimator`` group) holds everything that is lost."""
    import copy

    out = copy.deepcopy(cfg)
    for runner in (out.get("algo"), out):
        if isinstance(runner, dict) and isinstance(runner.get("algorithm"), dict):
            runner["algorithm"].pop("estimator", None)
    return out


def migrate_terrain_proportions_by_name(cfg: dict) -> dict:
    """``terrain.proportions`` as the mapping type name -> share (zero shares left out) instead
    of the positional nine-entry list, read in the order that list had
    (dhim.terrain.config.LEGACY_PROPORTIONS_ORDER, frozen: not today's registry)."""
    import copy

    from dhim.terrain.config import proportions_by_name

    out = copy.deepcopy(cfg)
    terrain = out.get("terrain")
    if isinstance(terrain, dict) and isinstance(terrain.get("proportions"), (list, tuple)):
        terrain["proportions"] = proportions_by_name(terrain["proportions"], "terrain.proportions")
    return out


CONFIG_MIGRATIONS.append(migrate_estimator_one_copy)
CONFIG_MIGRATIONS.append(migrate_terrain_proportions_by_name)
# ========================================================================= end of issue-17 migrations
