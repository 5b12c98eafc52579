"""Quaternion helpers, (w, x, y, z) convention as MuJoCo.

No torch import here: ``roll_pitch`` takes the array module ``xp`` (``torch`` or ``numpy``) and is
the one rule of the env and the C-MuJoCo runtime (dhim/deploy/mujoco_runtime.py, which imports no
torch); the torch-only helpers use tensor methods."""

from __future__ import annotations

from typing import Any


def roll_pitch(q, xp) -> tuple[Any, Any]:
    """Roll and pitch [rad] of (w, x, y, z) quaternions ``q`` (..., 4), ZYX Euler convention: what
    the landing tolerance and R_flight = -w_f (roll^2 + pitch^2) read."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = xp.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = xp.arcsin(xp.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch


def quat_rotate_inverse(q, v):
    """Rotate world vectors ``v`` (N, 3) into the frame of ``q`` (N, 4): R(q)^T v (torch)."""
    w = q[..., 0:1]
    u = q[..., 1:4]
    t = 2.0 * u.cross(v, dim=-1)
    return v - w * t + u.cross(t, dim=-1)


def quat_rotate(q, v):
    """R(q) v (torch)."""
    w = q[..., 0:1]
    u = q[..., 1:4]
    t = 2.0 * u.cross(v, dim=-1)
    return v + w * t + u.cross(t, dim=-1)


def yaw_quat(yaw):
    """The quaternion of a rotation by ``yaw`` about z (torch)."""
    import torch

    half = 0.5 * yaw
    z = torch.zeros_like(yaw)
    return torch.stack([torch.cos(half), z, z, torch.sin(half)], -1)


def heading(q):
    """Yaw angle of the body x axis in the world (torch)."""
    w, x, y, z = q.unbind(-1)
    return (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
