"""The nine sub-terrain types: each ``fn(d, rng, cfg) -> heights`` of one square patch, and
their registry ``SUBTERRAINS`` — the one list of terrain types: ``TERRAIN_TYPES`` (their order:
the column blocks of the grid, the tie-break of the column counts), the names that
``proportions`` and ``--types`` accept and the labels of the renders all come from it. A new
type is one function here under ``@subterrain("Label")`` (plus its share in the default of
``TerrainCfg.proportions``, which configs/terrain/curriculum.yaml is, and its test).

A patch is ``cfg.patch_size_m`` on a side, sampled at its vertices: shape (n + 1, n + 1) with
n = patch_size_m / cell_size_m, sample (i, j) at patch-local (i * cell, j * cell) metres,
float64 metres. Every patch's outer ring of vertices is exactly 0 (the common base level),
so neighbouring patches meet without cliffs whatever their types: continuous features
(roughness, fBm, the crater's outer flank) are faded out over the ``edge_blend_m`` ring by a
smoothstep window; slopes are pyramids that start at level 0 at the edge; obstacles are kept
out of the ring. Only Discrete Obstacles has vertical steps, all inside the patch.

Difficulty d in [0, 1] enters only through ``lerp(pair, d)`` of the config's
``(at d=0, at d=1)`` pairs, so every attribute — inclination, crater depth/rim/curvature,
obstacle height and count, roughness and fBm amplitude — is linear in d. The random draws of
a type never depend on d: the same generator state gives the same layout at every d, scaled.
The ranges and why d = 1 is hard but jumpable for a lunar-gravity A1 are in
dhim/terrain/config.py, next to the fields.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dhim.terrain.noise import fbm_2d

if TYPE_CHECKING:  # dhim.terrain.config imports this registry
    from dhim.terrain.config import TerrainCfg

SubTerrainFn = Callable[[float, np.random.Generator, "TerrainCfg"], np.ndarray]


@dataclass(frozen=True)
class SubTerrain:
    """One registered terrain type: its generator and the label renders and tables show."""

    name: str
    label: str
    fn: SubTerrainFn


#: name -> SubTerrain, in registration (= definition) order: the order of TERRAIN_TYPES
SUBTERRAINS: dict[str, SubTerrain] = {}


def subterrain(label: str) -> Callable[[SubTerrainFn], SubTerrainFn]:
    """Register the decorated ``fn(d, rng, cfg) -> heights`` as terrain type ``fn.__name__``."""

    def register(fn: SubTerrainFn) -> SubTerrainFn:
        if fn.__name__ in SUBTERRAINS:
            raise ValueError(f"terrain type {fn.__name__!r} is registered twice")
        SUBTERRAINS[fn.__name__] = SubTerrain(fn.__name__, label, fn)
        return fn

    return register


def lerp(pair: tuple[float, float] | list[float], d: float) -> float:
    """value(d) = v0 + (v1 - v0) * d for a config pair (at d=0, at d=1)."""
    v0, v1 = pair
    return float(v0) + (float(v1) - float(v0)) * float(d)


# --------------------------------------------------------------------------- geometry helpers


def patch_coords(cfg: TerrainCfg) -> tuple[np.ndarray, np.ndarray]:
    """Patch-local vertex coordinates (u, v) in metres, each shape (n + 1, n + 1), 'ij' indexing."""
    n = cfg.cells_per_patch
    c = np.arange(n + 1) * cfg.cell_size_m
    return np.meshgrid(c, c, indexing="ij")


def edge_distance(cfg: TerrainCfg) -> np.ndarray:
    """Distance (m) of each vertex to the nearest patch edge (0 on the boundary ring)."""
    u, v = patch_coords(cfg)
    size = cfg.cells_per_patch * cfg.cell_size_m
    return np.minimum(np.minimum(u, size - u), np.minimum(v, size - v))


def edge_window(cfg: TerrainCfg) -> np.ndarray:
    """Smoothstep from 0 on the patch boundary to 1 at ``edge_blend_m`` inside it."""
    e = edge_distance(cfg)
    if cfg.edge_blend_m <= 0.0:
        return (e > 1e-9).astype(np.float64)
    t = np.clip(e / cfg.edge_blend_m, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def centre_distance(cfg: TerrainCfg) -> np.ndarray:
    """Radial distance (m) of each vertex from the patch centre."""
    u, v = patch_coords(cfg)
    half = cfg.cells_per_patch * cfg.cell_size_m / 2.0
    return np.hypot(u - half, v - half)


def uniform_roughness(amplitude_m: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """legged_gym's random_uniform_terrain: U(-a, a) on a ``roughness_lattice_m`` lattice,
    bilinearly interpolated to the vertices (not faded at the edges; callers apply the window)."""
    n = cfg.cells_per_patch
    size = n * cfg.cell_size_m
    m = int(math.ceil(size / cfg.roughness_lattice_m - 1e-9)) + 1
    lattice = rng.uniform(-1.0, 1.0, size=(m, m))
    s = np.arange(n + 1) * (cfg.cell_size_m / cfg.roughness_lattice_m)
    i0 = np.clip(np.floor(s).astype(np.int64), 0, m - 2)
    t = s - i0
    a = lattice[i0][:, i0]
    b = lattice[i0 + 1][:, i0]
    c = lattice[i0][:, i0 + 1]
    dd = lattice[i0 + 1][:, i0 + 1]
    tx = t[:, None]
    ty = t[None, :]
    unit = (a * (1 - tx) + b * tx) * (1 - ty) + (c * (1 - tx) + dd * tx) * ty
    return amplitude_m * unit


def fbm_patch(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """The fBm field of one patch at difficulty d (octave-0 amplitude ``lerp(perlin_z_scale_m, d)``)."""
    n = cfg.cells_per_patch
    return fbm_2d(
        (n + 1, n + 1),
        cfg.cell_size_m,
        cfg.perlin_f0_per_patch / cfg.patch_size_m,
        cfg.perlin_lacunarity,
        cfg.perlin_gain,
        cfg.perlin_octaves,
        lerp(cfg.perlin_z_scale_m, d),
        rng,
    )


def slope_tan(d: float, cfg: TerrainCfg) -> float:
    """Rise per run of the slope types at difficulty d."""
    return math.tan(math.radians(lerp(cfg.slope_deg, d)))


def pyramid(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """legged_gym's pyramid_sloped_terrain: inclination ``slope_deg(d)`` from level 0 at the
    edge up to (or, with probability ``slope_down_prob``, down to) a central platform of side
    ``platform_size_m``. Four planar faces meeting on the diagonals."""
    sign = -1.0 if rng.random() < cfg.slope_down_prob else 1.0
    size = cfg.cells_per_patch * cfg.cell_size_m
    run = (size - cfg.platform_size_m) / 2.0
    return sign * slope_tan(d, cfg) * np.minimum(edge_distance(cfg), run)


def crater_profile(
    r: np.ndarray,
    depth_m: float,
    rim_height_m: float,
    rim_radius_m: float,
    curvature: float,
    falloff_m: float,
) -> np.ndarray:
    """Exponential crater profile h(r), metres.

    Bowl (r <= R): h = -D + W (e^(k r/R) - 1) / (e^k - 1), W = D + H: the minimum -D at the
    centre, rising monotonically (steeper and steeper outwards) to the rim crest H at r = R.
    The curvature coefficient k shapes the wall: k -> 0 is a cone, large k a flat floor with
    a steep wall near the rim (steepest slope W/R * k e^k/(e^k - 1), at the crest).
    Outer flank (r > R): h = H e^(-(r - R)/L), continuous at the crest.
    """
    r = np.asarray(r, dtype=np.float64)
    w = depth_m + rim_height_m
    rho = np.minimum(r, rim_radius_m) / rim_radius_m
    if curvature < 1e-9:
        bowl = -depth_m + w * rho
    else:
        bowl = -depth_m + w * np.expm1(curvature * rho) / math.expm1(curvature)
    outer = rim_height_m * np.exp(-np.maximum(r - rim_radius_m, 0.0) / falloff_m)
    return np.where(r <= rim_radius_m, bowl, outer)


def crater_params(d: float, cfg: TerrainCfg) -> dict[str, float]:
    """The arguments of :func:`crater_profile` at difficulty d."""
    return dict(
        depth_m=lerp(cfg.crater_depth_m, d),
        rim_height_m=lerp(cfg.crater_rim_height_m, d),
        rim_radius_m=cfg.crater_rim_radius_m,
        curvature=lerp(cfg.crater_curvature, d),
        falloff_m=cfg.crater_rim_falloff_m,
    )


# --------------------------------------------------------------------------- the nine types (registered in this order)


@subterrain("Pure Flat")
def pure_flat(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Exactly level ground at 0, at every d (the control case)."""
    n = cfg.cells_per_patch
    return np.zeros((n + 1, n + 1))


@subterrain("Flat")
def flat(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Level ground with uniform random roughness of half-range ``roughness_m(d)`` (legged_gym)."""
    return uniform_roughness(lerp(cfg.roughness_m, d), rng, cfg) * edge_window(cfg)


@subterrain("Perlin Flat")
def perlin_flat(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Level ground with the fBm lunar texture, octave-0 amplitude ``perlin_z_scale_m(d)``."""
    return fbm_patch(d, rng, cfg) * edge_window(cfg)


@subterrain("Smooth Slope")
def smooth_slope(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Pyramid (or pit) of inclination ``slope_deg(d)``; planar faces, no roughness."""
    return pyramid(d, rng, cfg)


@subterrain("Rough Slope")
def rough_slope(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Smooth Slope plus the uniform roughness of Flat (legged_gym's rough slope)."""
    base = pyramid(d, rng, cfg)
    return base + uniform_roughness(lerp(cfg.roughness_m, d), rng, cfg) * edge_window(cfg)


@subterrain("Perlin Slope")
def perlin_slope(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Smooth Slope plus the fBm texture of Perlin Flat."""
    base = pyramid(d, rng, cfg)
    return base + fbm_patch(d, rng, cfg) * edge_window(cfg)


def obstacle_blocks(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """The blocks of :func:`discrete_obstacles`: array (count, 5) of x0, x1, y0, y1 (patch-local
    metres) and height h (m, sign = block or hole).

    ``count = round(obstacle_count(d))``; |h| = U(1/2, 1) * obstacle_height_m(d). Blocks lie
    inside the ``edge_blend_m`` ring and off the central platform. Block i is drawn the same way
    at every d, so a harder patch holds the easier one's blocks, taller, plus more.
    """
    count = int(round(lerp(cfg.obstacle_count, d)))
    h = lerp(cfg.obstacle_height_m, d)
    size = cfg.cells_per_patch * cfg.cell_size_m
    lo, hi = cfg.edge_blend_m, size - cfg.edge_blend_m
    p0 = (size - cfg.platform_size_m) / 2.0
    p1 = (size + cfg.platform_size_m) / 2.0
    blocks = []
    attempts = 0
    while len(blocks) < count:
        attempts += 1
        if attempts > 1000 * max(count, 1):
            raise RuntimeError("discrete_obstacles: no room for the blocks; shrink obstacle_side_max_m")
        sx, sy = rng.uniform(cfg.obstacle_side_min_m, cfg.obstacle_side_max_m, size=2)
        sx, sy = min(sx, hi - lo), min(sy, hi - lo)
        x0 = rng.uniform(lo, hi - sx)
        y0 = rng.uniform(lo, hi - sy)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        frac = rng.uniform(0.5, 1.0)
        overlaps_platform = x0 < p1 and x0 + sx > p0 and y0 < p1 and y0 + sy > p0
        if overlaps_platform:
            continue
        blocks.append((x0, x0 + sx, y0, y0 + sy, sign * frac * h))
    return np.asarray(blocks, dtype=np.float64).reshape(-1, 5)


@subterrain("Discrete Obstacles")
def discrete_obstacles(
    d: float, rng: np.random.Generator, cfg: TerrainCfg, return_blocks: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Level ground with axis-aligned blocks and holes (legged_gym's discrete obstacles);
    d scales their height and their number. Later blocks overwrite earlier ones where they
    overlap. The central platform (spawn) and the edge ring stay at level 0."""
    blocks = obstacle_blocks(d, rng, cfg)
    u, v = patch_coords(cfg)
    heights = np.zeros_like(u)
    eps = 1e-9
    for x0, x1, y0, y1, h in blocks:
        inside = (u >= x0 - eps) & (u <= x1 + eps) & (v >= y0 - eps) & (v <= y1 + eps)
        heights[inside] = h
    return (heights, blocks) if return_blocks else heights


@subterrain("Crater")
def crater(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """An impact crater centred on the patch: :func:`crater_profile` with depth, rim height and
    curvature coefficient growing with d. Its centre (the spawn point) is its lowest point.
    The bowl lies inside the ``edge_blend_m`` ring; only the outer flank's tail is faded."""
    return crater_profile(centre_distance(cfg), **crater_params(d, cfg)) * edge_window(cfg)


@subterrain("Perlin Crater")
def perlin_crater(d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """Crater plus the fBm texture of Perlin Flat."""
    return crater(d, rng, cfg) + fbm_patch(d, rng, cfg) * edge_window(cfg)


def make_patch(type_name: str, d: float, rng: np.random.Generator, cfg: TerrainCfg) -> np.ndarray:
    """One patch of type ``type_name`` (a name in SUBTERRAINS) at difficulty d: vertex
    heights (n + 1, n + 1), float64 metres, boundary ring at exactly 0."""
    t = SUBTERRAINS.get(type_name)
    if t is None:
        raise ValueError(f"unknown terrain type {type_name!r}; known: {list(SUBTERRAINS)}")
    return t.fn(float(d), rng, cfg)
