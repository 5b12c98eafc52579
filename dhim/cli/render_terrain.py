"""Render the procedural terrain to a PNG so a person can check it by eye.

    dhim-render-terrain --out terrain.png [--seed N] [--preset NAME] [--closeup-d D]
    (or python scripts/render_terrain.py ...)

Left: a hillshaded plan view of the whole grid (world x to the right = rows = difficulty,
world y up = columns = terrain types), spawn points as dots. Right: one close-up of each of
the terrain types (the registry, dhim/terrain/subterrains.py) at difficulty D (default 0.8),
labelled with type, d and height range.
``--preset`` loads configs/terrain/NAME.yaml (e.g. curriculum, mare_plains, crater);
without it the TerrainCfg defaults (= curriculum.yaml) are used.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dhim.terrain import (
    TERRAIN_LABELS,
    TERRAIN_TYPES,
    TerrainCfg,
    generate_terrain,
    make_patch,
)
from dhim.terrain.grid import patch_rng


def load_cfg(preset: str | None) -> TerrainCfg:
    if preset is None:
        return TerrainCfg()
    from dhim.config import terrain_preset

    try:
        return terrain_preset(preset)
    except ValueError as e:
        raise SystemExit(f"--preset: {e}") from None


def shaded(ax, heights: np.ndarray, cell: float, vmin: float, vmax: float):
    """Hillshade (light from the north-west) blended over a height colour map; x right, y up."""
    from matplotlib import colormaps, colors

    ls = colors.LightSource(azdeg=315, altdeg=40)
    h = heights.T.astype(np.float64)  # rows of the image = world y, columns = world x
    rgb = ls.shade(
        h,
        cmap=colormaps["cividis"],
        norm=colors.Normalize(vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1e-3),
        vert_exag=1.0,
        dx=cell,
        dy=cell,
        blend_mode="soft",
        fraction=0.6,
    )
    nx, ny = heights.shape
    return ax.imshow(rgb, origin="lower", extent=(0, (nx - 1) * cell, 0, (ny - 1) * cell), interpolation="nearest")


def render(cfg: TerrainCfg, seed: int, out: Path, closeup_d: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colormaps, colors

    terrain = generate_terrain(cfg, seed)
    h = terrain.heights_m
    cell = terrain.cell_size_m
    n, b = cfg.cells_per_patch, cfg.border_cells

    fig = plt.figure(figsize=(22, 14), dpi=110)
    close_rows = max(3, -(-len(TERRAIN_TYPES) // 3))  # three close-ups per row
    grid = fig.add_gridspec(close_rows, 6, width_ratios=[1.9, 0.06, 0.12, 1, 1, 1], wspace=0.45, hspace=0.4)
    ax = fig.add_subplot(grid[:, 0])
    lo, hi = float(h.min()), float(h.max())
    shaded(ax, h, cell, lo, hi)
    o = terrain.patch_origins
    ax.plot(o[..., 0].ravel(), o[..., 1].ravel(), ".", color="tab:red", ms=2.5)
    ax.set_xticks((b + (np.arange(cfg.num_rows) + 0.5) * n) * cell)
    ax.set_xticklabels(
        [f"r{r} d={d:.2f}" for r, d in enumerate(terrain.row_difficulty)], fontsize=7, rotation=60, ha="right"
    )
    ax.set_yticks((b + (np.arange(cfg.num_cols) + 0.5) * n) * cell)
    ax.set_yticklabels([f"c{c} {TERRAIN_LABELS[TERRAIN_TYPES[t]]}" for c, t in enumerate(terrain.col_types)], fontsize=7)
    ax.set_xlabel("world x (m): rows = difficulty levels")
    ax.set_ylabel("world y: columns = terrain types")
    ax.set_title(
        f"{cfg.kind} terrain, {cfg.num_rows}x{cfg.num_cols} patches of {cfg.patch_size_m:g} m, "
        f"cell {cell:g} m, border {cfg.border_m:g} m, seed {seed}\n"
        f"{h.shape[0]}x{h.shape[1]} vertices, {terrain.size_m[0]:g} m x {terrain.size_m[1]:g} m, "
        f"heights {lo:+.2f}..{hi:+.2f} m (red: spawn points)",
        fontsize=9,
    )
    cax = fig.add_subplot(grid[:, 1])
    fig.colorbar(cm.ScalarMappable(colors.Normalize(lo, hi), colormaps["cividis"]), cax=cax, label="height (m)")

    for k, name in enumerate(TERRAIN_TYPES):
        axk = fig.add_subplot(grid[k // 3, 3 + k % 3])
        patch = make_patch(name, closeup_d, patch_rng(seed, 10_000, k), cfg)
        plo, phi = float(patch.min()), float(patch.max())
        # Common colour range per close-up, at least +-5 cm so near-flat patches are not
        # stretched into false relief.
        span = max(phi - plo, 0.1)
        mid = 0.5 * (plo + phi)
        shaded(axk, patch, cell, mid - span / 2, mid + span / 2)
        axk.set_title(f"{TERRAIN_LABELS[name]}  d={closeup_d:.2f}\nheights {plo:+.3f}..{phi:+.3f} m", fontsize=9)
        axk.tick_params(labelsize=7)
        axk.set_xlabel("x (m)", fontsize=7)
        axk.set_ylabel("y (m)", fontsize=7)
    fig.suptitle(f"dhim lunar terrain: full grid (left) and the {len(TERRAIN_TYPES)} types (right)", fontsize=12)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="PNG file to write")
    ap.add_argument("--seed", type=int, default=None, help="terrain seed (default: the config's)")
    ap.add_argument("--preset", default=None, help="configs/terrain/NAME.yaml to render")
    ap.add_argument("--closeup-d", type=float, default=0.8, help="difficulty of the close-ups")
    args = ap.parse_args(argv)
    cfg = load_cfg(args.preset)
    seed = cfg.seed if args.seed is None else args.seed
    render(cfg, seed, args.out, args.closeup_d)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
