"""Terrain and curriculum configs (plain dataclasses) and the generated terrain's container.

Every pair field written ``(at d=0, at d=1)`` is interpolated linearly in the difficulty d of
the patch: ``value(d) = v0 + (v1 - v0) * d``.

Why these defaults (A1, 12.45 kg, hip spacing 0.37 m x 0.27 m, nominal standing height
~0.3 m; pronking under 1.62 m/s^2 with ~0.3 m CoM rise, i.e. ~1.2 s of flight, at 0.3-0.7 m/s):

- ``cell_size_m = 0.1``: the legged_gym resolution. It resolves the A1's footprint (0.37 m
  hip spacing = ~4 cells) and the shortest fBm octave (lattice period 8 m / 20 = 0.4 m = 4
  cells; the validator refuses fewer than 2 cells per lattice period, where the noise, which is
  zero on its lattice, would alias away). Finer cells would quadruple the heightfield
  (1.8 M vertices already for the 10 x 20 grid) for detail the foot spheres (r = 2 cm) cannot
  feel in the landing impacts that matter here.
- ``border_m = 10``: a robot spawned at the centre of an edge patch has 4 m + 10 m of ground
  before the heightfield ends = a 20 s episode at 0.7 m/s, the fastest evaluation speed.
- ``perlin_f0_per_patch = 10``: f0 is counted in lattice periods per 8 m patch (1.25 per
  metre, octave periods 0.8 m and 0.4 m). Per metre it would mean one lattice period per 0.1 m
  cell, where Perlin noise (zero on its lattice) samples to nothing. See dhim/terrain/noise.py.
- Difficulty ranges: see each field; d = 1 is meant to be hard but jumpable, and every type's
  d = 1 sits near the same two limits — local ground inclination of ~20-30 deg (landing with
  four feet on a plane tilted that much still keeps the contact forces inside a mu ~ 0.8-1
  friction cone, tan 20 deg = 0.36) and heights of ~0.2 m (two thirds of the nominal 0.3 m
  jump, so a foot that lands on top of a bump still has leg travel to absorb it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from dhim.terrain.subterrains import SUBTERRAINS
from dhim.utils.config import ConfigError

#: the terrain types, from the one registry (dhim/terrain/subterrains.py), in its order
TERRAIN_TYPES: tuple[str, ...] = tuple(SUBTERRAINS)
#: type name -> label (renders, tables)
TERRAIN_LABELS: dict[str, str] = {name: t.label for name, t in SUBTERRAINS.items()}

#: The order of the positional ``proportions`` list of configs written before shares were keyed
#: by type name. Frozen: it is what those nine numbers meant, whatever the registry holds now.
LEGACY_PROPORTIONS_ORDER: tuple[str, ...] = (
    "pure_flat",
    "flat",
    "perlin_flat",
    "smooth_slope",
    "rough_slope",
    "perlin_slope",
    "discrete_obstacles",
    "crater",
    "perlin_crater",
)


def proportions_by_name(shares: Sequence[float] | Mapping[str, float], path: str = "proportions") -> dict[str, float]:
    """A positional nine-entry share list (the old layout, in LEGACY_PROPORTIONS_ORDER) as the
    mapping type name -> share, zero shares left out; a mapping passes through as a dict."""
    if isinstance(shares, Mapping):
        return dict(shares)
    if len(shares) != len(LEGACY_PROPORTIONS_ORDER):
        raise ConfigError(f"{path}: a positional share list needs {len(LEGACY_PROPORTIONS_ORDER)} entries "
                          f"(order {list(LEGACY_PROPORTIONS_ORDER)}), got {len(shares)}")
    return {name: v for name, v in zip(LEGACY_PROPORTIONS_ORDER, shares) if v != 0}

TERRAIN_KINDS: tuple[str, ...] = ("plane", "curriculum", "random")


def _key(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _require(ok: bool, path: str, name: str, msg: str) -> None:
    if not ok:
        raise ConfigError(f"{_key(path, name)}: {msg}")


def _is_multiple(length: float, cell: float) -> bool:
    q = length / cell
    return abs(q - round(q)) < 1e-6


@dataclass
class CurriculumCfg:
    """Promotion / demotion of each env's terrain level from how its episode went: by its jumps
    that landed (dhim/envs/jumps.py), not by surviving — standing still survives every level.

    Episodes last up to 20 s; a timeout ends them at exactly the maximum, so any survival
    threshold below 1 separates "survived" from "fell". The landing-success rate is the share
    of a jump's touchdowns with roll and pitch inside the landing tolerance; the drop after an
    air spawn is no jump and no landing. An episode without a landed jump has landing success
    0 here: it is demoted, so a policy that never jumps cannot climb the grid.
    """

    max_init_level: int = 3  # initial levels uniform in [0, min(max_init_level, num_rows - 1)]
    promote_survival_frac: float = 0.9  # promote if survival >= 0.9 * max episode ...
    promote_landing_success: float = 0.8  # ... and landing success >= 0.8 ...
    promote_min_jumps: int = 8  # ... over at least 8 landed jumps (a pronk at h_cmd makes 13-16 in 20 s)
    demote_survival_frac: float = 0.5  # demote if survival < 0.5 * max episode ...
    demote_landing_success: float = 0.5  # ... or landing success < 0.5 (no landed jump: 0)

    def validate(self, path: str = "") -> None:
        _require(self.max_init_level >= 0, path, "max_init_level", f"must be >= 0, got {self.max_init_level}")
        _require(self.promote_min_jumps >= 1, path, "promote_min_jumps", f"must be >= 1, got {self.promote_min_jumps}")
        for name in ("promote_survival_frac", "promote_landing_success", "demote_survival_frac", "demote_landing_success"):
            v = getattr(self, name)
            _require(0.0 <= v <= 1.0, path, name, f"must be in [0, 1], got {v}")
        _require(
            self.demote_survival_frac <= self.promote_survival_frac,
            path,
            "demote_survival_frac",
            f"{self.demote_survival_frac} must be <= promote_survival_frac {self.promote_survival_frac}",
        )
        _require(
            self.demote_landing_success <= self.promote_landing_success,
            path,
            "demote_landing_success",
            f"{self.demote_landing_success} must be <= promote_landing_success {self.promote_landing_success}",
        )


@dataclass
class TerrainCfg:
    """The procedural lunar terrain: a grid of patches, rows = difficulty, columns = types."""

    kind: str = "curriculum"  # "plane" | "curriculum" | "random" (random fixed levels, no promotion)
    num_rows: int = 10  # difficulty levels, along world x
    num_cols: int = 20  # columns, along world y
    patch_size_m: float = 8.0
    cell_size_m: float = 0.1  # heightfield vertex spacing (see module docstring)
    border_m: float = 10.0  # flat ring around the grid (see module docstring)
    # Share of the columns of each type, by type name (normalised; a type left out gets none):
    # 20 columns -> 1 pure flat, 2 flat, 3 perlin flat, 2 smooth, 2 rough, 3 perlin slope,
    # 2 obstacles, 2 crater, 3 perlin crater. The Perlin types get the most columns: the fBm
    # field is the paper's model of the lunar surface texture. (configs/terrain/curriculum.yaml is
    # these defaults: it repeats none of them.)
    proportions: dict[str, float] = field(
        default_factory=lambda: {
            "pure_flat": 0.05,
            "flat": 0.10,
            "perlin_flat": 0.15,
            "smooth_slope": 0.10,
            "rough_slope": 0.10,
            "perlin_slope": 0.15,
            "discrete_obstacles": 0.10,
            "crater": 0.10,
            "perlin_crater": 0.15,
        }
    )
    difficulty_min: float = 0.0  # d of row 0
    difficulty_max: float = 1.0  # d of the last row (a single row gets difficulty_max)
    seed: int = 0

    # Shared shape parameters.
    edge_blend_m: float = 0.5  # ring along each patch edge where features fade to level 0
    platform_size_m: float = 2.0  # flat square at the centre of slopes and obstacle fields (spawn)

    # Flat / Rough Slope: uniform random roughness (legged_gym's random_uniform_terrain):
    # heights uniform in [-a, a] on a lattice, bilinearly interpolated to the vertices.
    # a at d=1 is a little above legged_gym's fixed 0.05 m, which A1 walking policies cross
    # routinely; over the 0.37 m footprint it tilts a four-foot landing by at most ~18 deg.
    roughness_m: tuple[float, float] = (0.01, 0.06)  # half-range a (at d=0, at d=1)
    roughness_lattice_m: float = 0.2  # legged_gym's downsampled_scale

    # Slopes: legged_gym pyramids (up, or down into a pit), constant inclination from the
    # patch edge (level 0) to the central platform. 20 deg at d=1: legged_gym's 0.4 rise/run
    # (21.8 deg) is its hardest slope for walking A1s; a pronking robot lands on it with all
    # four feet (front/rear feet 0.13 m apart in height), tan 20 deg = 0.36 inside mu ~ 0.8-1.
    slope_deg: tuple[float, float] = (0.0, 20.0)  # inclination (at d=0, at d=1)
    slope_down_prob: float = 0.5  # probability that a slope patch is a pit instead of a pyramid

    # Perlin variants: fBm (noise.py). f0 in lattice periods per patch (see module docstring).
    # z_scale at d=1: fBm peak +-0.15 m (1.25 z), std 0.04 m, 99th-percentile local
    # inclination ~21 deg over 0.4-0.8 m bumps — the same limits as the slopes.
    perlin_f0_per_patch: float = 10.0
    perlin_lacunarity: float = 2.0
    perlin_gain: float = 0.25
    perlin_octaves: int = 2
    perlin_z_scale_m: tuple[float, float] = (0.02, 0.12)  # octave-0 amplitude (at d=0, at d=1)

    # Discrete obstacles (legged_gym's discrete_obstacles_terrain): axis-aligned blocks and
    # holes of random side, height +-U(h/2, h); d scales height and count. legged_gym goes to
    # 0.25 m for walking; 0.20 m is two thirds of the 0.3 m jump, so a foot landing on a block
    # edge still has leg travel. 30 blocks of ~0.8 m cover about a third of the patch.
    obstacle_height_m: tuple[float, float] = (0.05, 0.20)  # h (at d=0, at d=1)
    obstacle_count: tuple[int, int] = (4, 30)  # blocks per patch (at d=0, at d=1), rounded
    obstacle_side_min_m: float = 0.4  # block sides uniform in [min, max]: rock-sized next to
    obstacle_side_max_m: float = 1.2  # the A1's 0.37 m x 0.27 m footprint

    # Craters (subterrains.crater_profile): bowl -D + W (e^(k r/R) - 1)/(e^k - 1) up to the rim
    # crest H at r = R, W = D + H, then an exponential fall-off H e^(-(r-R)/L). Depth, rim and
    # the curvature coefficient k grow with d. Steepest wall (at the crest):
    # W/R * k e^k/(e^k - 1) = 0.52/3 * 3.16 = 0.55 (29 deg) at d=1 — regolith's angle of repose
    # is 30-35 deg, so the steepest fresh crater walls are about this; at d=0 it is 1.5 deg.
    # rim/depth ~ 0.25 as in simple lunar craters (rim ~0.04, floor ~0.16 of the diameter).
    crater_rim_radius_m: float = 3.0  # R
    crater_depth_m: tuple[float, float] = (0.05, 0.42)  # D below level 0 (at d=0, at d=1)
    crater_rim_height_m: tuple[float, float] = (0.01, 0.10)  # H above level 0
    crater_curvature: tuple[float, float] = (0.5, 3.0)  # k: 0 = cone, large = flat floor, steep wall
    crater_rim_falloff_m: float = 0.35  # L, e-folding length of the outer flank

    curriculum: CurriculumCfg = field(default_factory=CurriculumCfg)

    def shares(self) -> list[float]:
        """The share of every type of TERRAIN_TYPES, in that order (0 for a type left out)."""
        return [float(self.proportions.get(name, 0.0)) for name in TERRAIN_TYPES]

    @property
    def cells_per_patch(self) -> int:
        return int(round(self.patch_size_m / self.cell_size_m))

    @property
    def border_cells(self) -> int:
        return int(round(self.border_m / self.cell_size_m))

    def validate(self, path: str = "") -> None:
        p = path
        _require(self.kind in TERRAIN_KINDS, p, "kind", f"must be one of {list(TERRAIN_KINDS)}, got {self.kind!r}")
        _require(self.num_rows >= 1, p, "num_rows", f"must be >= 1, got {self.num_rows}")
        _require(self.num_cols >= 1, p, "num_cols", f"must be >= 1, got {self.num_cols}")
        _require(self.cell_size_m > 0.0, p, "cell_size_m", f"must be > 0, got {self.cell_size_m}")
        _require(self.patch_size_m > 0.0, p, "patch_size_m", f"must be > 0, got {self.patch_size_m}")
        _require(
            _is_multiple(self.patch_size_m, self.cell_size_m) and self.cells_per_patch >= 4,
            p,
            "cell_size_m",
            f"{self.cell_size_m} must divide patch_size_m {self.patch_size_m} into >= 4 whole cells",
        )
        _require(
            self.border_m >= 0.0 and _is_multiple(self.border_m, self.cell_size_m),
            p,
            "border_m",
            f"{self.border_m} must be >= 0 and a multiple of cell_size_m {self.cell_size_m}",
        )
        _require(
            isinstance(self.proportions, Mapping),
            p,
            "proportions",
            f"must map terrain type names to shares (types: {', '.join(TERRAIN_TYPES)}), got {self.proportions!r}",
        )
        for name in self.proportions:
            _require(
                name in TERRAIN_TYPES,
                p,
                f"proportions.{name}",
                f"unknown terrain type {name!r} (types: {', '.join(TERRAIN_TYPES)})",
            )
        _require(
            all(v >= 0.0 and math.isfinite(v) for v in self.proportions.values()) and sum(self.shares()) > 0.0,
            p,
            "proportions",
            f"shares must be finite, >= 0 and not all 0, got {self.proportions}",
        )
        _require(0.0 <= self.difficulty_min <= 1.0, p, "difficulty_min", f"must be in [0, 1], got {self.difficulty_min}")
        _require(
            self.difficulty_min <= self.difficulty_max <= 1.0,
            p,
            "difficulty_max",
            f"must be in [difficulty_min={self.difficulty_min}, 1], got {self.difficulty_max}",
        )
        half = self.patch_size_m / 2.0
        _require(
            0.0 <= self.edge_blend_m < half - self.platform_size_m / 2.0,
            p,
            "edge_blend_m",
            f"{self.edge_blend_m} must be >= 0 and leave room for the platform inside the patch",
        )
        _require(
            0.0 <= self.platform_size_m < self.patch_size_m,
            p,
            "platform_size_m",
            f"must be in [0, patch_size_m), got {self.platform_size_m}",
        )
        for name in ("roughness_m", "perlin_z_scale_m", "obstacle_height_m", "crater_depth_m", "crater_rim_height_m"):
            lo, hi = getattr(self, name)
            _require(lo >= 0.0 and hi >= 0.0, p, name, f"values must be >= 0, got {(lo, hi)}")
        _require(
            self.roughness_lattice_m >= self.cell_size_m,
            p,
            "roughness_lattice_m",
            f"must be >= cell_size_m {self.cell_size_m}, got {self.roughness_lattice_m}",
        )
        _require(
            all(0.0 <= v < 60.0 for v in self.slope_deg), p, "slope_deg", f"values must be in [0, 60), got {self.slope_deg}"
        )
        _require(0.0 <= self.slope_down_prob <= 1.0, p, "slope_down_prob", f"must be in [0, 1], got {self.slope_down_prob}")
        _require(self.perlin_f0_per_patch > 0.0, p, "perlin_f0_per_patch", f"must be > 0, got {self.perlin_f0_per_patch}")
        _require(self.perlin_lacunarity > 0.0, p, "perlin_lacunarity", f"must be > 0, got {self.perlin_lacunarity}")
        _require(self.perlin_gain >= 0.0, p, "perlin_gain", f"must be >= 0, got {self.perlin_gain}")
        _require(self.perlin_octaves >= 1, p, "perlin_octaves", f"must be >= 1, got {self.perlin_octaves}")
        top_freq = self.perlin_f0_per_patch * self.perlin_lacunarity ** (self.perlin_octaves - 1)
        cells_per_period = self.cells_per_patch / top_freq
        _require(
            cells_per_period >= 2.0,
            p,
            "perlin_f0_per_patch",
            f"with perlin_octaves={self.perlin_octaves}, perlin_lacunarity={self.perlin_lacunarity:g} the top "
            f"octave has {top_freq:g} lattice periods per patch = {cells_per_period:.2f} cells per "
            "period; Perlin noise is zero on its lattice and needs >= 2 cells per period (lower f0 / "
            "octaves or use a smaller cell_size_m)",
        )
        c0, c1 = self.obstacle_count
        _require(c0 >= 0 and c1 >= 0, p, "obstacle_count", f"values must be >= 0, got {self.obstacle_count}")
        _require(
            0.0 < self.obstacle_side_min_m <= self.obstacle_side_max_m,
            p,
            "obstacle_side_min_m",
            f"need 0 < obstacle_side_min_m <= obstacle_side_max_m, got {self.obstacle_side_min_m}, {self.obstacle_side_max_m}",
        )
        _require(
            0.0 < self.crater_rim_radius_m <= half - self.edge_blend_m,
            p,
            "crater_rim_radius_m",
            f"must be in (0, patch_size_m/2 - edge_blend_m = {half - self.edge_blend_m}], got {self.crater_rim_radius_m}",
        )
        _require(all(v >= 0.0 for v in self.crater_curvature), p, "crater_curvature", f"values must be >= 0, got {self.crater_curvature}")
        _require(self.crater_rim_falloff_m > 0.0, p, "crater_rim_falloff_m", f"must be > 0, got {self.crater_rim_falloff_m}")
        self.curriculum.validate(_key(path, "curriculum"))


@dataclass
class TerrainMap:
    """A generated terrain: vertex heights plus where each patch is and what it is.

    ``heights_m[i, j]`` is the height (m) at world x = i * cell_size_m, y = j * cell_size_m;
    ``heights_m[0, 0]`` is at world (0, 0), the border included. Patch (r, c) covers vertices
    ``[b + r n, b + (r + 1) n] x [b + c n, b + (c + 1) n]`` (b border cells, n cells per patch);
    neighbours share their edge vertices, which are all at level 0.
    """

    heights_m: np.ndarray  # float32 (nx, ny)
    cell_size_m: float
    patch_origins: np.ndarray  # float32 (num_rows, num_cols, 3): patch centre, z = terrain height
    row_difficulty: np.ndarray  # (num_rows,) d of each row, monotone non-decreasing
    col_types: np.ndarray  # (num_cols,) int index into TERRAIN_TYPES
    size_m: tuple[float, float]  # ((nx - 1) * cell, (ny - 1) * cell)

    @property
    def num_rows(self) -> int:
        return int(self.patch_origins.shape[0])

    @property
    def num_cols(self) -> int:
        return int(self.patch_origins.shape[1])

    def col_type_names(self) -> list[str]:
        return [TERRAIN_TYPES[int(t)] for t in self.col_types]
