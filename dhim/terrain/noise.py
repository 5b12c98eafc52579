"""2-D Perlin (gradient) noise and its fractal Brownian motion, vectorized in numpy.

Conventions
-----------
*Frequency* ``f`` is the **lattice frequency**: the number of Perlin lattice periods per unit
length (here: per metre inside this module; the terrain config states ``f0`` per 8 m patch and
converts). This is the convention of Perlin's noise and of the fBm code the paper's constants
come from (``frequency=10, octaves=2, lacunarity=2.0, gain=0.25`` are the defaults of the
``TerrainPerlin`` class in the legged_gym forks derived from Fu et al., "Deep Whole-Body
Control", where the lattice resolution is ``frequency * size_in_metres``).

What the spectrum of one octave looks like (measured, and checked in tests/test_terrain.py):

- The field is exactly zero on every lattice node, so the *variance envelope* ``n(x)**2`` is
  periodic with period ``1/f``: the spectrum of ``n**2`` has its strongest non-zero line at
  exactly ``f`` along each lattice axis. This is where ``f`` is read off the field exactly.
- The power spectrum of ``n`` itself is a band (every node contributes an odd kernel, one
  cycle over two lattice cells), peaking at ``PERLIN_PEAK_FRACTION * f`` (≈ 0.58 f, energy per
  unit of |k|), with its power-weighted mean at ``PERLIN_MEAN_FRACTION * f`` (≈ 0.62 f) and
  under 1 % of the power above 1.5 f: the bumps one sees are about 1/(0.6 f) across.

*Amplitude* ``a`` is the bound of one octave: the ``sqrt(2)``-scaled noise lies in [-1, 1]
(the 2-D bound of unit-gradient Perlin noise is sqrt(1/2)), so ``|a * n| <= a``; its standard
deviation is ``PERLIN_UNIT_STD * a`` (≈ 0.30 a).

fBm: octave k has lattice frequency ``f_k = f0 * lacunarity**k`` and amplitude
``a_k = z_scale * gain**k``; the octaves are summed. Each octave gets a random sub-lattice
offset so that, with an integer lacunarity, the octaves' lattice nodes (where each octave is
zero) do not coincide — otherwise the sum would be pinned to zero on the coarse lattice.

Everything is drawn from the ``numpy.random.Generator`` passed in: same generator state, same
field.
"""

from __future__ import annotations

import math

import numpy as np

# Measured properties of the sqrt(2)-scaled unit noise below (1024^2 samples, 64 periods):
PERLIN_PEAK_FRACTION = 0.58  # peak of the (smoothed) radially summed power spectrum / lattice frequency
PERLIN_MEAN_FRACTION = 0.62  # power-weighted mean |k| / lattice frequency
PERLIN_UNIT_STD = 0.30  # standard deviation of the unit-amplitude noise


def _fade(t: np.ndarray) -> np.ndarray:
    """Perlin's quintic fade 6t^5 - 15t^4 + 10t^3 (C2 continuous field)."""
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def random_gradients(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Unit gradient vectors on a lattice of ``shape`` nodes, shape (*shape, 2)."""
    angles = rng.uniform(0.0, 2.0 * math.pi, size=shape)
    return np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def perlin_2d(x: np.ndarray, y: np.ndarray, gradients: np.ndarray) -> np.ndarray:
    """Gradient noise at lattice coordinates (x, y) (broadcastable arrays, >= 0).

    ``gradients[i, j]`` is the unit gradient at lattice node (i, j); it must cover
    ``floor(max(x)) + 1`` and ``floor(max(y)) + 1``. Returns values in [-1, 1], exactly 0 on
    the nodes.
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    xi = np.floor(x).astype(np.int64)
    yi = np.floor(y).astype(np.int64)
    xf = x - xi
    yf = y - yi
    if xi.min(initial=0) < 0 or yi.min(initial=0) < 0:
        raise ValueError("perlin_2d: lattice coordinates must be >= 0")
    if xi.max(initial=0) + 1 >= gradients.shape[0] or yi.max(initial=0) + 1 >= gradients.shape[1]:
        raise ValueError(
            f"perlin_2d: gradient lattice {gradients.shape[:2]} too small for coordinates up to "
            f"({x.max()}, {y.max()})"
        )
    gx = gradients[..., 0]
    gy = gradients[..., 1]

    def corner(dx: int, dy: int) -> np.ndarray:
        return gx[xi + dx, yi + dy] * (xf - dx) + gy[xi + dx, yi + dy] * (yf - dy)

    u = _fade(xf)
    v = _fade(yf)
    n0 = corner(0, 0) * (1.0 - u) + corner(1, 0) * u
    n1 = corner(0, 1) * (1.0 - u) + corner(1, 1) * u
    return math.sqrt(2.0) * (n0 * (1.0 - v) + n1 * v)


def perlin_field(
    shape: tuple[int, int],
    cell_size_m: float,
    freq_per_m: float,
    rng: np.random.Generator,
    random_offset: bool = True,
) -> np.ndarray:
    """Unit-amplitude Perlin noise sampled on a vertex grid.

    Sample (i, j) sits at (i * cell_size_m, j * cell_size_m) metres; ``freq_per_m`` lattice
    periods per metre. With ``random_offset`` the lattice is shifted by a random fraction of
    a period (drawn from ``rng``).
    """
    nx, ny = shape
    if freq_per_m <= 0.0:
        return np.zeros(shape)
    offset = rng.uniform(0.0, 1.0, size=2) if random_offset else np.zeros(2)
    x = np.arange(nx) * (cell_size_m * freq_per_m) + offset[0]
    y = np.arange(ny) * (cell_size_m * freq_per_m) + offset[1]
    lattice = (int(math.floor(x[-1])) + 2, int(math.floor(y[-1])) + 2)
    grads = random_gradients(lattice, rng)
    return perlin_2d(x[:, None], y[None, :], grads)


def fbm_octaves(
    shape: tuple[int, int],
    cell_size_m: float,
    f0_per_m: float,
    lacunarity: float,
    gain: float,
    octaves: int,
    z_scale: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The octaves of fBm, shape (octaves, *shape): octave k = z_scale*gain^k * perlin(f0*lacunarity^k).

    Octave k uses lattice frequency ``f0_per_m * lacunarity**k`` (per metre) and amplitude
    bound ``z_scale * gain**k`` (metres). The random draws do not depend on ``z_scale``, so
    the same generator state gives fields that scale exactly linearly with ``z_scale``.
    """
    out = np.empty((octaves, *shape))
    for k in range(octaves):
        out[k] = (z_scale * gain**k) * perlin_field(shape, cell_size_m, f0_per_m * lacunarity**k, rng)
    return out


def fbm_2d(
    shape: tuple[int, int],
    cell_size_m: float,
    f0_per_m: float,
    lacunarity: float,
    gain: float,
    octaves: int,
    z_scale: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Fractal Brownian motion of Perlin noise: the sum of :func:`fbm_octaves`. Metres.

    Bound: ``|fbm| <= z_scale * sum_k gain**k`` (1.25 z_scale for the paper's G=0.25, K=2).
    """
    return fbm_octaves(shape, cell_size_m, f0_per_m, lacunarity, gain, octaves, z_scale, rng).sum(axis=0)
