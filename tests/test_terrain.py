"""Terrain: fBm spectrum and amplitude, the nine types' invariants, grid layout, configs."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from dhim.terrain import (
    TERRAIN_TYPES,
    TerrainCfg,
    column_types,
    crater_profile,
    fbm_2d,
    fbm_octaves,
    generate_terrain,
    make_patch,
    row_difficulties,
)
from dhim.terrain.grid import patch_slices
from dhim.terrain.noise import PERLIN_MEAN_FRACTION, PERLIN_PEAK_FRACTION, PERLIN_UNIT_STD
from dhim.terrain.subterrains import (
    crater_params,
    discrete_obstacles,
    edge_window,
    lerp,
    patch_coords,
    slope_tan,
)
from dhim.utils.config import ConfigError, from_dict

REPO = Path(__file__).resolve().parents[1]
CFG = TerrainCfg()
EVERY_TYPE = {name: 1.0 for name in TERRAIN_TYPES}  # one column of each type
N_PATCH = CFG.cells_per_patch  # 80 cells, 81 vertices
HALF = N_PATCH // 2


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# ------------------------------------------------------------------------------ fBm

# 512 x 512 samples of 0.1 m = 51.2 m: f0 = 10 per 8 m patch = 1.25 / m = 64 FFT bins,
# octave 1 at 128 bins, Nyquist at 256 bins.
FFT_N = 512
CELL = 0.1
F0_PER_M = CFG.perlin_f0_per_patch / CFG.patch_size_m
BIN_PER_M = FFT_N * CELL  # bins per (cycle per metre)


def _octaves(seed: int = 0, z: float = 1.0) -> np.ndarray:
    return fbm_octaves((FFT_N, FFT_N), CELL, F0_PER_M, CFG.perlin_lacunarity, CFG.perlin_gain, CFG.perlin_octaves, z, rng(seed))


def _radial_power(field: np.ndarray) -> np.ndarray:
    """Power of the field per integer |k| bin (radially summed: energy per unit of |k|)."""
    p = np.abs(np.fft.fft2(field - field.mean())) ** 2
    k = np.fft.fftfreq(FFT_N, 1.0 / FFT_N)
    kr = np.rint(np.hypot(k[:, None], k[None, :])).astype(np.int64)
    return np.bincount(kr.ravel(), p.ravel())[: FFT_N // 2]


@pytest.fixture(scope="module")
def octaves() -> np.ndarray:
    return _octaves(seed=3)


def test_fbm_octave_lattice_frequency_is_f_k(octaves):
    """Each octave is zero on its lattice, so its variance envelope n^2 repeats with period
    1/f_k: the strongest non-DC line of the spectrum of n^2 sits exactly at f_k, on an axis."""
    for k, o in enumerate(octaves):
        f_k_bins = F0_PER_M * CFG.perlin_lacunarity**k * BIN_PER_M
        s = np.abs(np.fft.fft2(o**2)) ** 2
        s[0, 0] = 0.0
        i, j = np.unravel_index(np.argmax(s), s.shape)
        ki = np.fft.fftfreq(FFT_N, 1.0 / FFT_N)
        line = sorted([abs(ki[i]), abs(ki[j])])
        assert line == [0.0, f_k_bins], (k, line, f_k_bins)


def test_fbm_octave_dominant_frequency_scales_as_f_k(octaves):
    """The power spectrum of octave k is a band just below its lattice frequency f_k, peaking at
    PERLIN_PEAK_FRACTION * f_k with mean PERLIN_MEAN_FRACTION * f_k: octave k+1 sits exactly
    lacunarity times higher than octave k."""
    peaks, means = [], []
    for k, o in enumerate(octaves):
        f_k_bins = F0_PER_M * CFG.perlin_lacunarity**k * BIN_PER_M
        power = _radial_power(o)
        smooth = np.convolve(power, np.ones(9) / 9, mode="same")  # one realisation is noisy
        peaks.append(int(np.argmax(smooth)) / f_k_bins)
        means.append((power * np.arange(power.size)).sum() / power.sum())
        assert abs(peaks[-1] - PERLIN_PEAK_FRACTION) < 0.07, (k, peaks[-1])
        assert means[-1] / f_k_bins == pytest.approx(PERLIN_MEAN_FRACTION, abs=0.02)
        # Under 1 % of the power above 1.5 f_k: the band is set by f_k.
        assert power[int(1.5 * f_k_bins) :].sum() < 0.01 * power.sum()
    assert means[1] / means[0] == pytest.approx(CFG.perlin_lacunarity, rel=0.03)
    # The summed field's dominant frequency is octave 0's (gain 0.25: octave 1 has 1/16 of the power).
    total = _radial_power(octaves.sum(axis=0))
    f0_bins = F0_PER_M * BIN_PER_M
    total_mean = (total * np.arange(total.size)).sum() / total.sum()
    assert total_mean / f0_bins == pytest.approx(PERLIN_MEAN_FRACTION, abs=0.05)


def test_fbm_octave_amplitude_is_a_k():
    z = 0.3
    octs = _octaves(seed=5, z=z)
    for k, o in enumerate(octs):
        a_k = z * CFG.perlin_gain**k
        assert np.abs(o).max() <= a_k + 1e-12  # a_k bounds the octave ...
        assert np.abs(o).max() > 0.85 * a_k  # ... and is reached
        assert o.std() == pytest.approx(PERLIN_UNIT_STD * a_k, rel=0.05)
    assert octs[1].std() / octs[0].std() == pytest.approx(CFG.perlin_gain, rel=0.08)
    field = fbm_2d((FFT_N, FFT_N), CELL, F0_PER_M, CFG.perlin_lacunarity, CFG.perlin_gain, CFG.perlin_octaves, z, rng(5))
    # the same octaves summed (numpy's sum order is not fbm_2d's: equal to rounding, not bitwise)
    np.testing.assert_allclose(field, octs.sum(axis=0), rtol=0.0, atol=1e-12)


def test_perlin_patch_has_f0_lattice_periods_per_patch():
    """The unit of f0: lattice periods per patch. A Perlin Flat patch (fade ring off) shows its
    octave-0 lattice line at exactly perlin_f0_per_patch cycles across the 8 m patch."""
    cfg = dataclasses.replace(CFG, edge_blend_m=0.0)
    k = np.fft.fftfreq(N_PATCH, 1.0 / N_PATCH)  # cycles per patch
    for seed in range(3):
        h = make_patch("perlin_flat", 1.0, rng(seed), cfg)[:N_PATCH, :N_PATCH]
        s = np.abs(np.fft.fft2(h**2)) ** 2
        s[0, 0] = 0.0
        i, j = np.unravel_index(np.argmax(s), s.shape)
        assert sorted([abs(k[i]), abs(k[j])]) == [0.0, CFG.perlin_f0_per_patch]


def test_fbm_octave_lattices_are_offset():
    """With lacunarity 2 every octave's lattice would contain octave 0's nodes, pinning the sum
    to 0 on a 0.8 m grid; the random per-octave offsets prevent it."""
    field = fbm_2d((FFT_N, FFT_N), CELL, F0_PER_M, 2.0, 0.25, 2, 1.0, rng(13))
    period = int(round(1.0 / (F0_PER_M * CELL)))  # 8 samples
    pinned = min(np.abs(field[a::period, b::period]).max() for a in range(period) for b in range(period))
    assert pinned > 0.02


def test_fbm_deterministic_in_seed():
    args = ((64, 64), 0.1, 1.25, 2.0, 0.25, 2, 0.1)
    a = fbm_2d(*args, rng(7))
    np.testing.assert_array_equal(a, fbm_2d(*args, rng(7)))
    b = fbm_2d(*args, rng(8))
    assert np.abs(a - b).max() > 0.02


def test_terrain_deterministic_in_seed():
    cfg = TerrainCfg(num_rows=2, num_cols=9, proportions=EVERY_TYPE, border_m=1.0, seed=4)
    a = generate_terrain(cfg)
    b = generate_terrain(cfg, seed=4)
    np.testing.assert_array_equal(a.heights_m, b.heights_m)
    np.testing.assert_array_equal(a.patch_origins, b.patch_origins)
    c = generate_terrain(cfg, seed=5)
    assert np.abs(a.heights_m - c.heights_m).max() > 0.02


# ------------------------------------------------------------------------------ the nine types


def test_every_type_gives_a_vertex_patch_with_zero_boundary():
    for name in TERRAIN_TYPES:
        for d in (0.0, 0.5, 1.0):
            h = make_patch(name, d, rng(1), CFG)
            assert h.shape == (N_PATCH + 1, N_PATCH + 1)
            assert np.isfinite(h).all()
            ring = np.concatenate([h[0], h[-1], h[:, 0], h[:, -1]])
            assert np.abs(ring).max() == 0.0, name
    with pytest.raises(ValueError, match="unknown terrain type"):
        make_patch("stairs", 0.5, rng(), CFG)


def test_pure_flat_is_exactly_flat():
    for d in (0.0, 0.3, 1.0):
        assert not make_patch("pure_flat", d, rng(2), CFG).any()


def _face_mask(cfg: TerrainCfg) -> np.ndarray:
    """Vertices on the pyramid's low-x face, two cells away from ridges, platform and edge."""
    u, v = patch_coords(cfg)
    size = cfg.patch_size_m
    run = (size - cfg.platform_size_m) / 2.0
    m = 2 * cfg.cell_size_m
    return (u > m) & (u < run - m) & (u < v - m) & (u < size - v - m)


@pytest.mark.parametrize("down", [False, True])
def test_smooth_slope_has_commanded_inclination(down):
    cfg = dataclasses.replace(CFG, slope_down_prob=1.0 if down else 0.0)
    face = _face_mask(cfg)
    run = (cfg.patch_size_m - cfg.platform_size_m) / 2.0
    sign = -1.0 if down else 1.0
    for d in (0.25, 0.5, 1.0):
        h = make_patch("smooth_slope", d, rng(3), cfg)
        want = math.tan(math.radians(lerp(cfg.slope_deg, d)))
        dh_du, dh_dv = np.gradient(h, cfg.cell_size_m)
        np.testing.assert_allclose(dh_du[face], sign * want, atol=1e-9)
        np.testing.assert_allclose(dh_dv[face], 0.0, atol=1e-9)
        # Steepest ascent anywhere (off the ridges) is the commanded inclination.
        grad = np.hypot(dh_du, dh_dv)
        assert np.quantile(grad, 0.5) == pytest.approx(want, abs=1e-9)
        assert h[HALF, HALF] == pytest.approx(sign * want * run)
    assert not make_patch("smooth_slope", 0.0, rng(3), cfg).any()  # 0 deg at d = 0


@pytest.mark.parametrize("name", ["rough_slope", "perlin_slope"])
def test_noisy_slopes_keep_the_inclination_on_average(name):
    cfg = dataclasses.replace(CFG, slope_down_prob=0.0)
    face = _face_mask(cfg)
    u, _ = patch_coords(cfg)
    d = 1.0
    fits = []
    for seed in range(4):
        h = make_patch(name, d, rng(seed), cfg)
        fits.append(np.polyfit(u[face], h[face], 1)[0])  # least-squares rise per metre on the face
    assert np.mean(fits) == pytest.approx(slope_tan(d, cfg), abs=0.02)


def test_crater_centre_is_minimum_and_profile_is_exponential():
    cell = CFG.cell_size_m
    fitted_k = []
    for d in (0.2, 0.6, 1.0):
        p = crater_params(d, CFG)
        h = make_patch("crater", d, rng(), CFG)
        assert np.unravel_index(np.argmin(h), h.shape) == (HALF, HALF)
        assert (h > h[HALF, HALF]).sum() == h.size - 1  # strict, unique minimum
        assert h[HALF, HALF] == pytest.approx(-p["depth_m"])
        # Radial line through the centre along +u: r = k * cell.
        line = h[HALF:, HALF]
        r = np.arange(line.size) * cell
        big_r = p["rim_radius_m"]
        k_rim = int(round(big_r / cell))
        assert np.argmax(line) == k_rim and line[k_rim] == pytest.approx(p["rim_height_m"])
        assert (np.diff(line[: k_rim + 1]) > 0).all()  # bowl rises monotonically to the crest
        # Exponential bowl: h = A + B e^(k r / R)  <=>  log(dh/dr) is linear in r, slope k/R.
        mid = 0.5 * (r[1:k_rim + 1] + r[:k_rim])
        log_slope = np.log(np.diff(line[: k_rim + 1]) / cell)
        coef, res, *_ = np.polyfit(mid, log_slope, 1, full=True)
        assert res[0] < 1e-10
        fitted_k.append(coef[0] * big_r)
        # The exact sinh correction of the midpoint difference is tiny at 0.1 m.
        assert coef[0] * big_r == pytest.approx(p["curvature"], rel=1e-3)
        # Exponential outer flank: log h linear in r with slope -1/L (inside the un-faded zone).
        outer = (r > big_r) & (r < CFG.patch_size_m / 2 - CFG.edge_blend_m)
        slope_out = np.polyfit(r[outer], np.log(line[outer]), 1)[0]
        assert slope_out == pytest.approx(-1.0 / CFG.crater_rim_falloff_m, rel=1e-6)
        # The whole patch follows the profile inside the un-faded zone.
        mask = edge_window(CFG) == 1.0
        u, v = patch_coords(CFG)
        rr = np.hypot(u - CFG.patch_size_m / 2, v - CFG.patch_size_m / 2)
        np.testing.assert_allclose(h[mask], crater_profile(rr[mask], **p), atol=1e-12)
    assert np.all(np.diff(fitted_k) > 0)  # curvature coefficient grows with d


def test_perlin_crater_is_crater_plus_noise():
    d = 0.8
    h = make_patch("perlin_crater", d, rng(4), CFG)
    noise = h - make_patch("crater", d, rng(4), CFG)
    assert 0.2 * lerp(CFG.perlin_z_scale_m, d) < np.abs(noise).max() <= 1.25 * lerp(CFG.perlin_z_scale_m, d) + 1e-12
    assert h[HALF - 5 : HALF + 6, HALF - 5 : HALF + 6].mean() < -0.5 * crater_params(d, CFG)["depth_m"]


def test_obstacle_height_and_count_grow_with_d():
    counts, tallest, cover = [], [], []
    for d in (0.0, 0.5, 1.0):
        h, blocks = discrete_obstacles(d, rng(6), CFG, return_blocks=True)
        h_d = lerp(CFG.obstacle_height_m, d)
        assert len(blocks) == round(lerp(CFG.obstacle_count, d))
        assert np.all(np.abs(blocks[:, 4]) >= 0.5 * h_d - 1e-12) and np.all(np.abs(blocks[:, 4]) <= h_d + 1e-12)
        values = set(np.unique(h)) - {0.0}
        assert values <= set(blocks[:, 4])  # every raised vertex belongs to a block
        assert np.abs(h).max() <= h_d + 1e-12
        counts.append(len(blocks))
        tallest.append(np.abs(h).max())
        cover.append((h != 0).mean())
        # Spawn platform clear; vertical steps exist (inside the patch).
        p = int(round(CFG.platform_size_m / 2 / CFG.cell_size_m))
        assert not h[HALF - p : HALF + p + 1, HALF - p : HALF + p + 1].any()
        assert np.abs(np.diff(h, axis=0)).max() >= 0.5 * h_d
    assert counts[0] < counts[1] < counts[2]
    assert tallest[0] < tallest[1] < tallest[2]
    assert cover[0] < cover[1] < cover[2]


@pytest.mark.parametrize(
    "name, base, pair",
    [
        ("flat", None, "roughness_m"),
        ("perlin_flat", None, "perlin_z_scale_m"),
        ("rough_slope", "smooth_slope", "roughness_m"),
        ("perlin_slope", "smooth_slope", "perlin_z_scale_m"),
        ("perlin_crater", "crater", "perlin_z_scale_m"),
    ],
)
def test_noise_amplitude_grows_linearly_with_d(name, base, pair):
    ds = np.linspace(0.0, 1.0, 5)
    noise = []
    for d in ds:
        h = make_patch(name, d, rng(9), CFG)
        if base is not None:
            h = h - make_patch(base, d, rng(9), CFG)
        noise.append(h)
    amp = np.array([n.std() for n in noise])
    v0, v1 = getattr(CFG, pair)
    # Amplitude on the straight line through its end points, with the configured ratio ...
    np.testing.assert_allclose(amp, amp[0] + (amp[-1] - amp[0]) * ds, rtol=1e-9)
    assert amp[-1] / amp[0] == pytest.approx(v1 / v0, rel=1e-9)
    assert np.all(np.diff(amp) > 0)
    # ... and the field itself is one shape scaled by the amplitude.
    for d, n in zip(ds, noise):
        np.testing.assert_allclose(n / lerp((v0, v1), d), noise[-1] / v1, atol=1e-9)


def test_roughness_amplitude_is_the_half_range():
    h = make_patch("flat", 1.0, rng(10), CFG)
    a = lerp(CFG.roughness_m, 1.0)
    inner = edge_window(CFG) == 1.0
    assert np.abs(h).max() <= a + 1e-12
    assert np.abs(h[inner]).max() > 0.9 * a
    # legged_gym's coarse lattice, bilinear: a 0.2 m lattice of U(-a, a) has std a / sqrt(3).
    lattice_pts = h[::2, ::2][inner[::2, ::2]]
    assert lattice_pts.std() == pytest.approx(a / math.sqrt(3), rel=0.1)


# ------------------------------------------------------------------------------ grid

SMALL = TerrainCfg(num_rows=4, num_cols=9, proportions=EVERY_TYPE, border_m=2.0, seed=11)


@pytest.fixture(scope="module")
def small_map():
    return generate_terrain(SMALL)


def test_grid_shape_origins_and_border(small_map):
    n, b = SMALL.cells_per_patch, SMALL.border_cells
    nx, ny = SMALL.num_rows * n + 2 * b + 1, SMALL.num_cols * n + 2 * b + 1
    h = small_map.heights_m
    assert h.shape == (nx, ny) and h.dtype == np.float32
    assert small_map.size_m == pytest.approx(((nx - 1) * 0.1, (ny - 1) * 0.1))
    # Flat border ring.
    assert not h[:b].any() and not h[-b:].any() and not h[:, :b].any() and not h[:, -b:].any()
    o = small_map.patch_origins
    assert o.shape == (SMALL.num_rows, SMALL.num_cols, 3) and o.dtype == np.float32
    for r in range(SMALL.num_rows):
        for c in range(SMALL.num_cols):
            i, j = b + r * n + n // 2, b + c * n + n // 2
            assert o[r, c, 0] == pytest.approx(i * 0.1) and o[r, c, 1] == pytest.approx(j * 0.1)
            assert o[r, c, 2] == pytest.approx(h[i, j], abs=1e-6)  # spawn at the local height
    crater_col = TERRAIN_TYPES.index("crater")
    assert o[-1, crater_col, 2] == pytest.approx(-crater_params(1.0, SMALL)["depth_m"], abs=1e-6)


def test_rows_monotone_in_difficulty(small_map):
    d = small_map.row_difficulty
    assert d[0] == SMALL.difficulty_min and d[-1] == SMALL.difficulty_max
    assert np.all(np.diff(d) > 0)
    np.testing.assert_allclose(row_difficulties(dataclasses.replace(SMALL, num_rows=1)), [SMALL.difficulty_max])
    # The terrain itself gets harder row by row in every column but Pure Flat.
    h = small_map.heights_m.astype(np.float64)
    for c, t in enumerate(small_map.col_types):
        name = TERRAIN_TYPES[t]
        rough = [np.abs(np.diff(h[patch_slices(SMALL, r, c)], axis=0)).mean() for r in range(SMALL.num_rows)]
        relief = [np.ptp(h[patch_slices(SMALL, r, c)]) for r in range(SMALL.num_rows)]
        if name == "pure_flat":
            assert max(relief) == 0.0
        else:
            assert np.all(np.diff(rough) > 0), (name, rough)
            assert np.all(np.diff(relief) > 0), (name, relief)


def test_column_shares_match_proportions():
    default = column_types(CFG.proportions, CFG.num_cols)
    counts = np.bincount(default, minlength=len(TERRAIN_TYPES))
    np.testing.assert_array_equal(counts, np.asarray(CFG.shares()) * CFG.num_cols)
    assert counts.tolist() == [1, 2, 3, 2, 2, 3, 2, 2, 3]
    assert np.all(np.diff(default) >= 0)  # contiguous blocks in TERRAIN_TYPES order
    g = np.random.default_rng(12)
    for num_cols in (7, 13, 20, 31):
        p = g.uniform(0, 1, len(TERRAIN_TYPES)) * (g.uniform(0, 1, len(TERRAIN_TYPES)) > 0.3)
        p[0] += 0.01
        # by name, the zero shares left out (a type left out gets no column)
        types = column_types({n: v for n, v in zip(TERRAIN_TYPES, p) if v > 0}, num_cols)
        counts = np.bincount(types, minlength=len(TERRAIN_TYPES))
        assert counts.sum() == num_cols
        assert np.all(np.abs(counts - p / p.sum() * num_cols) < 1.0)
        assert np.all(counts[p == 0] == 0)


def test_columns_hold_their_type(small_map):
    h = small_map.heights_m
    assert list(small_map.col_types) == list(range(9))
    for r in range(SMALL.num_rows):
        d = small_map.row_difficulty[r]
        for c, t in enumerate(small_map.col_types):
            want = make_patch(TERRAIN_TYPES[t], d, np.random.default_rng([SMALL.seed, r, c]), SMALL)
            np.testing.assert_allclose(h[patch_slices(SMALL, r, c)], want, atol=1e-6)


def test_patch_edges_make_no_cliffs(small_map):
    """Every patch boundary is at level 0, and the step across it is no more than the type's own
    rise over one cell: the steepest slope plus its roughness/noise faded at one cell in."""
    h = small_map.heights_m.astype(np.float64)
    n, b, cell = SMALL.cells_per_patch, SMALL.border_cells, SMALL.cell_size_m
    lines_x = b + n * np.arange(SMALL.num_rows + 1)
    lines_y = b + n * np.arange(SMALL.num_cols + 1)
    assert not h[lines_x, :].any() and not h[:, lines_y].any()
    t = SMALL.edge_blend_m and min(cell / SMALL.edge_blend_m, 1.0)
    fade_one_cell = t * t * (3 - 2 * t)
    noise_max = max(SMALL.roughness_m[1], 1.25 * SMALL.perlin_z_scale_m[1])
    allowed = math.tan(math.radians(max(SMALL.slope_deg))) * cell + noise_max * fade_one_cell
    across = max(
        np.abs(h[lines_x + 1, :] - h[lines_x, :]).max(),
        np.abs(h[lines_x - 1, :] - h[lines_x, :]).max(),
        np.abs(h[:, lines_y + 1] - h[:, lines_y]).max(),
        np.abs(h[:, lines_y - 1] - h[:, lines_y]).max(),
    )
    assert 0.0 < across <= allowed
    # Vertical steps (> 3x the across-edge bound) only inside Discrete Obstacles patches.
    obstacles = TERRAIN_TYPES.index("discrete_obstacles")
    for c, t_idx in enumerate(small_map.col_types):
        for r in range(SMALL.num_rows):
            step = np.abs(np.diff(h[patch_slices(SMALL, r, c)], axis=0)).max()
            if t_idx != obstacles:
                assert step < 3 * allowed, (TERRAIN_TYPES[t_idx], r, step)


def test_plane_kind_is_flat_with_spawn_grid():
    m = generate_terrain(dataclasses.replace(SMALL, kind="plane"))
    assert not m.heights_m.any() and not m.patch_origins[..., 2].any()
    assert m.patch_origins.shape == (SMALL.num_rows, SMALL.num_cols, 3)


# ------------------------------------------------------------------------------ configs


def test_validation_names_the_key():
    bad = {
        "kind": "stairs",
        "cell_size_m": 0.3,  # 8 m is not a multiple
        "proportions": {"flat": -1.0},
        "difficulty_max": 1.5,
        "perlin_f0_per_patch": 50.0,  # top octave 100 periods per patch at 80 cells: aliased
        "slope_deg": [0.0, 80.0],
        "crater_rim_radius_m": 3.9,
    }
    for key, value in bad.items():
        with pytest.raises(ConfigError, match=rf"terrain\.{key}"):
            from_dict(TerrainCfg, {key: value}, "terrain")
    with pytest.raises(ConfigError, match=r"terrain\.curriculum\.demote_survival_frac"):
        from_dict(TerrainCfg, {"curriculum": {"demote_survival_frac": 0.95}}, "terrain")
    with pytest.raises(ConfigError, match="unknown config key 'terrain.slope'"):
        from_dict(TerrainCfg, {"slope": 0.4}, "terrain")


def test_shares_are_keyed_by_type_name():
    cfg = from_dict(TerrainCfg, {"proportions": {"crater": 3, "flat": 1}}, "terrain")
    assert cfg.shares() == [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0]  # missing = 0, registry order
    m = generate_terrain(dataclasses.replace(cfg, num_rows=1, num_cols=4, border_m=1.0))
    assert m.col_type_names() == ["flat", "crater", "crater", "crater"]
    with pytest.raises(ConfigError, match=r"terrain\.proportions\.moon_dust: unknown terrain type 'moon_dust'"):
        from_dict(TerrainCfg, {"proportions": {"flat": 1.0, "moon_dust": 1.0}}, "terrain")
    with pytest.raises(ConfigError, match=r"terrain\.proportions: expected a mapping"):
        from_dict(TerrainCfg, {"proportions": [1.0] * 9}, "terrain")  # the old positional layout
    with pytest.raises(ConfigError, match=r"terrain\.proportions: shares must be .* not all 0"):
        from_dict(TerrainCfg, {"proportions": {"flat": 0.0}}, "terrain")
    with pytest.raises(ValueError, match="unknown terrain type 'moon_dust'"):
        column_types({"moon_dust": 1.0}, 4)


def test_the_type_list_and_labels_come_from_the_one_registry():
    from dhim.terrain import SUBTERRAINS, TERRAIN_LABELS, subterrain

    assert TERRAIN_TYPES == tuple(SUBTERRAINS) == (
        "pure_flat", "flat", "perlin_flat", "smooth_slope", "rough_slope", "perlin_slope",
        "discrete_obstacles", "crater", "perlin_crater")
    assert TERRAIN_LABELS["discrete_obstacles"] == "Discrete Obstacles"
    assert set(TERRAIN_LABELS) == set(TERRAIN_TYPES)
    for name, t in SUBTERRAINS.items():  # the registered function is the type's generator
        assert t.name == name and t.fn.__name__ == name
    with pytest.raises(ValueError, match="registered twice"):
        subterrain("again")(SUBTERRAINS["flat"].fn)


def test_every_terrain_preset_generates_bit_identically_to_before():
    """Same column types, same heights, same spawn origins as the positional-list layout
    (hashes in tests/data/config_snapshot_a4aded8.json, taken before shares were keyed by name)."""
    import hashlib
    import json

    from dhim.config import build_env_cfg, compose
    from dhim.terrain.config import proportions_by_name
    from dhim.utils.config import to_dict

    old = json.loads((REPO / "tests" / "data" / "config_snapshot_a4aded8.json").read_text())
    for name in PRESETS:
        cfg = build_env_cfg(compose([f"terrain={name}", "device=cpu"]), num_envs=1).terrain
        was = old["env_terrain"][name]
        assert cfg.shares() == was["proportions"], name
        # the curriculum's rules changed since (promote_min_jumps, issue 22): not the terrain's shape
        now = to_dict(cfg)
        now["curriculum"] = {k: v for k, v in now["curriculum"].items() if k in was["curriculum"]}
        assert now == dict(was, proportions=proportions_by_name(was["proportions"])), name
        m = generate_terrain(cfg)
        gen = old["terrain_gen"][name]
        assert [int(t) for t in m.col_types] == gen["col_types"] and m.col_type_names() == gen["col_type_names"]
        assert list(m.heights_m.shape) == gen["shape"]
        assert hashlib.sha256(m.heights_m.tobytes()).hexdigest() == gen["heights_sha256"], name
        assert hashlib.sha256(m.patch_origins.tobytes()).hexdigest() == gen["origins_sha256"], name


PRESETS = ["curriculum", "plane", "mare_plains", "uneven_ground", "hilly", "crater"]


def _load_yaml(name: str) -> dict:
    from dhim.config import load_preset

    return load_preset("terrain", name)


@pytest.mark.parametrize("name", PRESETS[1:])
def test_presets_load_and_generate(name):
    cfg = from_dict(TerrainCfg, _load_yaml(name), "terrain")
    if name == "plane":
        assert cfg.kind == "plane"
        return
    assert cfg.kind == "random" and cfg.difficulty_min == cfg.difficulty_max
    m = generate_terrain(cfg)
    used = {TERRAIN_TYPES[t] for t in m.col_types}
    expect = {
        "mare_plains": {"flat", "perlin_flat"},
        "uneven_ground": {"flat", "perlin_flat", "discrete_obstacles"},
        "hilly": {"smooth_slope", "rough_slope", "perlin_slope"},
        "crater": {"crater", "perlin_crater"},
    }[name]
    assert used == expect
    assert np.ptp(m.heights_m) > 0.05
