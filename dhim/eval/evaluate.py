"""Batched evaluation of checkpoints: N episodes per terrain type and speed, Table I."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import torch

from dhim.eval.metrics import TABLE_COLUMNS, EpisodeMetrics, format_table
from dhim.eval.policy import LoadedPolicy, load_policy
from dhim.terrain.config import TERRAIN_TYPES


@dataclasses.dataclass
class EvalSpec:
    episodes: int = 100  #: per (terrain type, speed) cell
    speeds: tuple[float, ...] = (0.3, 0.5, 0.7)
    types: tuple[str, ...] | None = None  #: terrain types to use (default: all in the terrain)
    levels: tuple[int, ...] | None = None  #: difficulty rows to spread episodes over (default: all)
    h_cmd_m: float | None = None  #: commanded apex height (default: middle of the training range)
    terrain: str | None = None  #: a terrain preset instead of the training terrain
    sim2real: str | None = "none"  #: sim2real group during evaluation (None: as trained)
    seed: int = 12345
    device: str = "auto"
    episode_length_s: float | None = None  #: shorter episodes for smoke tests (default: as trained, 20 s)


def _terrain_types_of(path: str, spec: EvalSpec) -> tuple[list[str], int]:
    """(types present, number of envs) without building a simulator."""
    from omegaconf import OmegaConf

    from dhim.eval.policy import terrain_override
    from dhim.terrain.config import TerrainCfg
    from dhim.terrain.grid import column_types
    from dhim.train import find_checkpoint, load_checkpoint
    from dhim.utils.config import from_dict

    ck = load_checkpoint(find_checkpoint(path))
    tcfg = terrain_override(spec.terrain) or OmegaConf.to_container(OmegaConf.create(ck["config"]["terrain"]))
    t = from_dict(TerrainCfg, tcfg, "terrain")
    if t.kind == "plane":
        present = ["plane"]
    else:
        present = sorted({TERRAIN_TYPES[i] for i in column_types(t.proportions, t.num_cols)}, key=TERRAIN_TYPES.index)
    types = [x for x in (spec.types or present) if x in present]
    if not types:
        raise ValueError(f"none of the asked terrain types {spec.types} is in the terrain ({present})")
    return types, spec.episodes * len(types) * len(spec.speeds)


def evaluate_checkpoint(path: str, spec: EvalSpec) -> dict:
    """Run the protocol; returns {"overall": summary, "cells": [(type, speed, summary)], ...}."""
    types, n = _terrain_types_of(path, spec)
    h_mid = None

    def edit(env_cfg):
        nonlocal h_mid
        lo, hi = env_cfg.commands.h_cmd_range_m
        h_mid = spec.h_cmd_m if spec.h_cmd_m is not None else 0.5 * (lo + hi)
        if spec.episode_length_s is not None:
            env_cfg = dataclasses.replace(env_cfg, episode_length_s=float(spec.episode_length_s))
        return env_cfg

    pol: LoadedPolicy = load_policy(path, device=spec.device, num_envs=n, terrain=spec.terrain,
                                    env_cfg_edit=edit, sim2real=spec.sim2real)
    env = pol.env
    dev = env.device
    env.gen.manual_seed(spec.seed)
    idx = torch.arange(n, device=dev)
    per_type = spec.episodes * len(spec.speeds)
    type_of = idx // per_type
    speed_of = (idx % per_type) // spec.episodes
    episode_of = idx % spec.episodes
    speeds = torch.tensor(spec.speeds, device=dev, dtype=torch.float32)
    env.fixed_vx_cmd = speeds[speed_of]
    env.fixed_h_cmd = torch.full((n,), float(h_mid), device=dev)
    cur = env.curriculum
    if cur is not None:
        cur.enabled = False
        col_types = env.terrain_map.col_types
        rows = list(spec.levels) if spec.levels is not None else list(range(cur.num_rows))
        rows_t = torch.tensor(rows, device=dev)
        for ti, name in enumerate(types):
            cols = torch.tensor([c for c in range(len(col_types)) if TERRAIN_TYPES[col_types[c]] == name], device=dev)
            sel = type_of == ti
            e = episode_of[sel]
            cur.cols[sel] = cols[e % len(cols)]
            cur.levels[sel] = rows_t[e % len(rows_t)]
    metrics = EpisodeMetrics(n, dev)
    with torch.inference_mode():
        obs, _ = env.reset()
        for t in range(env.max_episode_length + 1):
            actions = pol.act(obs)
            metrics.add_estimates(pol.estimates(), obs["est_target"])
            obs, _, dones, _ = env.step(actions)
            metrics.add_episode_ends(dones, env.last_episode)
            if t % 50 == 49 and metrics.all_done:
                break
    cells = []
    for ti, name in enumerate(types):
        for si, v in enumerate(spec.speeds):
            cells.append((name, v, metrics.summary((type_of == ti) & (speed_of == si))))
    by_type = [(name, metrics.summary(type_of == ti)) for ti, name in enumerate(types)]
    by_speed = [(v, metrics.summary(speed_of == si)) for si, v in enumerate(spec.speeds)]
    return {"path": pol.path, "variant": pol.variant, "iteration": int(pol.ckpt["iter"]), "h_cmd_m": h_mid,
            "overall": metrics.summary(), "cells": cells, "by_type": by_type, "by_speed": by_speed,
            "episodes": n}


def write_tables(results: list[tuple[str, dict]], out_dir: str | None) -> str:
    """Markdown (returned) + CSV/MD files of Table I, and the per-type/speed breakdown."""
    table = format_table([(label, r["overall"]) for label, r in results])
    lines = ["## Table I (simulation)", "", table, ""]
    for label, r in results:
        lines += [f"### {label}: by terrain type", "",
                  format_table([(name, s) for name, s in r["by_type"]], first="Terrain"), "",
                  f"### {label}: by speed (m/s)", "",
                  format_table([(f"{v:.1f}", s) for v, s in r["by_speed"]], first="Speed"), ""]
    md = "\n".join(lines)
    if out_dir:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table1.md").write_text(md)
        with open(out / "table1.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["label", "checkpoint", "terrain", "speed_mps", *TABLE_COLUMNS, "episodes"])
            for label, r in results:
                w.writerow([label, r["path"], "all", "all", *[_num(r["overall"][c]) for c in TABLE_COLUMNS],
                            r["overall"]["episodes"]])
                for name, v, s in r["cells"]:
                    w.writerow([label, r["path"], name, v, *[_num(s[c]) for c in TABLE_COLUMNS], s["episodes"]])
    return md


def _num(v: float) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else f"{v:.6g}"
