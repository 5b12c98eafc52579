"""Shared fixtures: one compiled model per session and per terrain kind (warp caches the
kernels on disk, so only the very first run of the suite pays the compile)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("WARP_CACHE_PATH", os.path.expanduser("~/.cache/warp"))


@pytest.fixture(scope="session")
def rough_heights() -> "object":
    """A gently rough 8 m x 8 m heightfield (smooth bumps of +-2 cm) at 0.1 m cells."""
    from dhim.sim.model import HeightField

    rng = np.random.default_rng(7)
    n = 81
    x = np.linspace(0, 2 * np.pi, n)
    h = np.zeros((n, n))
    for _ in range(6):
        kx, ky = rng.integers(1, 5, size=2)
        ph = rng.uniform(0, 2 * np.pi, size=2)
        h += np.outer(np.sin(kx * x + ph[0]), np.sin(ky * x + ph[1]))
    h = 0.02 * h / np.abs(h).max()
    return HeightField(h.astype(np.float32), 0.1, x0=-4.0, y0=-4.0)


@pytest.fixture(scope="session")
def sim_plane():
    from dhim.sim.config import SimCfg
    from dhim.sim.simulator import Simulator

    return Simulator(SimCfg(), nworld=4, device="cpu")


@pytest.fixture(scope="session")
def sim_rough(rough_heights):
    from dhim.sim.config import SimCfg
    from dhim.sim.simulator import Simulator

    return Simulator(SimCfg(), nworld=4, terrain=rough_heights, device="cpu")
