"""Where an episode starts: one rule for the env (torch, all worlds at once) and the C-MuJoCo
runtime (numpy, one world; dhim/deploy/mujoco_runtime.py).

- The stance keyframe's pose, at a patch centre plus a uniform xy offset, with a heading (yaw) and
  joint noise on the nominal pose (the draws are each engine's own).
- **On the ground**: dropped from ``height_offset_m`` above the highest ground under the CoM and
  the four stance feet (so no foot starts inside a bump), plus the clearance the joint noise needs
  (``dhim.sim.model.joint_noise_foot_drop``: how far below the stance the noise can put a foot).
- **In the air** (training only, ``spawn.air_fraction``): at the apex of a jump to h_cmd, the CoM
  h_cmd above the ground under it, never lower than the ground spawn; at rest but for the
  commanded forward speed.

The functions take the array module ``xp`` (``torch`` or ``numpy``) so that both engines run the
same lines.
"""

from __future__ import annotations


def stance_feet_xy(xy, yaw, feet_b_xy, xp):
    """World xy (..., F, 2) of the stance feet of a base at ``xy`` (..., 2) with heading ``yaw``
    (...): ``feet_b_xy`` (F, 2), the feet's offsets from the base in the stance keyframe at yaw 0,
    rotated by yaw."""
    c, s = xp.cos(yaw)[..., None], xp.sin(yaw)[..., None]
    fx, fy = feet_b_xy[..., 0], feet_b_xy[..., 1]
    return xp.stack([xy[..., 0:1] + (c * fx - s * fy), xy[..., 1:2] + (s * fx + c * fy)], -1)


def spawn_base_height(ground_com, ground_feet, stance_base_z, height_offset_m: float, clearance_m: float, xp,
                      air=None, h_cmd=None, stance_com_m: float = 0.0):
    """Base z [m] of a spawn. ``ground_com`` (...): the terrain height under the CoM;
    ``ground_feet`` (..., F): under the stance feet; ``stance_base_z``: the keyframe's base height
    above its soles. On the ground: above the highest of them by ``height_offset_m`` and the joint
    noise's ``clearance_m``. Where ``air`` (...) is True: the CoM ``h_cmd`` above the ground under
    it (the keyframe's CoM stands ``stance_com_m`` above it), never lower than the ground spawn."""
    ground = xp.maximum(ground_com, xp.amax(ground_feet, axis=-1))
    z = ground + stance_base_z + height_offset_m + clearance_m
    if air is None:
        return z
    z_air = ground_com + stance_base_z + xp.clip(h_cmd - stance_com_m, 0.0, None)
    return xp.where(air, xp.maximum(z, z_air), z)
