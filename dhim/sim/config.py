"""Configuration of the batched MuJoCo-Warp simulator."""

from __future__ import annotations

from dataclasses import dataclass, field

from dhim.utils.config import ConfigError

#: the Moon's surface gravity [m/s^2]: the task's (SimCfg.gravity_mps2), the target the MATRIX
#: suspension emulates, the centre of the gravity-DR range. Declared here only.
G_MOON_MPS2 = 1.62
#: the Earth's (the MATRIX lab's) gravity [m/s^2]. Declared here only.
G_EARTH_MPS2 = 9.81

#: collision classes of assets/a1/a1.xml (the geom default classes)
ROBOT_COLLISION_CLASSES = ("trunk", "hipcol", "thigh", "calf", "foot")


@dataclass
class SimCfg:
    """Physics settings. Defaults: HIMLoco/legged_gym A1 control, Menagerie contact model,
    except where a measurement (scripts/bench.py, docs/performance.md) chose otherwise."""

    robot_xml: str = "assets/a1/a1.xml"  #: relative to the repository root, or absolute
    timestep_s: float = 0.005
    decimation: int = 4  #: physics steps per policy step (0.005 s x 4 = 50 Hz policy)
    kp: float = 40.0  #: joint PD stiffness [N m / rad]
    kd: float = 1.0  #: joint PD damping [N m s / rad]
    torque_limit: float = 33.5  #: |tau| clip [N m] (A1 motor limit)
    gravity_mps2: float = G_MOON_MPS2  #: default magnitude; per-world values are written by the env
    cone: str = "elliptic"  #: "elliptic" | "pyramidal"
    impratio: float = 100.0
    solver: str = "newton"  #: "newton" | "cg"
    iterations: int = 100
    ls_iterations: int = 50
    integrator: str = "euler"  #: "euler" | "implicitfast"
    foot_condim: int = 6
    joint_frictionloss: bool = True  #: keep the Menagerie 0.2 N m joint friction loss
    #: which robot collision classes touch the terrain; the others collide with nothing
    terrain_collision_classes: list[str] = field(default_factory=lambda: ["trunk", "thigh", "calf", "foot"])
    terrain_friction: float = 0.8
    #: a sphere (a foot) on a heightfield gets one contact, measured against the surface, instead of
    #: MuJoCo's up to four from the prisms under it, whose sides lean the normals of 36 % of the feet's
    #: contacts on level ground (dhim/sim/hfield_contacts.py, docs/simulator.md). False: MuJoCo's
    hfield_surface_contacts: bool = True
    #: contact pool size per world (naconmax = nconmax x nworld) and constraint rows per world;
    #: null = derived from the model (Simulator.default_buffer_sizes)
    nconmax: int | None = None
    njmax: int | None = None
    randomize_friction: bool = False  #: allocate per-world geom friction (the env writes it)
    use_graph: bool = True  #: capture one policy step as a (CUDA) graph
    #: contact counted as "touching" when its signed distance is below this [m]
    contact_dist_threshold_m: float = 0.002

    def validate(self, path: str = "sim") -> None:
        p = f"{path}." if path else ""
        if self.timestep_s <= 0:
            raise ConfigError(f"{p}timestep_s must be > 0, got {self.timestep_s}")
        if self.decimation < 1:
            raise ConfigError(f"{p}decimation must be >= 1, got {self.decimation}")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ConfigError(f"{p}cone must be 'elliptic' or 'pyramidal', got {self.cone!r}")
        if self.solver not in ("newton", "cg"):
            raise ConfigError(f"{p}solver must be 'newton' or 'cg', got {self.solver!r}")
        if self.integrator not in ("euler", "implicitfast"):
            raise ConfigError(f"{p}integrator must be 'euler' or 'implicitfast', got {self.integrator!r}")
        if self.foot_condim not in (1, 3, 4, 6):
            raise ConfigError(f"{p}foot_condim must be 1, 3, 4 or 6, got {self.foot_condim}")
        bad = [c for c in self.terrain_collision_classes if c not in ROBOT_COLLISION_CLASSES]
        if bad:
            raise ConfigError(
                f"{p}terrain_collision_classes: unknown class {bad[0]!r} (known: {', '.join(ROBOT_COLLISION_CLASSES)})"
            )
        if "foot" not in self.terrain_collision_classes:
            raise ConfigError(f"{p}terrain_collision_classes must include 'foot'")
        for k in ("kp", "kd", "torque_limit", "impratio", "terrain_friction"):
            if getattr(self, k) < 0:
                raise ConfigError(f"{p}{k} must be >= 0")
        if self.iterations < 1 or self.ls_iterations < 1:
            raise ConfigError(f"{p}iterations and ls_iterations must be >= 1")
        for k in ("nconmax", "njmax"):
            v = getattr(self, k)
            if v is not None and v < 1:
                raise ConfigError(f"{p}{k} must be >= 1 or null, got {v}")
