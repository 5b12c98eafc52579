"""The MATRIX testbed as a MuJoCo(-Warp) scene, added to the A1 model by a ``spec_hook``.

What the hook adds (all in the lab frame: origin at the platform's pivot on the belt surface,
x along the treadmill, z up; Earth gravity):

- ``matrix_platform``: a mocap body, the top of the motion platform. Its orientation is the
  commanded tilt (``twin.platform_quat``); the pivot is on the belt surface under the robot.
  A mocap body is kinematic: it goes exactly where it is commanded, at the slew rate the
  controller allows (dhim/matrix/rig.py) — a stiff platform servo.
- ``matrix_belt``: the treadmill belt, a box (geom name ``terrain``, so the simulator's
  contact queries — foot contacts, trunk/thigh terminations — see it as the ground) on a slide
  joint along the platform's x axis; heavy, its speed re-set every policy step
  (config.PlatformCfg explains why this is an ideal speed servo).
- ``matrix_harness`` (a site on the trunk), ``matrix_pulley`` (the ceiling pulley above the
  pivot), ``matrix_cw_pulley`` (the sheave the counterweight hangs from) and
  ``matrix_counterweight``: a body of mass m_cw on a vertical slide joint (its inertia is real:
  it must be accelerated, twice as fast as the robot), with dry friction and an end-stop range.
- ``matrix_cable``: a spatial tendon harness -> pulley | (divisor 2) pulley -> counterweight.
  Its length is L = |harness - pulley| + |cw_pulley - counterweight| / 2: the 2:1 block's
  kinematics (the counterweight moves twice the robot's displacement) and statics (the tendon
  force f acts fully on the harness and halved on the counterweight, so the pull on the robot
  is f = 2 T for a cable tension T). The cable is a one-sided constraint: an upper length
  limit L <= L_max, with softness (solref) for the cable's elasticity. A constraint on a length
  limit can only pull (MuJoCo's solver keeps limit forces >= 0) and is inactive while L < L_max:
  a slack cable carries exactly zero force and never pushes.
- ``matrix_cable_force``: a tendon-limit-force sensor, f = the pull on the harness [N].
- The sim's ground plane (geom ``terrain`` of dhim.sim.model) becomes ``lab_floor``: visual
  only, 1 m below the belt.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dhim.matrix.config import MatrixCfg
from dhim.matrix.twin import counterweight_mass
from dhim.sim.config import SimCfg
from dhim.sim.model import TERRAIN_GEOM, TERRAIN_GROUP, resolve_path

PLATFORM_BODY = "matrix_platform"
BELT_BODY = "matrix_belt"
BELT_JOINT = "matrix_belt_slide"
BELT_GEOM = TERRAIN_GEOM  #: the belt is the ground the robot's contact queries look at
FLOOR_GEOM = "lab_floor"
HARNESS_SITE = "matrix_harness"
PULLEY_SITE = "matrix_pulley"
CW_PULLEY_SITE = "matrix_cw_pulley"
CW_BODY = "matrix_counterweight"
CW_JOINT = "matrix_cw_slide"
CW_SITE = "matrix_cw_attach"
CABLE = "matrix_cable"
CABLE_FORCE_SENSOR = "matrix_cable_force"
CABLE_LENGTH_SENSOR = "matrix_cable_length"
FLOOR_Z = -1.0


def robot_mass(robot_xml: str) -> float:
    """Total mass of the robot MJCF [kg] (everything but the world body)."""
    m = mujoco.MjModel.from_xml_path(str(resolve_path(robot_xml)))
    return float(m.body_mass[1:].sum())


def stance_trunk_height(robot_xml: str) -> float:
    """Trunk height of the MJCF's 'stance' keyframe over flat ground at z = 0."""
    m = mujoco.MjModel.from_xml_path(str(resolve_path(robot_xml)))
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stance")
    return float(m.key_qpos[key, 2])


class MatrixScene:
    """Geometry and sizing of the testbed for one robot; ``spec_hook`` builds it into an MjSpec.

    ``robot_mass_kg`` is the suspended mass (the robot; the harness is massless here), from
    the MJCF; ``counterweight_kg`` the configured mass or the 2:1 law's;
    ``target_gravity_mps2`` the gravity emulated: ``suspension.target_gravity_mps2`` if set,
    else ``task_gravity_mps2`` (the policy's ``task.sim.gravity_mps2``), else SimCfg's default.
    """

    def __init__(self, cfg: MatrixCfg, robot_xml: str = "assets/a1/a1.xml", terrain_friction: float = 0.8,
                 task_gravity_mps2: float | None = None):
        cfg.validate()
        self.cfg = cfg
        s = cfg.suspension
        g = s.target_gravity_mps2
        if g is None:
            g = SimCfg.gravity_mps2 if task_gravity_mps2 is None else task_gravity_mps2
        self.target_gravity_mps2 = float(g)
        self.robot_mass_kg = robot_mass(robot_xml)
        self.counterweight_kg = (counterweight_mass(self.robot_mass_kg, self.target_gravity_mps2, s.earth_gravity_mps2)
                                 if s.counterweight_kg is None else float(s.counterweight_kg))
        self.g_earth = float(s.earth_gravity_mps2)
        p = cfg.platform
        self.belt_friction = float(terrain_friction if p.belt_friction is None else p.belt_friction)
        self.pulley_pos = np.array([0.0, 0.0, s.pulley_height_m])
        self.cw_pulley_pos = np.array([0.0, s.counterweight_offset_y_m, s.pulley_height_m])
        self.cw_rest_pos = np.array([0.0, s.counterweight_offset_y_m, s.counterweight_rest_height_m])
        self.harness_local = np.array(s.harness_pos, dtype=np.float64)
        # nominal cable: the robot standing level at the stance height, counterweight at rest
        self.harness_nominal_z = stance_trunk_height(robot_xml) + self.harness_local[2]
        self.cable_length_max = (s.pulley_height_m - self.harness_nominal_z) + 0.5 * (
            s.pulley_height_m - s.counterweight_rest_height_m)

    # ------------------------------------------------------------------ derived numbers
    @property
    def static_lift_n(self) -> float:
        """Pull on the harness with the counterweight at rest: 2 m_cw g_earth."""
        return 2.0 * self.counterweight_kg * self.g_earth

    @property
    def effective_gravity_mps2(self) -> float:
        """g the robot's weight corresponds to under the static lift: g_earth - 2 m_cw g / m."""
        return self.g_earth - self.static_lift_n / self.robot_mass_kg

    def cw_qpos_for_taut(self, harness_world: np.ndarray | None = None) -> float:
        """Counterweight slide position that makes the cable exactly taut (L = L_max) with the
        harness at ``harness_world`` (default: nominal)."""
        h = np.array([0.0, 0.0, self.harness_nominal_z]) if harness_world is None else np.asarray(harness_world)
        d = float(np.linalg.norm(self.pulley_pos - h))
        # L_max = d + (H_cw - (z_rest + s)) / 2  ->  s = H_cw - z_rest - 2 (L_max - d)
        return float(self.cw_pulley_pos[2] - self.cw_rest_pos[2] - 2.0 * (self.cable_length_max - d))

    # ------------------------------------------------------------------ the hook
    def spec_hook(self, spec: mujoco.MjSpec) -> None:
        s, p = self.cfg.suspension, self.cfg.platform
        spec.option.gravity = [0.0, 0.0, -self.g_earth]
        wb = spec.worldbody

        # the sim's ground plane -> a visual lab floor below the platform
        floor = spec.geom(TERRAIN_GEOM)
        if floor is None or floor.type != mujoco.mjtGeom.mjGEOM_PLANE:
            raise ValueError("the MATRIX scene replaces the ground: build the sim without a heightfield (terrain=None)")
        floor.name = FLOOR_GEOM
        floor.pos = [0.0, 0.0, FLOOR_Z]
        floor.contype = 0
        floor.conaffinity = 0

        # motion platform (mocap) and the treadmill belt on it
        plat = wb.add_body(name=PLATFORM_BODY, pos=[0.0, 0.0, 0.0], mocap=True)
        half_len = 0.5 * p.deck_length_m + p.belt_wrap_m
        plat.add_geom(  # the platform's deck frame under the belt (visual)
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[half_len + 0.05, 0.5 * p.deck_width_m + 0.1, 0.05],
            pos=[0.0, 0.0, -p.belt_thickness_m - 0.05], contype=0, conaffinity=0, group=2, rgba=[0.3, 0.3, 0.35, 1],
            density=0.0,
        )
        belt = plat.add_body(name=BELT_BODY, pos=[0.0, 0.0, 0.0])
        belt.explicitinertial = True
        belt.mass = 1.0
        belt.inertia = [1.0, 1.0, 1.0]
        belt.add_joint(name=BELT_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0],
                       armature=p.belt_inertia_kg, damping=0.0, frictionloss=0.0)
        belt.add_geom(
            name=BELT_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half_len, 0.5 * p.deck_width_m, 0.5 * p.belt_thickness_m],
            pos=[0.0, 0.0, -0.5 * p.belt_thickness_m], contype=1, conaffinity=0, group=TERRAIN_GROUP,
            friction=[self.belt_friction, 0.005, 0.0001], rgba=[0.15, 0.15, 0.17, 1], density=0.0,
        )

        # ceiling pulleys, counterweight, harness
        wb.add_site(name=PULLEY_SITE, pos=self.pulley_pos.tolist(), size=[0.04, 0.0, 0.0])
        wb.add_site(name=CW_PULLEY_SITE, pos=self.cw_pulley_pos.tolist(), size=[0.04, 0.0, 0.0])
        cw = wb.add_body(name=CW_BODY, pos=self.cw_rest_pos.tolist())
        cw.explicitinertial = True
        cw.mass = max(self.counterweight_kg, 1e-6)
        r = 0.06
        cw.inertia = [0.1 * max(self.counterweight_kg, 1e-6) * r * r] * 3
        cw.add_joint(name=CW_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0],
                     range=[-s.counterweight_travel_m, s.counterweight_travel_m], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                     frictionloss=s.pulley_friction_n, armature=s.pulley_inertia_kg, damping=0.0)
        cw.add_site(name=CW_SITE, pos=[0.0, 0.0, 0.0], size=[0.02, 0.0, 0.0])
        cw.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, 0.08, 0.0], contype=0, conaffinity=0, group=2,
                    rgba=[0.7, 0.5, 0.1, 1], density=0.0)
        trunk = spec.body("trunk")
        trunk.add_site(name=HARNESS_SITE, pos=self.harness_local.tolist(), size=[0.015, 0.0, 0.0])

        # the cable: one-sided (length limit), elastic (limit softness), 2:1 (pulley divisor)
        ten = spec.add_tendon(name=CABLE, limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, self.cable_length_max],
                              solref_limit=[s.cable_timeconst_s, s.cable_dampratio], margin=0.0, width=0.004,
                              rgba=[0.9, 0.9, 0.9, 1])
        ten.wrap_site(HARNESS_SITE)
        ten.wrap_site(PULLEY_SITE)
        ten.wrap_pulley(2.0)
        ten.wrap_site(CW_PULLEY_SITE)
        ten.wrap_site(CW_SITE)
        spec.add_sensor(name=CABLE_FORCE_SENSOR, type=mujoco.mjtSensor.mjSENS_TENDONLIMITFRC,
                        objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=CABLE)
        spec.add_sensor(name=CABLE_LENGTH_SENSOR, type=mujoco.mjtSensor.mjSENS_TENDONPOS,
                        objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=CABLE)

        # keyframes: the new joints at rest (belt at 0, counterweight with the cable just taut)
        for key in spec.keys:
            q = list(key.qpos)
            if len(q) == 19:
                key.qpos = q + [0.0, 0.0]
            if len(key.qvel) == 18:
                key.qvel = list(key.qvel) + [0.0, 0.0]
            key.mpos = [0.0, 0.0, 0.0]
            key.mquat = [1.0, 0.0, 0.0, 0.0]

    def describe(self) -> str:
        s = self.cfg.suspension
        return (f"MATRIX: robot {self.robot_mass_kg:.2f} kg, counterweight {self.counterweight_kg:.3f} kg "
                f"(2:1 pulley, target g {self.target_gravity_mps2} m/s^2 -> static effective g "
                f"{self.effective_gravity_mps2:.3f}), pulley {s.pulley_height_m} m above the belt, "
                f"cable L_max {self.cable_length_max:.3f} m, friction {s.pulley_friction_n} N, "
                f"tilt <= {self.cfg.platform.max_tilt_deg} deg at <= {self.cfg.platform.max_rate_dps} deg/s, "
                f"deck {self.cfg.platform.deck_length_m} x {self.cfg.platform.deck_width_m} m")
