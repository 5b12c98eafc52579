"""Imitation: the function behind ``dhim-imitate`` (scripts/imitate.py): DAgger from a scripted
pronk into the policy PPO trains (dhim.algo.imitation), a checkpoint in the training format."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from dhim.algo.imitation_config import ImitationCfg
from dhim.config import GPU_DEFAULT_NUM_ENVS, build_env_cfg, build_runner_cfg, sim2real_preset, terrain_preset
from dhim.utils.config import ConfigError, from_dict
from dhim.utils.profile import machine_name

#: dhim-imitate's default number of worlds on the CPU (num_envs=auto)
CPU_IMITATION_NUM_ENVS = 64
#: on a GPU, num_envs=auto is the most worlds (at most train.py's GPU_DEFAULT_NUM_ENVS, 4096) whose rounds the aggregate keeps at
#: least this many of: imitation.max_samples / (steps_per_round x this), 500 with the defaults. At 4096
#: worlds one round of 400 steps (1.6 M samples) is more than max_samples (1 M), and DAgger's aggregate
#: would be the last round alone
GPU_MIN_ROUNDS_KEPT = 5


def imitation_num_envs(num_envs, device: str, icfg: ImitationCfg) -> int:
    """The collection's number of worlds: ``num_envs`` (an int, or auto: CPU_IMITATION_NUM_ENVS on the
    CPU, GPU_MIN_ROUNDS_KEPT's rule on a GPU). A ConfigError naming the keys when one round is more than
    imitation.max_samples (the aggregate could not hold it: DAgger would fit the last round only)."""
    if num_envs in (None, "auto"):
        if not str(device).startswith("cuda"):
            return CPU_IMITATION_NUM_ENVS
        return max(1, min(GPU_DEFAULT_NUM_ENVS, int(icfg.max_samples) // (int(icfg.steps_per_round) * GPU_MIN_ROUNDS_KEPT)))
    n = int(num_envs)
    if not icfg.teacher_only and n * int(icfg.steps_per_round) > int(icfg.max_samples):
        raise ConfigError(f"num_envs={n} x imitation.steps_per_round={icfg.steps_per_round} = "
                          f"{n * int(icfg.steps_per_round)} samples a round, more than imitation.max_samples="
                          f"{icfg.max_samples}: the aggregate would hold the last round alone. Raise "
                          f"imitation.max_samples or lower num_envs or imitation.steps_per_round "
                          f"(num_envs=auto: {CPU_IMITATION_NUM_ENVS} on the CPU, "
                          f"max_samples / ({GPU_MIN_ROUNDS_KEPT} x steps_per_round) on a GPU)")
    return n


def split_config(cfg: DictConfig) -> tuple[DictConfig, ImitationCfg]:
    """(the training config: everything but ``imitation``, the checkpoint's config; the imitation config)."""
    if "imitation" not in cfg:
        raise ConfigError("dhim-imitate needs the imitation group (configs/imitate.yaml)")
    icfg = from_dict(ImitationCfg, OmegaConf.to_container(cfg.imitation, resolve=True), "imitation")
    icfg.validate()
    train_cfg = OmegaConf.create({k: v for k, v in OmegaConf.to_container(cfg, resolve=True).items()
                                  if k not in ("imitation", "hydra")})
    return train_cfg, icfg


def collection_env_cfg(env_cfg, icfg: ImitationCfg):
    """The task's EnvCfg with the teacher's command, terrain and sim2real distribution."""
    r = dataclasses.replace
    cmd = env_cfg.commands
    if icfg.vx_range_mps is not None:
        cmd = r(cmd, vx_range_mps=list(icfg.vx_range_mps), vx_choices_mps=[])
    if icfg.h_cmd_range_m is not None:
        cmd = r(cmd, h_cmd_range_m=list(icfg.h_cmd_range_m))
    env_cfg = r(env_cfg, commands=cmd)
    if icfg.terrain is not None:
        try:
            env_cfg = r(env_cfg, terrain=terrain_preset(icfg.terrain))
        except ValueError as e:
            raise ConfigError(f"imitation.terrain: {e}") from e
    if icfg.sim2real is not None:
        try:
            s2r = sim2real_preset(icfg.sim2real, env_cfg.sim.gravity_mps2, f"imitation.sim2real[{icfg.sim2real}]")
        except ValueError as e:
            raise ConfigError(f"imitation.sim2real: {e}") from e
        env_cfg = r(env_cfg, sim2real=s2r)
    env_cfg.validate()
    return env_cfg


def place_worlds(env, icfg: ImitationCfg) -> None:
    """On a heightfield: every world on a column of ``terrain_types`` at a level 0..max_level
    (spread evenly, fixed: no curriculum during imitation)."""
    cur = env.curriculum
    if cur is None:
        return
    cur.enabled = False
    names = env.terrain_map.col_type_names()
    types = icfg.terrain_types or sorted(set(names), key=names.index)
    cols = [c for c, t in enumerate(names) if t in types]
    if not cols:
        raise ConfigError(f"imitation.terrain_types: none of {types} is in the terrain (its types: {sorted(set(names))})")
    top = cur.num_rows - 1 if icfg.max_level is None else min(int(icfg.max_level), cur.num_rows - 1)
    n = env.num_envs
    idx = torch.arange(n, device=env.device)
    cols_t = torch.tensor(cols, device=env.device)
    cur.cols.copy_(cols_t[idx % len(cols)])
    cur.levels.copy_((idx // len(cols)) % (top + 1))
    env.reset()


def imitate(cfg: DictConfig, run_dir: str):
    """Build the collection env and the models, run DAgger, write model_<k>.pt + config.yaml into
    ``run_dir`` (nothing with ``imitation.teacher_only``). Returns the ImitationRunner."""
    from dhim.algo.imitation import ImitationRunner
    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.sim.simulator import resolve_device
    from dhim.train import _require_hfield_fix, config_yaml

    train_cfg, icfg = split_config(cfg)
    device = resolve_device(str(train_cfg.device))
    n = imitation_num_envs(train_cfg.num_envs, device, icfg)
    train_cfg.num_envs = n
    train_cfg.device = device
    env_cfg = collection_env_cfg(build_env_cfg(train_cfg, num_envs=n), icfg)
    fix = _require_hfield_fix(train_cfg, env_cfg, None)
    torch.manual_seed(env_cfg.seed)
    log_dir = None if icfg.teacher_only else str(train_cfg.log_dir) if train_cfg.get("log_dir") else run_dir
    if log_dir is not None:
        os.makedirs(log_dir, exist_ok=True)
        (Path(log_dir) / "config.yaml").write_text(config_yaml(train_cfg, fix))
        (Path(log_dir) / "imitation.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(icfg)))
    print(f"[dhim] imitation: DAgger from {icfg.teacher}, device {device}, {n} worlds, {icfg.rounds} rounds of "
          f"{icfg.steps_per_round} steps; collection: terrain {env_cfg.terrain.kind}"
          f"{'' if icfg.terrain is None else ' (' + icfg.terrain + ')'}, sim2real {env_cfg.sim2real.name}, "
          f"v_x^cmd {env_cfg.commands.vx_range_mps}, h_cmd {env_cfg.commands.h_cmd_range_m}; "
          f"student: estimator {train_cfg.estimator.variant}; run dir {log_dir}", flush=True)
    env = LunarPronkEnv(env_cfg, device=device, episode_extras="accumulate")
    place_worlds(env, icfg)
    runner = ImitationRunner(env, build_runner_cfg(train_cfg), icfg, log_dir=log_dir, device=device,
                             config=OmegaConf.to_container(train_cfg, resolve=True), machine=machine_name(device))
    if icfg.teacher_only:
        runner.measure_teacher(icfg.steps_per_round)
        return runner
    t0 = time.perf_counter()
    runner.learn()
    print(f"[dhim] imitation done: {runner.rounds_done} rounds, {runner.samples_seen} samples, "
          f"{(time.perf_counter() - t0) / 60:.1f} min; checkpoint {log_dir}/model_{runner.rounds_done}.pt "
          f"(train.py init={log_dir} fine-tunes it)", flush=True)
    return runner
