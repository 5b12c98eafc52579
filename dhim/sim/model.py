"""Build the MuJoCo model: our A1 MJCF + a terrain (plane or heightfield) with MjSpec."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from dhim.paths import DATA_ROOT
from dhim.sim.config import ROBOT_COLLISION_CLASSES, SimCfg

#: relative asset paths resolve against the checkout's root (or, from a wheel, the package's dir)
REPO_ROOT = DATA_ROOT

#: joint/actuator order used everywhere in dhim
LEG_NAMES = ("FR", "FL", "RR", "RL")
JOINT_NAMES = tuple(f"{leg}_{part}_joint" for leg in LEG_NAMES for part in ("hip", "thigh", "calf"))
FOOT_GEOMS = tuple(f"{leg}_foot" for leg in LEG_NAMES)
TERRAIN_GEOM = "terrain"
TERRAIN_GROUP = 1  #: geom group of the terrain (robot geoms are group 0, visuals 2)


@dataclass
class HeightField:
    """Terrain heights as vertex samples: heights_m[i, j] is the height at world
    x = x0 + i * cell_size_m, y = y0 + j * cell_size_m."""

    heights_m: np.ndarray
    cell_size_m: float
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        h = np.asarray(self.heights_m, dtype=np.float32)
        if h.ndim != 2 or min(h.shape) < 2:
            raise ValueError(f"heights_m must be a 2-D array of at least 2x2 samples, got shape {h.shape}")
        if not np.isfinite(h).all():
            raise ValueError("heights_m contains NaN or inf")
        if self.cell_size_m <= 0:
            raise ValueError(f"cell_size_m must be > 0, got {self.cell_size_m}")
        self.heights_m = h

    @property
    def size_m(self) -> tuple[float, float]:
        nx, ny = self.heights_m.shape
        return ((nx - 1) * self.cell_size_m, (ny - 1) * self.cell_size_m)


def resolve_path(path: str) -> Path:
    p = Path(path)
    if not p.is_absolute():
        p = REPO_ROOT / p
    if not p.is_file():
        raise FileNotFoundError(f"robot MJCF not found: {p} (sim.robot_xml={path!r})")
    return p


@functools.lru_cache(maxsize=8)
def robot_com_heights(robot_xml: str) -> tuple[float, float]:
    """(stance, extended) [m]: heights of the robot's CoM above its lowest foot's sole, trunk
    level, by the C engine's kinematics on the MJCF alone (no terrain, no sim options).

    - stance: in the MJCF's ``stance`` keyframe (the nominal pose q-bar).
    - extended: legs straight down at full knee extension: hips as in the keyframe, every
      knee at the end of its range nearest to straight, and the one thigh angle (within the
      thigh's range, the same on every leg) that puts the CoM highest, i.e. the feet under
      the hips.

    Leg joints are recognised by name (``*_hip_joint``, ``*_thigh_joint``, ``*_calf_joint``),
    feet by the FOOT_GEOMS names (spheres: the sole is the centre minus the radius)."""
    m = mujoco.MjModel.from_xml_path(str(resolve_path(robot_xml)))
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stance")
    if key < 0:
        raise ValueError(f"{robot_xml}: the MJCF needs a keyframe named 'stance'")
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in FOOT_GEOMS]
    radius = m.geom_size[feet, 0]

    def joints(part: str) -> list[int]:
        return [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_{part}_joint") for leg in LEG_NAMES]

    def com_height(q: np.ndarray) -> float:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return float(d.subtree_com[root, 2] - (d.geom_xpos[feet, 2] - radius).min())

    q0 = np.array(m.key_qpos[key], dtype=np.float64)
    stance = com_height(q0)
    q = q0.copy()
    for j in joints("calf"):
        lo, hi = m.jnt_range[j]
        q[m.jnt_qposadr[j]] = lo if abs(lo) < abs(hi) else hi
    thighs = [m.jnt_qposadr[j] for j in joints("thigh")]
    lo, hi = m.jnt_range[joints("thigh")[0]]

    def with_thighs(th: float) -> float:
        q[thighs] = th
        return com_height(q)

    best = max(np.arange(lo, hi, 0.01), key=with_thighs)  # coarse, then fine around the best
    extended = max(with_thighs(th) for th in np.arange(best - 0.01, best + 0.01, 1e-4))
    return stance, extended


def joint_noise_foot_drop(mjm: mujoco.MjModel, qpos: np.ndarray, foot_geoms, noise_rad: float,
                          joint_qpos: slice = slice(7, 19)) -> float:
    """How far below the pose ``qpos`` (the nominal stance) a spawn's joint noise U(+-noise_rad)
    per joint can put a foot [m]: the worst of the 27 corner/centre combinations of a leg's three
    joints (the same signs on every leg), by the C engine's kinematics. The spawn clearance added
    above the ground so that no foot starts inside it (13.6 mm for the A1 at 0.05 rad); the
    C-MuJoCo runtime reads it from policy.json (dhim.deploy.spec)."""
    import itertools

    if noise_rad <= 0:
        return 0.0
    d = mujoco.MjData(mjm)
    q0 = np.asarray(qpos, dtype=np.float64).copy()
    feet = [int(g) for g in foot_geoms]
    n = len(range(*joint_qpos.indices(len(q0))))

    def feet_z(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(mjm, d)
        return d.geom_xpos[feet, 2].copy()

    nominal = feet_z(q0)
    drop = 0.0
    for signs in itertools.product((-1.0, 0.0, 1.0), repeat=3):
        q = q0.copy()
        q[joint_qpos] += noise_rad * np.tile(signs, n // 3)
        drop = max(drop, float((nominal - feet_z(q)).max()))
    return drop


def _geom_class(g: mujoco.MjsGeom) -> str:
    return g.classname.name if g.classname is not None else ""


def build_model(cfg: SimCfg, terrain: HeightField | None = None, spec_hook=None) -> mujoco.MjModel:
    """Robot + terrain -> compiled MjModel, with the physics options of ``cfg`` applied.

    ``spec_hook(spec)``, if given, edits the MjSpec last, before compilation (scenes that add
    bodies, e.g. the MATRIX testbed in dhim/matrix)."""
    spec = mujoco.MjSpec.from_file(str(resolve_path(cfg.robot_xml)))
    opt = spec.option
    opt.timestep = cfg.timestep_s
    opt.gravity = [0.0, 0.0, -cfg.gravity_mps2]
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if cfg.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    opt.impratio = cfg.impratio
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON if cfg.solver == "newton" else mujoco.mjtSolver.mjSOL_CG
    opt.iterations = cfg.iterations
    opt.ls_iterations = cfg.ls_iterations
    opt.integrator = (
        mujoco.mjtIntegrator.mjINT_EULER if cfg.integrator == "euler" else mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    )

    # PD gains and torque limit on every position actuator
    for act in spec.actuators:
        act.gainprm[0] = cfg.kp
        act.biasprm[0:3] = [0.0, -cfg.kp, -cfg.kd]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-cfg.torque_limit, cfg.torque_limit]
    if not cfg.joint_frictionloss:
        for j in spec.joints:
            j.frictionloss = 0.0

    # which collision geoms may touch the terrain
    for g in spec.geoms:
        cls = _geom_class(g)
        if cls not in ROBOT_COLLISION_CLASSES:
            continue
        if cls not in cfg.terrain_collision_classes:
            g.contype = 0
            g.conaffinity = 0
        if cls == "foot":
            g.condim = cfg.foot_condim

    # a regolith-grey checker so videos show motion and depth (visual only)
    spec.add_texture(name="regolith", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.52, 0.52, 0.50], rgb2=[0.44, 0.44, 0.43], width=256, height=256)
    spec.add_material(name="regolith", textures=["", "regolith"], texrepeat=[40, 40], texuniform=True)
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.05, 0.05, 0.08], rgb2=[0.0, 0.0, 0.0], width=64, height=64)
    wb = spec.worldbody
    if terrain is None:
        wb.add_geom(
            name=TERRAIN_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
            contype=1, conaffinity=0, friction=[cfg.terrain_friction, 0.005, 0.0001], material="regolith",
            group=TERRAIN_GROUP,
        )
    else:
        h = terrain.heights_m
        nx, ny = h.shape
        lo, hi = float(h.min()), float(h.max())
        span = max(hi - lo, 1e-3)
        sx, sy = terrain.size_m
        # MuJoCo: nrow samples along y, ncol along x, row-major, first sample at (-size_x, -size_y)
        data = ((h - lo) / span).T.astype(np.float32)
        spec.add_hfield(
            name="terrain_hfield", size=[sx / 2, sy / 2, span, 1.0], nrow=ny, ncol=nx,
            userdata=data.ravel().tolist(),
        )
        wb.add_geom(
            name=TERRAIN_GEOM, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain_hfield",
            pos=[terrain.x0 + sx / 2, terrain.y0 + sy / 2, lo], contype=1, conaffinity=0,
            friction=[cfg.terrain_friction, 0.005, 0.0001], material="regolith", group=TERRAIN_GROUP,
        )
    # a light so offscreen renders are not black
    wb.add_light(pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    if spec_hook is not None:
        spec_hook(spec)
    return spec.compile()
