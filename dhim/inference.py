"""Inference beside training: a checkpoint -> its deterministic actor (estimator and observation
normalizers included), and the env it was trained on. No runner, no rollout storage, no
optimizer: evaluation, MATRIX, play, export and the diagnostics all load policies here, and
none of them imports dhim.train.

- ``load_actor(checkpoint, obs, num_actions, device)``: the one checkpoint-to-actor loader. The
  actor is built from the checkpoint's own run config (``dhim.config.build_runner_cfg``: the
  class and keyword arguments rsl-rl's PPO would build it with) against ``obs`` (a TensorDict
  with the env's observation groups), then its state dict (MLP, estimator, normalizers) is
  loaded strictly and it is put in eval mode.
- ``load_policy(path, ...)``: that actor plus the env rebuilt from the checkpoint's config (with
  the evaluation changes: terrain/sim2real presets, overrides, ground spawns).
- ``eval_h_cmd(h_cmd_range_m)``: the commanded apex height used when none is given (evaluation,
  play, MATRIX, sim-to-sim): the middle of the training range.

The heavy imports (torch, rsl-rl, the env) are inside the functions, so the numpy deploy runtime
(dhim.deploy.mujoco_runtime) can take ``eval_h_cmd`` from here without torch.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def eval_h_cmd(h_cmd_range_m: Sequence[float]) -> float:
    """The commanded apex CoM height [m] when none is given: the middle of the training range
    ``task.commands.h_cmd_range_m`` (one rule for evaluation, play, MATRIX and sim-to-sim)."""
    lo, hi = h_cmd_range_m
    return 0.5 * (float(lo) + float(hi))


def build_actor(config, obs, num_actions: int, device: str = "cpu"):
    """The (untrained) actor model that run config ``config`` describes, on ``device``: the class
    and arguments of its runner dict's ``actor`` section, built the way rsl-rl's PPO builds it
    (``actor_class(obs, obs_groups, "actor", num_actions, **actor_cfg)``)."""
    import copy

    from rsl_rl.utils import resolve_class, resolve_obs_groups

    from dhim.config import build_runner_cfg

    runner_cfg = build_runner_cfg(config)
    actor_class, actor_cfg = resolve_class(runner_cfg["actor"])
    obs_groups = resolve_obs_groups(obs, copy.deepcopy(runner_cfg["obs_groups"]), ["actor"])
    return actor_class(obs, obs_groups, "actor", int(num_actions), **actor_cfg).to(device)


def load_actor(checkpoint: str | dict, obs, num_actions: int, device: str = "cpu", source: str | None = None):
    """The checkpoint's actor in eval mode (deterministic: ``actor(obs)`` is the distribution's
    mean; a DHActorModel's ``last_estimates`` then holds the step's estimates).

    ``checkpoint``: a model_*.pt, a run dir (its latest checkpoint) or a dict that
    dhim.checkpoint.load_checkpoint returned (``source`` names it in errors). A ValueError when
    the weights do not fit the model the checkpoint's config builds, or its estimator variant is
    not its config's."""
    from omegaconf import OmegaConf

    from dhim.checkpoint import find_checkpoint, load_checkpoint

    if isinstance(checkpoint, dict):
        ck, where = checkpoint, source or "checkpoint"
    else:
        where = find_checkpoint(str(checkpoint))
        ck = load_checkpoint(where, map_location=device)
    cfg = OmegaConf.create(ck["config"])
    saved = ck.get("estimator_cfg")
    variant = str(OmegaConf.select(cfg, "estimator.variant", default="dual"))
    if saved is not None and saved.get("variant") != variant:
        raise ValueError(f"{where}: its estimator is {saved.get('variant')!r}, its config says {variant!r}")
    actor = build_actor(cfg, obs, num_actions, device)
    try:
        actor.load_state_dict(ck["actor_state_dict"], strict=True)
    except RuntimeError as e:  # state-dict shape or key mismatch
        raise ValueError(f"{where}: weights do not fit the model its config builds: {e}") from e
    actor.eval()
    return actor


@dataclasses.dataclass
class LoadedPolicy:
    """A checkpoint's actor and the env it acts in."""

    path: str
    config: Any  #: the checkpoint's run config (DictConfig), with the load's overrides
    ckpt: dict
    actor: Any  #: rsl-rl MLPModel / dhim DHActorModel, eval mode
    env: Any

    @property
    def variant(self) -> str:
        return str(self.config.estimator.variant)

    @property
    def iteration(self) -> int:
        """Completed training iterations of the checkpoint."""
        return int(self.ckpt["iter"])

    def act(self, obs):
        """Deterministic actions; ``estimates()`` then holds this step's estimates."""
        import torch

        with torch.inference_mode():
            return self.actor(obs)

    def estimates(self):
        """(B, 4) [v_x, v_y, v_z, h] of the latest ``act`` (None for estimator=none)."""
        return getattr(self.actor, "last_estimates", None)


def load_policy(path: str, device: str = "auto", num_envs: int = 1, terrain: str | None = None,
                env_cfg_edit=None, sim2real: str | None = None, overrides: list[str] | None = None,
                as_trained: bool = False) -> LoadedPolicy:
    """Rebuild the env from the checkpoint's own config and load its actor into it.

    ``terrain`` replaces the terrain with a preset, ``sim2real`` the sim2real group with another
    option (dhim.config.terrain_preset, sim2real_preset); ``overrides`` (``key=value``, the one override
    syntax: dhim.utils.config.parse_overrides) change keys of the checkpoint's run config;
    ``env_cfg_edit(EnvCfg) -> EnvCfg`` may change anything else (evaluation commands...).
    Evaluation starts every episode on the ground; ``as_trained`` keeps the training spawn (air
    starts included), for probes of the policy under training conditions (dhim-blowup-probe)."""
    from omegaconf import OmegaConf

    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.config import build_env_cfg, check_top_level, sim2real_preset, terrain_preset
    from dhim.envs.config import EnvCfg
    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.sim.simulator import resolve_device
    from dhim.utils.config import parse_overrides

    ckpt_path = find_checkpoint(path)
    dev = resolve_device(device)
    ck = load_checkpoint(ckpt_path, map_location=dev)
    cfg = OmegaConf.create(ck["config"])
    try:
        check_top_level(cfg)
    except Exception as e:
        raise ValueError(f"{ckpt_path}: incompatible checkpoint config: {e}") from e
    if overrides:
        cfg = OmegaConf.merge(cfg, parse_overrides(overrides))
    cfg.device = dev
    cfg.num_envs = int(num_envs)
    env_cfg: EnvCfg = build_env_cfg(cfg, num_envs=int(num_envs))
    if terrain is not None:
        env_cfg = dataclasses.replace(env_cfg, terrain=terrain_preset(terrain))
    if sim2real is not None:  # its gravity-DR range around the checkpoint's gravity (dhim.config.DERIVED)
        env_cfg = dataclasses.replace(env_cfg, sim2real=sim2real_preset(sim2real, env_cfg.sim.gravity_mps2))
    if not as_trained:  # evaluation and replay start every episode on the ground (training may start some in the air)
        env_cfg = dataclasses.replace(env_cfg, spawn=dataclasses.replace(env_cfg.spawn, air_fraction=0.0))
    if env_cfg_edit is not None:
        env_cfg = env_cfg_edit(env_cfg)
    env = LunarPronkEnv(env_cfg, device=dev, episode_extras="accumulate")
    # the actor is built from the run config with the overrides (the networks do not depend on them)
    actor = load_actor({**ck, "config": OmegaConf.to_container(cfg, resolve=True)}, env.get_observations(),
                       env.num_actions, dev, source=ckpt_path)
    return LoadedPolicy(str(Path(ckpt_path)), cfg, ck, actor, env)


def checkpoint_env_cfg(path: str):
    """(EnvCfg the checkpoint was trained with (one world), its resolved run config)."""
    from omegaconf import OmegaConf

    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.config import build_env_cfg

    ck = load_checkpoint(find_checkpoint(path))
    return build_env_cfg(OmegaConf.create(ck["config"]), num_envs=1), ck["config"]
