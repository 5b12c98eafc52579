"""Driving the MATRIX scene of a ``Simulator``: platform tilt, belt speed, cable readings, and
the digital twin (avatar on the virtual terrain -> tilt and treadmill commands).

Everything is torch on the simulator's device over all worlds at once; nothing reads the
host. Call order per policy step: ``DigitalTwin.tilt_target()`` / ``belt_command(...)``
(targets from the avatar's state) -> ``MatrixRig.slew_tilt(...)`` / ``belt_speed`` /
``apply_belt()`` (tilt and belt written into the mocap pose / joint state) -> ``sim.step`` ->
``DigitalTwin.advance(...)`` (the avatar moves by the robot's motion over the belt).
"""

from __future__ import annotations

import math

import mujoco
import torch
import warp as wp

from dhim.envs.math_utils import quat_rotate, quat_rotate_inverse
from dhim.matrix import twin
from dhim.matrix.config import MatrixCfg
from dhim.matrix.scene import (
    BELT_JOINT,
    CABLE,
    CABLE_FORCE_SENSOR,
    CABLE_LENGTH_SENSOR,
    CW_BODY,
    CW_JOINT,
    HARNESS_SITE,
    PLATFORM_BODY,
    MatrixScene,
)
from dhim.sim.simulator import Simulator


class MatrixRig:
    """The testbed's actuators and sensors in a simulator built with ``scene.spec_hook``."""

    def __init__(self, scene: MatrixScene, sim: Simulator):
        self.scene, self.sim, self.cfg = scene, sim, scene.cfg
        m = sim.mjm
        oid = lambda t, n: mujoco.mj_name2id(m, t, n)  # noqa: E731
        pb = oid(mujoco.mjtObj.mjOBJ_BODY, PLATFORM_BODY)
        if pb < 0:
            raise ValueError("this simulator has no MATRIX scene: build it with spec_hook=MatrixScene(...).spec_hook")
        self.platform_body = pb
        self.platform_mocap = int(m.body_mocapid[pb])
        bj = oid(mujoco.mjtObj.mjOBJ_JOINT, BELT_JOINT)
        cj = oid(mujoco.mjtObj.mjOBJ_JOINT, CW_JOINT)
        self.belt_q, self.belt_v = int(m.jnt_qposadr[bj]), int(m.jnt_dofadr[bj])
        self.cw_q, self.cw_v = int(m.jnt_qposadr[cj]), int(m.jnt_dofadr[cj])
        self.cw_body = oid(mujoco.mjtObj.mjOBJ_BODY, CW_BODY)
        self.harness_site = oid(mujoco.mjtObj.mjOBJ_SITE, HARNESS_SITE)
        self.cable = oid(mujoco.mjtObj.mjOBJ_TENDON, CABLE)
        self.force_adr = int(m.sensor_adr[oid(mujoco.mjtObj.mjOBJ_SENSOR, CABLE_FORCE_SENSOR)])
        self.length_adr = int(m.sensor_adr[oid(mujoco.mjtObj.mjOBJ_SENSOR, CABLE_LENGTH_SENSOR)])
        self.belt_geom = sim.terrain_geom
        d = sim.d
        self.mocap_quat = wp.to_torch(d.mocap_quat)  # (n, nmocap, 4) w, x, y, z
        self.sensordata = wp.to_torch(d.sensordata)
        self.site_xpos = wp.to_torch(d.site_xpos)
        self.ten_length = wp.to_torch(d.ten_length)
        n, dev = sim.nworld, sim.device
        self.device = dev
        self.tilt = torch.zeros(n, 2, device=dev)  #: current (phi, theta) of the platform [rad]
        self.belt_speed = torch.zeros(n, device=dev)  #: belt surface speed, backwards [m/s]
        self.harness_local = torch.tensor(scene.harness_local, device=dev, dtype=torch.float32)
        self._pulley = torch.tensor(scene.pulley_pos, device=dev, dtype=torch.float32)
        p = self.cfg.platform
        self.half_wrap = float(p.belt_wrap_m)
        self.max_tilt = math.radians(p.max_tilt_deg)
        self.max_rate = math.radians(p.max_rate_dps)

    # ------------------------------------------------------------------ actuators
    def set_tilt(self, phi: torch.Tensor, theta: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Put the platform at (phi, theta) now (clipped to the platform's range)."""
        tilt = torch.stack([phi, theta], -1).clamp(-self.max_tilt, self.max_tilt)
        self.tilt = tilt if mask is None else torch.where(mask.unsqueeze(-1), tilt, self.tilt)
        self._write_tilt()

    def slew_tilt(self, phi_target: torch.Tensor, theta_target: torch.Tensor, dt: float) -> None:
        """Move toward the commanded tilt at the platform's slew rate (max_rate_dps) for ``dt``."""
        target = torch.stack([phi_target, theta_target], -1).clamp(-self.max_tilt, self.max_tilt)
        self.tilt = twin.rate_limit(self.tilt, target, self.max_rate * dt)
        self._write_tilt()

    def _write_tilt(self) -> None:
        self.mocap_quat[:, self.platform_mocap] = twin.platform_quat(self.tilt[:, 0], self.tilt[:, 1])

    def set_belt_speed(self, v: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Belt surface speed ``v`` [m/s] (the belt runs backwards, -x of the platform, so that a
        robot going forward at v stays in place)."""
        v = torch.as_tensor(v, device=self.device, dtype=torch.float32).expand(self.sim.nworld)
        self.belt_speed = v.clone() if mask is None else torch.where(mask, v, self.belt_speed)
        self.apply_belt()

    def apply_belt(self) -> None:
        """Write the belt speed into its joint and wrap its position (an endless belt)."""
        q = self.sim.qpos
        qb = q[:, self.belt_q]
        w = self.half_wrap
        q[:, self.belt_q] = torch.where(qb < -w, qb + 2.0 * w, torch.where(qb > w, qb - 2.0 * w, qb))
        self.sim.qvel[:, self.belt_v] = -self.belt_speed

    # ------------------------------------------------------------------ sensors
    def cable_force(self) -> torch.Tensor:
        """Tendon limit force f [N] = the cable's pull on the harness (2 x the cable tension T);
        0 when slack; the reading of the last physics step."""
        return self.sensordata[:, self.force_adr]

    def cable_tension(self) -> torch.Tensor:
        """Tension T [N] in the cable (on the counterweight branch): f / 2."""
        return 0.5 * self.cable_force()

    def cable_length(self) -> torch.Tensor:
        return self.sensordata[:, self.length_adr]

    def cable_slack(self) -> torch.Tensor:
        """Cable length below its taut length L_max [m] (>= 0 means slack)."""
        return self.scene.cable_length_max - self.ten_length[:, self.cable]

    def platform_quat(self) -> torch.Tensor:
        return self.sim.xquat[:, self.platform_body]

    def platform_normal(self) -> torch.Tensor:
        """World z axis of the platform (from the simulator's kinematics)."""
        q = self.platform_quat()
        ez = torch.zeros(q.shape[0], 3, device=q.device)
        ez[:, 2] = 1.0
        return quat_rotate(q, ez)

    def to_platform(self, v_world: torch.Tensor) -> torch.Tensor:
        """World vectors (n, 3) in the platform frame."""
        return quat_rotate_inverse(self.platform_quat(), v_world)

    def belt_surface_velocity(self) -> torch.Tensor:
        """World velocity (n, 3) of the belt's surface (its slide joint along the platform x)."""
        q = self.platform_quat()
        ex = torch.zeros(q.shape[0], 3, device=q.device)
        ex[:, 0] = 1.0
        return quat_rotate(q, ex) * self.sim.qvel[:, self.belt_v].unsqueeze(-1)

    # ------------------------------------------------------------------ reset helpers
    def taut_cw_qpos(self, trunk_pos: torch.Tensor, trunk_quat: torch.Tensor) -> torch.Tensor:
        """Counterweight slide position (n,) that makes the cable exactly taut for a trunk at
        (pos, quat) (world)."""
        h = trunk_pos + quat_rotate(trunk_quat, self.harness_local.expand_as(trunk_pos))
        d = (self._pulley - h).norm(dim=-1)
        sc = self.scene
        return float(sc.cw_pulley_pos[2] - sc.cw_rest_pos[2]) - 2.0 * (sc.cable_length_max - d)

    def fill_reset(self, qpos: torch.Tensor, qvel: torch.Tensor, belt_speed: torch.Tensor | None = None) -> None:
        """Set the scene's joints in reset state tensors (in place): belt at 0 (moving at
        ``belt_speed``), counterweight with the cable just taut for the trunk pose in qpos."""
        qpos[:, self.belt_q] = 0.0
        qvel[:, self.belt_v] = 0.0 if belt_speed is None else -belt_speed
        qpos[:, self.cw_q] = self.taut_cw_qpos(qpos[:, 0:3], qpos[:, 3:7])
        qvel[:, self.cw_v] = 0.0


class DigitalTwin:
    """The avatar on the virtual terrain and the law that drives the platform and treadmill.

    Per world: the avatar's position ``xy`` in its scene (``scene`` index into ``terrain``),
    the treadmill's heading ``yaw`` in the virtual world, the trial speed, and (twin mode) the
    avatar's filtered forward velocity.

    - tilt: ``twin.tilt_command`` at the avatar (F/B/L/R rays in the treadmill's frame).
    - treadmill: ``fixed`` mode: the trial speed; ``twin`` mode: the avatar's forward velocity
      plus the centring term (config.TreadmillCfg).
    - the avatar advances by the robot's velocity over the belt surface, expressed in the
      platform frame and projected to the horizontal (x cos theta, y cos phi), rotated by yaw
      into the virtual world.
    """

    def __init__(self, cfg: MatrixCfg, terrain, nworld: int, device: str):
        self.cfg, self.terrain, self.n, self.device = cfg, terrain, nworld, device
        tw = cfg.twin
        self.offsets = twin.ray_offsets(tw.ray_dx_m, tw.ray_dy_m, device=device)
        self.fit = twin.plane_fit_matrix(self.offsets)
        z = lambda *s: torch.zeros(*s, device=device)  # noqa: E731
        self.xy = z(nworld, 2)
        self.yaw = z(nworld)
        self.scene = torch.zeros(nworld, dtype=torch.long, device=device)
        self.speed = z(nworld)
        self.v_avatar = z(nworld)
        self.distance = z(nworld)  #: distance the avatar travelled along the treadmill axis [m]
        self.normal = z(nworld, 3)
        self.normal[:, 2] = 1.0

    def reset(self, mask: torch.Tensor, xy: torch.Tensor, yaw: torch.Tensor, scene: torch.Tensor,
              speed: torch.Tensor) -> None:
        m1 = mask.unsqueeze(-1)
        self.xy = torch.where(m1, xy, self.xy)
        self.yaw = torch.where(mask, yaw, self.yaw)
        self.scene = torch.where(mask, scene, self.scene)
        self.speed = torch.where(mask, speed, self.speed)
        self.v_avatar = torch.where(mask, speed, self.v_avatar)
        self.distance = torch.where(mask, torch.zeros_like(self.distance), self.distance)

    def height_fn(self, pts: torch.Tensor) -> torch.Tensor:
        return self.terrain.height_at(pts, self.scene)

    def tilt_target(self) -> tuple[torch.Tensor, torch.Tensor]:
        phi, theta, n = twin.tilt_command(self.height_fn, self.xy, self.yaw, self.offsets, self.fit)
        self.normal = n
        return phi, theta

    def belt_command(self, robot_x_on_deck: torch.Tensor) -> torch.Tensor:
        tc = self.cfg.treadmill
        if tc.mode == "fixed":
            return self.speed
        v = self.v_avatar + tc.centering_gain * robot_x_on_deck
        return v.clamp(0.0, tc.max_speed_mps)

    def advance(self, v_rel_platform: torch.Tensor, tilt: torch.Tensor, dt: float) -> None:
        """Move the avatar by the robot's velocity over the belt ``v_rel_platform`` (n, 3), in
        the platform frame, for ``dt``."""
        vx = v_rel_platform[:, 0] * torch.cos(tilt[:, 1])
        vy = v_rel_platform[:, 1] * torch.cos(tilt[:, 0])
        c, s = torch.cos(self.yaw), torch.sin(self.yaw)
        self.xy = self.xy + dt * torch.stack([c * vx - s * vy, s * vx + c * vy], -1)
        self.distance = self.distance + dt * vx
        tc = self.cfg.treadmill
        a = min(dt / tc.time_constant_s, 1.0)
        self.v_avatar = self.v_avatar + a * (v_rel_platform[:, 0] - self.v_avatar)
