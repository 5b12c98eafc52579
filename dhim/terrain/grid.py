"""Assembly of the patch grid into one heightfield, with spawn origins per patch.

Rows (along world x) are difficulty levels, row r at ``d_r = lerp(difficulty_min,
difficulty_max, r / (num_rows - 1))``; columns (along world y) are terrain types in fixed
proportions (shares by type name), in contiguous blocks in the order of TERRAIN_TYPES (the
registry's, dhim/terrain/subterrains.py; as legged_gym). A flat
border of ``border_m`` surrounds the grid. Every patch draws from its own generator, seeded
by (seed, row, col), so the terrain is a deterministic function of (cfg, seed).

``kind`` does not change the layout: "random" differs from "curriculum" only in that the
curriculum never moves the envs (dhim/terrain/curriculum.py, ``enabled=False``); for "plane"
the heights are all 0 (the simulator uses a plane instead) and the patch origins still give
a grid of spawn points at z = 0.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dhim.terrain.config import TERRAIN_TYPES, TerrainCfg, TerrainMap
from dhim.terrain.subterrains import make_patch

__all__ = [
    "TerrainMap",
    "column_types",
    "generate_terrain",
    "height_at",
    "patch_rng",
    "patch_slices",
    "row_difficulties",
]


def row_difficulties(cfg: TerrainCfg) -> np.ndarray:
    """d of each row: linear from difficulty_min (row 0) to difficulty_max (last row).
    A single row gets difficulty_max."""
    if cfg.num_rows == 1:
        return np.array([cfg.difficulty_max], dtype=np.float64)
    t = np.arange(cfg.num_rows) / (cfg.num_rows - 1)
    return cfg.difficulty_min + (cfg.difficulty_max - cfg.difficulty_min) * t


def column_types(proportions: Mapping[str, float], num_cols: int) -> np.ndarray:
    """Type index of each column (into TERRAIN_TYPES) from the shares by type name (a type
    left out gets none): shares normalised, counts by largest remainder (so each count is
    within one column of ``share * num_cols``, exact when that is an integer), laid out in
    contiguous blocks in TERRAIN_TYPES order."""
    unknown = [k for k in proportions if k not in TERRAIN_TYPES]
    if unknown:
        raise ValueError(f"unknown terrain type {unknown[0]!r} in proportions (types: {list(TERRAIN_TYPES)})")
    p = np.asarray([float(proportions.get(name, 0.0)) for name in TERRAIN_TYPES], dtype=np.float64)
    if (p < 0).any() or p.sum() <= 0:
        raise ValueError(f"proportions must be non-negative shares, not all 0, got {dict(proportions)}")
    quota = p / p.sum() * num_cols
    counts = np.floor(quota + 1e-9).astype(np.int64)
    remainder = quota - counts
    # Largest remainders first; ties go to the earlier type (stable sort).
    order = np.argsort(-remainder, kind="stable")
    for i in order[: num_cols - counts.sum()]:
        counts[i] += 1
    return np.repeat(np.arange(len(TERRAIN_TYPES)), counts)


def patch_rng(seed: int, row: int, col: int) -> np.random.Generator:
    """The generator of patch (row, col): independent of every other patch."""
    return np.random.default_rng([int(seed) % (2**63), int(row), int(col)])


def patch_slices(cfg: TerrainCfg, row: int, col: int) -> tuple[slice, slice]:
    """Vertex index ranges of patch (row, col) in ``heights_m`` (edges included)."""
    n, b = cfg.cells_per_patch, cfg.border_cells
    return slice(b + row * n, b + (row + 1) * n + 1), slice(b + col * n, b + (col + 1) * n + 1)


def height_at(heights_m: np.ndarray, cell_size_m: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear height of the vertex grid at world (x, y) (clamped to the grid)."""
    x = np.asarray(x, dtype=np.float64) / cell_size_m
    y = np.asarray(y, dtype=np.float64) / cell_size_m
    nx, ny = heights_m.shape
    x = np.clip(x, 0.0, nx - 1.0)
    y = np.clip(y, 0.0, ny - 1.0)
    i = np.clip(np.floor(x).astype(np.int64), 0, nx - 2)
    j = np.clip(np.floor(y).astype(np.int64), 0, ny - 2)
    tx, ty = x - i, y - j
    h = heights_m.astype(np.float64)
    return (h[i, j] * (1 - tx) + h[i + 1, j] * tx) * (1 - ty) + (h[i, j + 1] * (1 - tx) + h[i + 1, j + 1] * tx) * ty


def generate_terrain(cfg: TerrainCfg, seed: int | None = None) -> TerrainMap:
    """Build the whole terrain: deterministic in (cfg, seed); ``seed=None`` uses ``cfg.seed``."""
    cfg.validate("terrain")
    seed = cfg.seed if seed is None else int(seed)
    n, b = cfg.cells_per_patch, cfg.border_cells
    nx = cfg.num_rows * n + 2 * b + 1
    ny = cfg.num_cols * n + 2 * b + 1
    heights = np.zeros((nx, ny), dtype=np.float32)
    row_d = row_difficulties(cfg)
    col_t = column_types(cfg.proportions, cfg.num_cols)
    if cfg.kind != "plane":
        for r in range(cfg.num_rows):
            for c in range(cfg.num_cols):
                patch = make_patch(TERRAIN_TYPES[col_t[c]], row_d[r], patch_rng(seed, r, c), cfg)
                heights[patch_slices(cfg, r, c)] = patch.astype(np.float32)
    cell = cfg.cell_size_m
    cx = (b + (np.arange(cfg.num_rows) + 0.5) * n) * cell
    cy = (b + (np.arange(cfg.num_cols) + 0.5) * n) * cell
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    gz = height_at(heights, cell, gx, gy)
    origins = np.stack([gx, gy, gz], axis=-1).astype(np.float32)
    return TerrainMap(
        heights_m=heights,
        cell_size_m=cell,
        patch_origins=origins,
        row_difficulty=row_d,
        col_types=col_t,
        size_m=((nx - 1) * cell, (ny - 1) * cell),
    )
