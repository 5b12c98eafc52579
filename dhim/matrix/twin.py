"""The MATRIX digital-twin law (paper Sec. III, SPEC §7) as small pure torch functions.

Frames. dhim's world is right-handed: x forward, y left, z up. The twin works in the frame of
the platform's footprint on the virtual terrain: origin at the avatar, x along the treadmill
(the avatar's heading ``yaw``), y to its left. Four vertical rays hit the terrain at the
front (+dx, 0), back (-dx, 0), left (0, +dy) and right (0, -dy) of the footprint
(``ray_offsets``); a least-squares plane z = a + b x + c y through the hits has the unit
normal n = (-b, -c, 1) / sqrt(1 + b^2 + c^2), and the paper's tilt command is

    phi   = atan2(n_y, n_z)                        (roll)
    theta = atan2(-n_x, sqrt(n_y^2 + n_z^2))       (pitch)

What these angles mean, exactly (``tilt_from_normal`` and ``normal_from_tilt`` are inverses):
(phi, theta) are the extrinsic X-Y rotation that *levels* the terrain normal,
R_y(theta) R_x(phi) n = e_z, so n = (-sin theta, sin phi cos theta, cos phi cos theta). The
platform reproduces the terrain when its own normal is n, i.e. when it is rotated by the
inverse, R_platform = R_x(-phi) R_y(-theta) (``platform_quat``). Signs: theta > 0 when the
terrain rises ahead (nose up), phi > 0 when it rises to the right (-y). Reading phi, theta
instead as right-handed rotation angles of the platform (R_y(theta) R_x(phi)) would tilt the
platform the opposite way from the terrain; the paper's equations were written in Unreal
Engine, whose frame is left-handed (y to the right), where the signs flip.

The other two laws: the treadmill speed is the avatar's forward velocity, and the
counterweight through a 2:1 pulley that leaves a mass m at an effective gravity g is
m_cw = m (1 - g / g_earth) / 2 (``counterweight_mass``).
"""

from __future__ import annotations

import torch

from dhim.sim.config import G_EARTH_MPS2 as G_EARTH  # the testbed's gravity (declared once, there)
from dhim.sim.config import SimCfg


# ------------------------------------------------------------------ counterweight sizing
def counterweight_mass(robot_mass_kg: float, target_gravity_mps2: float = SimCfg.gravity_mps2,
                       earth_gravity_mps2: float = G_EARTH) -> float:
    """Counterweight that leaves ``robot_mass_kg`` at ``target_gravity_mps2`` through a 2:1
    pulley block: the block doubles the cable tension m_cw g_earth into an upward pull of
    2 m_cw g_earth on the harness, so m g_earth - 2 m_cw g_earth = m g_target, i.e.
    m_cw = m (1 - g_target / g_earth) / 2. For g_target = g_earth / 6 this is the paper's
    5/12 m (the Moon's 1.62 m/s^2 is g_earth / 6.06: 0.4174 m, not exactly 5/12 = 0.4167 m).
    Default target: the task's gravity (SimCfg.gravity_mps2, the Moon's)."""
    if robot_mass_kg <= 0:
        raise ValueError(f"robot mass must be > 0, got {robot_mass_kg}")
    if not 0.0 <= target_gravity_mps2 <= earth_gravity_mps2:
        raise ValueError(f"target gravity must be in [0, {earth_gravity_mps2}], got {target_gravity_mps2}")
    return robot_mass_kg * (1.0 - target_gravity_mps2 / earth_gravity_mps2) / 2.0


def effective_gravity(robot_mass_kg: float, lift_n: torch.Tensor | float,
                      earth_gravity_mps2: float = G_EARTH) -> torch.Tensor | float:
    """The gravity the robot's weight corresponds to under an upward cable pull ``lift_n``:
    g_eff = g_earth - lift / m."""
    return earth_gravity_mps2 - lift_n / robot_mass_kg


# ------------------------------------------------------------------ rays and plane fit
def ray_offsets(dx: float, dy: float, device=None, dtype=torch.float32) -> torch.Tensor:
    """(4, 2) footprint offsets of the F, B, L, R rays in the footprint frame (x forward, y left)."""
    return torch.tensor([[dx, 0.0], [-dx, 0.0], [0.0, dy], [0.0, -dy]], device=device, dtype=dtype)


def ray_points(center_xy: torch.Tensor, yaw: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """World xy (B, N, 2) of footprint ``offsets`` (N, 2) around ``center_xy`` (B, 2), rotated
    by the footprint's heading ``yaw`` (B,)."""
    c, s = torch.cos(yaw).unsqueeze(-1), torch.sin(yaw).unsqueeze(-1)  # (B, 1)
    ox, oy = offsets[:, 0].unsqueeze(0), offsets[:, 1].unsqueeze(0)  # (1, N)
    x = center_xy[:, 0:1] + c * ox - s * oy
    y = center_xy[:, 1:2] + s * ox + c * oy
    return torch.stack([x, y], -1)


def plane_fit_matrix(offsets: torch.Tensor) -> torch.Tensor:
    """(3, N) least-squares operator P of the plane z = a + b x + c y through points at the
    footprint ``offsets`` (N, 2): [a, b, c] = P h. The offsets are the same in every world (the
    rays are fixed in the footprint frame), so P = pinv([1, x, y]) is computed once and the fit
    is one matmul per step. Needs N >= 3 points, not all on one line."""
    a = torch.cat([torch.ones_like(offsets[:, :1]), offsets], -1).double()  # (N, 3)
    if offsets.shape[0] < 3 or torch.linalg.matrix_rank(a) < 3:
        raise ValueError("the plane fit needs at least 3 non-collinear ray points")
    return torch.linalg.pinv(a).to(offsets.dtype)


def fit_plane(offsets: torch.Tensor, heights: torch.Tensor) -> torch.Tensor:
    """Least-squares plane coefficients [a, b, c] (B, 3) of z = a + b x + c y, for heights
    (B, N) measured at footprint ``offsets`` (N, 2), or per-world offsets (B, N, 2)."""
    if offsets.dim() == 2:
        return heights @ plane_fit_matrix(offsets).T
    a = torch.cat([torch.ones_like(offsets[..., :1]), offsets], -1)  # (B, N, 3)
    return (torch.linalg.pinv(a) @ heights.unsqueeze(-1)).squeeze(-1)


def plane_normal(coef: torch.Tensor) -> torch.Tensor:
    """Unit upward normal (B, 3) of the plane z = a + b x + c y: (-b, -c, 1) / |.|."""
    n = torch.stack([-coef[:, 1], -coef[:, 2], torch.ones_like(coef[:, 0])], -1)
    return n / n.norm(dim=-1, keepdim=True)


def fit_normal(offsets: torch.Tensor, heights: torch.Tensor) -> torch.Tensor:
    return plane_normal(fit_plane(offsets, heights))


# ------------------------------------------------------------------ tilt angles
def tilt_from_normal(n: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The paper's (phi, theta) of a unit normal n (..., 3): phi = atan2(n_y, n_z),
    theta = atan2(-n_x, sqrt(n_y^2 + n_z^2)) (see the module docstring for their meaning)."""
    nx, ny, nz = n.unbind(-1)
    return torch.atan2(ny, nz), torch.atan2(-nx, torch.sqrt(ny * ny + nz * nz))


def normal_from_tilt(phi: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """Inverse of ``tilt_from_normal``: n = (-sin theta, sin phi cos theta, cos phi cos theta)."""
    ct = torch.cos(theta)
    return torch.stack([-torch.sin(theta), torch.sin(phi) * ct, torch.cos(phi) * ct], -1)


def _quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], -1)


def platform_quat(phi: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """(w, x, y, z) orientation of the platform commanded with (phi, theta):
    R_x(-phi) R_y(-theta), whose z axis is ``normal_from_tilt(phi, theta)``."""
    z = torch.zeros_like(phi)
    qx = torch.stack([torch.cos(-0.5 * phi), torch.sin(-0.5 * phi), z, z], -1)
    qy = torch.stack([torch.cos(-0.5 * theta), z, torch.sin(-0.5 * theta), z], -1)
    return _quat_mul(qx, qy)


def tilt_command(height_fn, center_xy: torch.Tensor, yaw: torch.Tensor, offsets: torch.Tensor,
                 fit_matrix: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The whole law for a batch of footprints: rays -> heights -> plane -> normal -> (phi, theta).

    ``height_fn(xy (B, N, 2)) -> (B, N)`` is the virtual terrain's vertical ray cast. The plane
    is fitted in the footprint frame, so n (and the tilt) is relative to the treadmill axis.
    Returns (phi, theta, n)."""
    h = height_fn(ray_points(center_xy, yaw, offsets))
    p = plane_fit_matrix(offsets) if fit_matrix is None else fit_matrix
    n = plane_normal(h @ p.T)
    phi, theta = tilt_from_normal(n)
    return phi, theta, n


def rate_limit(current: torch.Tensor, target: torch.Tensor, max_step: float) -> torch.Tensor:
    """Move ``current`` toward ``target`` by at most ``max_step`` (the platform's slew rate x dt)."""
    return current + (target - current).clamp(-max_step, max_step)
