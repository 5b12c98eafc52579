"""Batched evaluation of checkpoints: N episodes per terrain type and speed, Table I."""

from __future__ import annotations

import csv
import dataclasses
import math
import warnings
from pathlib import Path

import torch

from dhim.eval.metrics import FAIL_COLUMNS, SE_COLUMNS, TABLE_COLUMNS, EpisodeMetrics, format_table, mean_se
from dhim.inference import LoadedPolicy, eval_h_cmd, load_policy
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

    def validate(self) -> None:
        """The checks that need no checkpoint; messages name the scripts/evaluate.py flag."""
        if self.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {self.episodes}")
        if not self.speeds:
            raise ValueError("--speeds needs at least one speed")
        bad = [v for v in self.speeds if not (math.isfinite(v) and v >= 0.0)]
        if bad:
            raise ValueError(f"--speeds must be finite and >= 0 m/s, got {bad}")
        if self.types is not None:
            if not self.types:
                raise ValueError("--types needs at least one terrain type")
            unknown = [t for t in self.types if t not in TERRAIN_TYPES]
            if unknown:
                raise ValueError(f"--types: unknown terrain type {', '.join(map(repr, unknown))} "
                                 f"(types: {', '.join(TERRAIN_TYPES)})")
        if self.levels is not None:
            if not self.levels:
                raise ValueError("--levels needs at least one difficulty row")
            neg = [lv for lv in self.levels if lv < 0]
            if neg:
                raise ValueError(f"--levels must be >= 0, got {neg}")
        if self.h_cmd_m is not None and not (math.isfinite(self.h_cmd_m) and self.h_cmd_m > 0.0):
            raise ValueError(f"--h-cmd must be a height > 0 m, got {self.h_cmd_m}")
        if self.episode_length_s is not None and not (math.isfinite(self.episode_length_s) and self.episode_length_s > 0.0):
            raise ValueError(f"--episode-length-s must be > 0 s, got {self.episode_length_s}")


@dataclasses.dataclass
class EvalPlan:
    """What ``evaluate_checkpoint`` runs for one checkpoint, known before any simulator exists."""

    types: list[str]  #: terrain types evaluated (["plane"] on a plane)
    num_rows: int | None  #: difficulty rows of the terrain (None: a plane)
    num_envs: int  #: episodes x types x speeds, one world each


def plan_evaluation(path: str, spec: EvalSpec) -> EvalPlan:
    """Check ``spec`` against the checkpoint's terrain (or the ``--terrain`` preset) from its
    config alone: a bad ``--types``, ``--levels``, ``--terrain`` or ``--sim2real`` fails here,
    naming the flag, before a terrain is generated or a simulator is built."""
    from omegaconf import OmegaConf

    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.config import group_options, terrain_preset
    from dhim.terrain.config import TerrainCfg
    from dhim.terrain.grid import column_types
    from dhim.utils.config import from_dict

    spec.validate()
    ck = load_checkpoint(find_checkpoint(path))
    if spec.terrain is not None:
        try:
            t = terrain_preset(spec.terrain)
        except ValueError as e:
            raise ValueError(f"--terrain: {e}") from e
    else:
        t = from_dict(TerrainCfg, OmegaConf.to_container(OmegaConf.create(ck["config"]["terrain"]), resolve=True),
                      "terrain")
    t.validate("terrain")
    if spec.sim2real is not None and spec.sim2real not in group_options("sim2real"):
        raise ValueError(f"--sim2real: unknown group {spec.sim2real!r} "
                         f"(options: {', '.join(group_options('sim2real'))}, trained)")
    where = f"the terrain of {path}" if spec.terrain is None else f"terrain {spec.terrain!r}"
    if t.kind == "plane":
        present, rows = ["plane"], None
        if spec.levels is not None:
            raise ValueError(f"--levels: {where} is a plane, it has no difficulty rows")
    else:
        # the layout generate_terrain builds (TerrainMap.col_types), without building it
        present = sorted({TERRAIN_TYPES[i] for i in column_types(t.proportions, t.num_cols)}, key=TERRAIN_TYPES.index)
        rows = t.num_rows
        bad = [lv for lv in spec.levels or () if not 0 <= lv < rows]
        if bad:
            raise ValueError(f"--levels {' '.join(map(str, bad))}: {where} has difficulty rows 0..{rows - 1}")
    if spec.types is not None:
        missing = [x for x in spec.types if x not in present]
        if missing:
            raise ValueError(f"--types {' '.join(missing)}: not in {where} (its types: {', '.join(present)})")
    types = list(dict.fromkeys(spec.types)) if spec.types is not None else present
    return EvalPlan(types=types, num_rows=rows, num_envs=spec.episodes * len(types) * len(spec.speeds))


def spread_episodes(episode: torch.Tensor, cols: torch.Tensor, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(column, row) of each episode index of one (type, speed) cell: the type's columns cycle
    fastest, then the rows, so any ``len(cols) * len(rows)`` consecutive episodes visit every
    (column, row) pair once (indexing both by ``episode % len`` would pair column parity
    with row parity when the counts share a factor)."""
    nc = len(cols)
    return cols[episode % nc], rows[(episode // nc) % len(rows)]


def evaluate_checkpoint(path: str, spec: EvalSpec) -> dict:
    """Run the protocol; returns {"overall": summary, "cells": [(type, speed, summary)], ...}."""
    plan = plan_evaluation(path, spec)
    types, n = plan.types, plan.num_envs
    h_mid = None

    def edit(env_cfg):
        nonlocal h_mid
        lo, hi = env_cfg.commands.h_cmd_range_m
        h_mid = spec.h_cmd_m if spec.h_cmd_m is not None else eval_h_cmd((lo, hi))
        if not lo <= h_mid <= hi:
            warnings.warn(f"--h-cmd {h_mid} m is outside the training range [{lo}, {hi}] m", stacklevel=3)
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
        names = env.terrain_map.col_type_names()
        assert set(types) <= set(names) and cur.num_rows == plan.num_rows, (types, names, plan)
        rows = list(spec.levels) if spec.levels is not None else list(range(cur.num_rows))
        rows_t = torch.tensor(rows, device=dev)
        for ti, name in enumerate(types):
            cols = torch.tensor([c for c, t in enumerate(names) if t == name], device=dev)
            sel = type_of == ti
            cur.cols[sel], cur.levels[sel] = spread_episodes(episode_of[sel], cols, rows_t)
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
            "episodes": n, "per_episode": {k: v.cpu() for k, v in metrics.result.items()}}


#: per-episode quantities compared episode by episode between checkpoints (paired_differences)
PAIRED = (("Jumps/ep.", "jumps"), ("Survival (s)", "survival_s"))


def paired_differences(results: list[tuple[str, dict]]) -> list[tuple[str, dict[str, float]]]:
    """Each later checkpoint against the first, episode by episode: one run of the protocol gives every
    checkpoint the same episodes (cell, level, column, commands), so the difference of a per-episode
    quantity has a far smaller error than the two columns' errors together. (label, {column: mean
    difference, "<column> SE": its standard error}); [] for one checkpoint. A checkpoint whose episodes
    are not the first's (its own training terrain: other types) is left out."""
    if len(results) < 2:
        return []
    def layout(r: dict) -> tuple:
        return r["episodes"], [(name, v, s["episodes"]) for name, v, s in r["cells"]]

    first = results[0][1]
    base, base_layout = first["per_episode"], layout(first)
    out = []
    for label, r in results[1:]:
        if layout(r) != base_layout:
            continue
        row = {}
        for column, key in PAIRED:
            d = r["per_episode"][key] - base[key]
            row[column], row[f"{column} SE"] = float(d.mean()), mean_se(d)
        out.append((label, row))
    return out


def write_tables(results: list[tuple[str, dict]], out_dir: str | None) -> str:
    """Markdown (returned) + CSV/MD files of Table I, and the per-type/speed breakdown."""
    table = format_table([(label, r["overall"]) for label, r in results])
    lines = ["## Table I (simulation)", "", table, "",
             "(± one standard error over each row's episodes)", ""]
    paired = paired_differences(results)
    if paired:
        cols = tuple(c for c, _ in PAIRED)
        lines += [f"### against {results[0][0]}, episode by episode (the same episodes; difference ± its standard error)",
                  "", format_table(paired, columns=cols), ""]
    lines += ["### failed landings by cause (share of all landings beyond the roll/pitch tolerance that way; "
              "one may count twice)", "", format_table([(label, r["overall"]) for label, r in results],
                                                       columns=FAIL_COLUMNS), ""]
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
            se = [f"{c} SE" for c in SE_COLUMNS]
            w.writerow(["label", "checkpoint", "terrain", "speed_mps", *TABLE_COLUMNS, "episodes", *se, *FAIL_COLUMNS])
            for label, r in results:
                w.writerow([label, r["path"], "all", "all", *[_num(r["overall"][c]) for c in TABLE_COLUMNS],
                            r["overall"]["episodes"], *[_num(r["overall"][c]) for c in (*se, *FAIL_COLUMNS)]])
                for name, v, s in r["cells"]:
                    w.writerow([label, r["path"], name, v, *[_num(s[c]) for c in TABLE_COLUMNS], s["episodes"],
                                *[_num(s[c]) for c in (*se, *FAIL_COLUMNS)]])
    return md


def _num(v: float) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else f"{v:.6g}"
