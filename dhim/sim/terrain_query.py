"""Terrain height under arbitrary points, as torch ops on the device (no host sync).

MuJoCo renders and collides a heightfield as two triangles per cell. ``HeightQuery`` uses the
same triangles, so its answer is the surface the robot stands on, not a bilinear blur of it
(tests compare it with mujoco-warp's ray casts).
"""

from __future__ import annotations

import torch

from dhim.sim.model import HeightField


class HeightQuery:
    """``height_at(xy)``: terrain height [m] at world points ``xy`` (..., 2). Outside the
    heightfield the edge value is used; with no heightfield (a plane at z = 0) it is 0.

    Any input is safe: a non-finite coordinate (a world whose state went NaN, reset a few
    lines later by the env) reads the height at the heightfield's first vertex instead of
    turning into an out-of-range index (NaN.long() is INT64_MIN: an IndexError on the CPU, a
    device-side assert that kills the whole process on CUDA)."""

    def __init__(self, terrain: HeightField | None, device: str):
        self.device = device
        self.terrain = terrain
        if terrain is None:
            self.h = None
            return
        self.h = torch.as_tensor(terrain.heights_m, dtype=torch.float32, device=device)
        self.nx, self.ny = self.h.shape
        self.cell = float(terrain.cell_size_m)
        self.x0, self.y0 = float(terrain.x0), float(terrain.y0)

    def height_at(self, xy: torch.Tensor) -> torch.Tensor:
        if self.h is None:
            return torch.zeros(xy.shape[:-1], dtype=xy.dtype, device=xy.device)
        u = torch.nan_to_num((xy[..., 0] - self.x0) / self.cell, nan=0.0).clamp(0.0, self.nx - 1.0)
        v = torch.nan_to_num((xy[..., 1] - self.y0) / self.cell, nan=0.0).clamp(0.0, self.ny - 1.0)
        i = u.floor().long().clamp(max=self.nx - 2)
        j = v.floor().long().clamp(max=self.ny - 2)
        fu = u - i
        fv = v - j
        h00 = self.h[i, j]
        h10 = self.h[i + 1, j]
        h01 = self.h[i, j + 1]
        h11 = self.h[i + 1, j + 1]
        # the cell is split along its (i, j) -> (i+1, j+1) diagonal, as MuJoCo does
        lower = fu >= fv  # triangle (00, 10, 11)
        z_lower = h00 + fu * (h10 - h00) + fv * (h11 - h10)
        z_upper = h00 + fv * (h01 - h00) + fu * (h11 - h01)  # triangle (00, 01, 11)
        return torch.where(lower, z_lower, z_upper).to(xy.dtype)
