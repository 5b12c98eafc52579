"""The layout of o_t (45): the one table every part of dhim reads slices of o_t from.

The env concatenates o_t in this order (``LunarPronkEnv._proprio``); its scale and noise
vectors, the estimator's ``long_input: reduced`` frame, ``policy.json``'s layout and scales
(dhim/deploy/spec.py) are all built from ``OBS_LAYOUT`` here. Plain Python: no torch, no warp,
so the deployment side and the configs can import it.
"""

from __future__ import annotations

#: (name, size) of each component of o_t, in order
OBS_LAYOUT: tuple[tuple[str, int], ...] = (
    ("command", 3),  # v_x_cmd, v_y_cmd (= 0), h_cmd
    ("ang_vel", 3),  # base angular velocity, base frame
    ("gravity", 3),  # projected gravity
    ("joint_pos", 12),  # q - q_bar
    ("joint_vel", 12),  # q_dot
    ("last_action", 12),  # the previous (clipped) action
)


def _slices(layout: tuple[tuple[str, int], ...]) -> dict[str, tuple[int, int]]:
    out, pos = {}, 0
    for name, size in layout:
        out[name] = (pos, pos + size)
        pos += size
    return out


#: name -> (start, end) of each component in o_t
OBS_SLICES: dict[str, tuple[int, int]] = _slices(OBS_LAYOUT)
OBS_DIM: int = sum(size for _, size in OBS_LAYOUT)


def obs_slice(first: str, last: str | None = None) -> slice:
    """The slice of o_t from component ``first`` through ``last`` (default: ``first`` alone)."""
    a = OBS_SLICES[first][0]
    b = OBS_SLICES[last or first][1]
    if b <= a:
        raise ValueError(f"obs_slice: {last!r} comes before {first!r} in o_t")
    return slice(a, b)


def obs_scale(obs_cfg) -> list[float]:
    """The per-element scale of o_t (legged_gym) from an ``ObsCfg``: command (lin_vel, lin_vel,
    h_cmd), ang_vel, joint_pos and joint_vel scales; gravity and last action 1."""
    v = [1.0] * OBS_DIM
    per = {
        "command": [obs_cfg.lin_vel_scale, obs_cfg.lin_vel_scale, obs_cfg.h_cmd_scale],
        "ang_vel": [obs_cfg.ang_vel_scale] * 3,
        "joint_pos": [obs_cfg.joint_pos_scale] * 12,
        "joint_vel": [obs_cfg.joint_vel_scale] * 12,
    }
    for name, vals in per.items():
        v[obs_slice(name)] = [float(x) for x in vals]
    return v


def obs_noise(obs_cfg) -> list[float]:
    """The per-element half-width of the uniform training noise of o_t, before ``noise.level``
    (0 where there is none: the command and the last action); all 0 with the noise off."""
    v = [0.0] * OBS_DIM
    nz = obs_cfg.noise
    if not nz.enabled:
        return v
    per = {
        "ang_vel": nz.ang_vel * obs_cfg.ang_vel_scale,
        "gravity": nz.gravity,
        "joint_pos": nz.joint_pos * obs_cfg.joint_pos_scale,
        "joint_vel": nz.joint_vel * obs_cfg.joint_vel_scale,
    }
    for name, val in per.items():
        s = obs_slice(name)
        v[s] = [float(val)] * (s.stop - s.start)
    return v
