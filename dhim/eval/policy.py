"""Load a trained policy (and the env it was trained on) from a dhim checkpoint."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from dhim.checkpoint import find_checkpoint, load_checkpoint
from dhim.config import build_env_cfg, check_top_level, load_preset, terrain_preset
from dhim.envs.config import EnvCfg, Sim2RealCfg
from dhim.train import make_runner
from dhim.utils.config import from_dict, parse_overrides


@dataclasses.dataclass
class LoadedPolicy:
    path: str
    config: DictConfig
    ckpt: dict
    runner: object
    env: object

    @property
    def actor(self):
        return self.runner.alg.get_policy()

    @property
    def variant(self) -> str:
        return str(self.config.estimator.variant)

    @torch.inference_mode()
    def act(self, obs):
        """Deterministic actions; ``actor.last_estimates`` then holds this step's estimates."""
        return self.actor(obs)

    def estimates(self):
        return getattr(self.actor, "last_estimates", None)


def load_policy(path: str, device: str = "auto", num_envs: int = 1, terrain: str | None = None,
                env_cfg_edit=None, sim2real: str | None = None, overrides: list[str] | None = None,
                as_trained: bool = False) -> LoadedPolicy:
    """Rebuild env + runner from the checkpoint's own config and load its weights.

    ``terrain`` replaces the terrain with a preset, ``sim2real`` the sim2real group with another
    option (both through dhim.config.load_preset); ``overrides`` (``key=value``, the one override
    syntax: dhim.utils.config.parse_overrides) change keys of the checkpoint's run config;
    ``env_cfg_edit(EnvCfg) -> EnvCfg`` may change anything else (evaluation commands...).
    Evaluation starts every episode on the ground; ``as_trained`` keeps the training spawn (air
    starts included), for probes of the policy under training conditions (dev/)."""
    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.sim.simulator import resolve_device

    ckpt_path = find_checkpoint(path)
    ck = load_checkpoint(ckpt_path)
    cfg = OmegaConf.create(ck["config"])
    try:
        check_top_level(cfg)
    except Exception as e:
        raise ValueError(f"{ckpt_path}: incompatible checkpoint config: {e}") from e
    if overrides:
        cfg = OmegaConf.merge(cfg, parse_overrides(overrides))
    dev = resolve_device(device)
    cfg.device = dev
    cfg.num_envs = int(num_envs)
    env_cfg: EnvCfg = build_env_cfg(cfg, num_envs=int(num_envs))
    if terrain is not None:
        env_cfg = dataclasses.replace(env_cfg, terrain=terrain_preset(terrain))
    if sim2real is not None:
        env_cfg = dataclasses.replace(env_cfg, sim2real=from_dict(Sim2RealCfg, load_preset("sim2real", sim2real),
                                                                  f"sim2real[{sim2real}]"))
    if not as_trained:  # evaluation and replay start every episode on the ground (training may start some in the air)
        env_cfg = dataclasses.replace(env_cfg, spawn=dataclasses.replace(env_cfg.spawn, air_fraction=0.0))
    if env_cfg_edit is not None:
        env_cfg = env_cfg_edit(env_cfg)
    env = LunarPronkEnv(env_cfg, device=dev, episode_extras="accumulate")
    runner = make_runner(cfg, env, log_dir=None, device=dev)
    try:
        runner.load(ckpt_path, load_cfg={"actor": True, "critic": True, "iteration": True}, map_location=dev)
    except RuntimeError as e:  # state-dict shape mismatch
        raise ValueError(f"{ckpt_path}: weights do not fit the model its config builds: {e}") from e
    runner.alg.eval_mode()
    return LoadedPolicy(str(Path(ckpt_path)), cfg, ck, runner, env)
