"""Configuration of the lunar_pronk task (SPEC §4). Every number of the task is here, but for what
the robot's MJCF defines (the stance and threshold heights: ``derived_heights``): these dataclasses
are the defaults and the schema of the config groups task, reward and sim2real (dhim/config.py
puts them under configs/'s options, which hold only what differs)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dhim.sim.config import G_EARTH_MPS2, G_MOON_MPS2, SimCfg
from dhim.terrain.config import TerrainCfg
from dhim.utils.config import ConfigError


def _range(path: str, r: list[float], lo: float | None = None) -> None:
    if len(r) != 2 or r[0] > r[1]:
        raise ConfigError(f"{path} must be [min, max] with min <= max, got {r}")
    if lo is not None and r[0] < lo:
        raise ConfigError(f"{path} must be >= {lo}, got {r}")


@dataclass
class CommandCfg:
    """Per-episode commands. v_x^cmd is drawn from ``vx_choices_mps`` when that list is not
    empty (e.g. the paper's treadmill speeds), else uniformly from ``vx_range_mps``."""

    #: covers 0 and the paper's treadmill speeds 0.3 / 0.5 / 0.7
    vx_range_mps: list[float] = field(default_factory=lambda: [0.0, 0.7])
    vx_choices_mps: list[float] = field(default_factory=list)  #: e.g. [0.0, 0.3, 0.5, 0.7] to draw only those
    #: commanded apex CoM height (stance 0.28 m)
    h_cmd_range_m: list[float] = field(default_factory=lambda: [0.5, 0.65])

    def validate(self, path: str) -> None:
        _range(f"{path}.vx_range_mps", self.vx_range_mps)
        _range(f"{path}.h_cmd_range_m", self.h_cmd_range_m, 0.0)


@dataclass
class NoiseCfg:
    """Uniform observation noise, legged_gym style: U(-1, 1) * value * level * obs scale."""

    enabled: bool = True
    level: float = 1.0
    ang_vel: float = 0.2
    gravity: float = 0.05
    joint_pos: float = 0.01
    joint_vel: float = 1.5


@dataclass
class ObsCfg:
    """Observation scales (legged_gym), noise, history lengths and the critic's height scan."""

    lin_vel_scale: float = 2.0
    ang_vel_scale: float = 0.25
    joint_pos_scale: float = 1.0
    joint_vel_scale: float = 0.05
    h_cmd_scale: float = 1.0
    noise: NoiseCfg = field(default_factory=NoiseCfg)
    short_len: int = 6  #: H_s = o_{t-5..t}
    long_len: int = 15  #: H_l = o_{t-42}, o_{t-39}, ..., o_t
    long_stride: int = 3
    scan_points: int = 9  #: height scan: scan_points x scan_points grid around the CoM (yaw frame)
    scan_spacing_m: float = 0.1
    clip: float = 100.0

    def validate(self, path: str) -> None:
        if self.short_len < 1 or self.long_len < 1 or self.long_stride < 1:
            raise ConfigError(f"{path}: short_len, long_len and long_stride must be >= 1")
        if self.scan_points < 1:
            raise ConfigError(f"{path}.scan_points must be >= 1")


#: h_thr's margin above the CoM height with the legs fully extended [m]
H_THR_MARGIN_M = 0.01


def derived_heights(robot_xml: str) -> tuple[float, float]:
    """(h_stance, h_thr) [m] of the task, from the robot's MJCF (``robot_com_heights``: the CoM
    above the lowest sole, in the ``stance`` keyframe and with the legs fully extended):

    - h_stance = the stance keyframe's CoM height, rounded to the cm (our A1: 0.2836 -> 0.28);
    - h_thr = the fully-extended CoM height + H_THR_MARGIN_M, rounded up to the cm (our A1:
      0.3422 + 0.01 -> 0.36): a push-off, however far it extends the legs, stays "near the
      ground" (G = 1), and only a flight goes above h_thr.

    The cm rounding keeps these two the round numbers the reward was tuned with (the exact
    0.2836 would move v_thr by ~1 %); a change of the MJCF that moves them by a cm shows."""
    from dhim.sim.model import robot_com_heights

    stance, extended = robot_com_heights(robot_xml)
    return round(stance, 2), math.ceil(round((extended + H_THR_MARGIN_M) * 100.0, 6)) / 100.0


@dataclass
class RewardCfg:
    """The Phase-Adaptive Gated Reward (paper Sec. II-C, SPEC §4; reward=phase is these defaults):

        R = sum over the names in ``scales`` of  scales[name] * term_name,

    each term computed, unweighted, by the function registered under its name in
    ``dhim.envs.rewards.TERMS`` (the gates inside it), and logged as ``Episode/rew_<name>``.
    Two kinds of number, by where they sit in the paper's formulas:

    - ``scales``: the outer weight of each term of R, keyed by term name. velocity and
      regularization are R_global's w_v and w_r; peak weighs the R_peak indicator and apex our
      dense apex term; takeoff, flight and land are outer weights of the stage terms beside
      their gates (1: the paper's R_t); termination is paid on a failure (0: the paper has
      none). A name that is no registered term is a ConfigError naming the key. A registered
      term that ``scales`` does not list is off: not computed, not summed, not logged — so a
      new term never changes the reward of a config (or checkpoint) written before it.
    - named fields: the coefficients inside the paper's formulas and the gating structure:
      ``gated`` (false: the "w/o Phase Reward" ablation, every stage gate 1), alpha (v_thr),
      k_v, c_torque / c_action_rate / c_joint_vel (R_reg), delta_h_m (R_peak), apex_sigma_m
      (ours), k_z (R_takeoff), w_f in R_flight = -w_f (roll^2 + pitch^2) and w_h in
      R_land = -v_z^2 - w_h max_i h_foot,i. w_f and w_h keep the paper's names: they are
      coefficients of its R_flight and R_land (w_h weighs foot height against v_z^2), not
      outer weights; scales.flight multiplies w_f's term as a whole.

    Physics is not here: g in v_thr is the task's (task.sim.gravity_mps2); h_stance_m and
    h_thr_m are derived from the MJCF (``derived_heights``) unless set here (an override)."""

    gated: bool = True
    #: CoM height standing at the nominal pose; null = derived from the MJCF (derived_heights: 0.28 m)
    h_stance_m: float | None = None
    #: near-ground flag G = 1[h <= h_thr], and what counts as a jump; null = derived from the MJCF
    #: (the CoM height with the legs fully extended, 0.342, + 1 cm, rounded up to the cm: 0.36 m)
    h_thr_m: float | None = None
    alpha: float = 0.5
    k_v: float = 4.0  #: velocity: exp(-k_v (v_x - v_x_cmd)^2)
    #: regularization: -R_reg, R_reg = c_torque |tau|^2 + c_action_rate |a_t - a_t-1|^2 + c_joint_vel |qdot|^2
    c_torque: float = 1.0e-4
    c_action_rate: float = 0.01
    c_joint_vel: float = 0.0
    delta_h_m: float = 0.04  #: peak: R_peak = 1[|max h - h_cmd| <= delta_h], once per jump (paid near the ground)
    #: ours: the apex term w_flight exp(-((apex - h_cmd) / sigma)^2), apex = the flight's predicted apex
    apex_sigma_m: float = 0.1
    k_z: float = 4.0  #: takeoff: R_takeoff = exp(-k_z (v_z - v_thr)^2)
    #: flight: R_flight = -w_f (roll^2 + pitch^2). 4, so that rearing up (CoM above h_thr at pitch
    #: ~1 rad) costs more than the apex term pays, and a landing inside the 0.25 rad tolerance is worth it
    w_f: float = 4.0
    w_h: float = 1.0  #: land: R_land = -v_z^2 - w_h max_i h_foot,i
    #: outer weight per term name (dhim.envs.rewards.TERMS; override: reward.scales.peak=20). Chosen so
    #: that pronking at h_cmd is the best-paid behaviour, shown on scripted behaviours through the real
    #: env (scripts/reward_check.py; tests/test_reward_behaviours.py): stand ~50/s, pronk ~96/s.
    scales: dict[str, float] = field(
        default_factory=lambda: {
            "velocity": 1.0,  # the paper's w_v: at most 50 per second, the ceiling of any ground-bound behaviour
            "regularization": 1.0,  # the paper's w_r
            "peak": 10.0,  # the one-time R_peak indicator
            "apex": 2.0,  # ours, dense beside R_peak: a ~1 s flight at h_cmd earns ~100
            "takeoff": 1.0,  # stage terms: 1 = the paper's R_t
            "flight": 1.0,
            "land": 1.0,
            "termination": 0.0,  # paid on a failure (not on a time-out); the paper has none
        }
    )

    def term_names(self) -> tuple[str, ...]:
        """The terms R sums (those ``scales`` lists), in the registry's order."""
        from dhim.envs.rewards import TERMS

        self._check_scales("reward")
        return tuple(name for name in TERMS if name in self.scales)

    def _check_scales(self, path: str) -> None:
        from dhim.envs.rewards import TERMS

        for name, w in self.scales.items():
            if name not in TERMS:
                raise ConfigError(f"unknown reward term {path + '.scales.' + str(name)!r} "
                                  f"(terms: {', '.join(TERMS)}; a new one is registered in dhim/envs/rewards.py)")
            if not math.isfinite(w):
                raise ConfigError(f"{path}.scales.{name} must be a finite number, got {w}")

    def validate(self, path: str) -> None:
        self._check_scales(path)
        if any(h is not None and h <= 0 for h in (self.h_thr_m, self.h_stance_m)):
            raise ConfigError(f"{path}: h_thr_m and h_stance_m must be > 0 (or null: derived from the MJCF)")
        if self.delta_h_m < 0 or self.k_v < 0 or self.k_z < 0:
            raise ConfigError(f"{path}: delta_h_m, k_v and k_z must be >= 0")
        if self.apex_sigma_m <= 0:
            raise ConfigError(f"{path}.apex_sigma_m must be > 0, got {self.apex_sigma_m}")


@dataclass
class TerminationCfg:
    contact_classes: list[str] = field(default_factory=lambda: ["trunk", "thigh"])  #: terminate on terrain contact
    tilt_limit_rad: float = 1.0  #: terminate when the trunk's z axis is this far from vertical
    #: a world whose trunk moves faster than this (any axis) has blown up: reset, count, no reward.
    #: The A1 cannot reach it under lunar gravity (a pronk takes off at ~1.4 m/s; 10 m/s is ~600 J
    #: of kinetic energy, its 12 motors give < 200 J in a 20 ms policy step); at 50 m/s (before
    #: 2026-12-15) the states on the way to a blow-up were paid R_land = -v_z^2 of up to
    #: -2500 per step and fed the estimator 20-50 m/s targets. Those were contact blow-ups
    #: (mujoco-warp's heightfield witness points, fixed in dhim/sim/mjw_fixes.py); this stays as the
    #: net for any other (docs/simulator.md, "Non-finite worlds and blow-ups").
    max_speed_mps: float = 10.0  #: a safety limit, not the task: a resumed run takes today's (RESUME_TODAY)

    def validate(self, path: str) -> None:
        from dhim.sim.config import ROBOT_COLLISION_CLASSES

        bad = [c for c in self.contact_classes if c not in ROBOT_COLLISION_CLASSES]
        if bad:
            raise ConfigError(f"{path}.contact_classes: unknown class {bad[0]!r}")


#: The MATRIX cable tension fluctuates by 0 to this much, in kg-equivalent (paper Sec. IV-B) ...
CABLE_FLUCTUATION_KG = 1.2
#: ... on the robot of this mass (the paper's "12.5 kg"; our MJCF's is 12.45 kg)
PAPER_ROBOT_MASS_KG = 12.5


def cable_fluctuation_n() -> float:
    """The cable's tension fluctuation as a force [N]: 1.2 kg-equivalent x g_earth = 11.77 N."""
    return CABLE_FLUCTUATION_KG * G_EARTH_MPS2


def cable_fluctuation_mps2() -> float:
    """The same fluctuation as effective gravity on the robot [m/s^2]: 11.77 N / 12.5 kg = 0.94."""
    return cable_fluctuation_n() / PAPER_ROBOT_MASS_KG


def gravity_dr_range(g_mps2: float = G_MOON_MPS2) -> list[float]:
    """The gravity-DR range [m/s^2]: g +- the cable fluctuation, to the cm/s^2 (1.62 +- 0.94 =
    [0.68, 2.56]). The default of ``GravityDRCfg.range_mps2`` at the Moon's gravity; the composed
    config derives it from the task's (task.sim.gravity_mps2: dhim.config.DERIVED), so overriding
    that moves the range, unless sim2real.gravity.range_mps2 is given too. (An EnvCfg built in code
    with another SimCfg.gravity_mps2 sets it itself.)"""
    dg = cable_fluctuation_mps2()
    return [round(g_mps2 - dg, 2), round(g_mps2 + dg, 2)]


@dataclass
class GravityDRCfg:
    """g ~ U(range) per world, redrawn at every reset. Default range: the MATRIX cable tension
    fluctuates by 0-1.2 kg-equivalent on the 12.5 kg robot (paper Sec. IV-B), i.e. up to
    1.2 g_earth / 12.5 = 0.94 m/s^2 of effective gravity around the task's: ``gravity_dr_range``."""

    enabled: bool = True
    range_mps2: list[float] = field(default_factory=gravity_dr_range)

    def validate(self, path: str) -> None:
        _range(f"{path}.range_mps2", self.range_mps2, 0.0)


@dataclass
class DisturbanceCfg:
    """Phase-triggered downward force on the trunk when a world enters the takeoff or the
    landing phase (paper Sec. IV-B: cable slack near those transitions). Magnitude default:
    up to the measured 1.2 kg-equivalent tension fluctuation, 1.2 g_earth = 11.8 N
    (``cable_fluctuation_n``, to 0.1 N)."""

    enabled: bool = True
    probability: float = 0.5
    force_range_n: list[float] = field(default_factory=lambda: [3.0, round(cable_fluctuation_n(), 1)])
    duration_range_s: list[float] = field(default_factory=lambda: [0.02, 0.1])
    on_takeoff: bool = True
    on_landing: bool = True

    def validate(self, path: str) -> None:
        if not 0.0 <= self.probability <= 1.0:
            raise ConfigError(f"{path}.probability must be in [0, 1], got {self.probability}")
        _range(f"{path}.force_range_n", self.force_range_n, 0.0)
        _range(f"{path}.duration_range_s", self.duration_range_s, 0.0)


@dataclass
class Sim2RealCfg:
    """The paper's real-world ablation: none / dr / pd / dr_pd (configs/sim2real/). The default
    is dr_pd, the trained task: gravity DR and the phase-triggered disturbance both on."""

    name: str = "dr_pd"
    gravity: GravityDRCfg = field(default_factory=GravityDRCfg)
    disturbance: DisturbanceCfg = field(default_factory=DisturbanceCfg)


@dataclass
class DomainRandCfg:
    friction_enabled: bool = True
    friction_range: list[float] = field(default_factory=lambda: [0.5, 1.25])  #: foot friction (legged_gym range)

    def validate(self, path: str) -> None:
        _range(f"{path}.friction_range", self.friction_range, 0.0)


@dataclass
class SpawnCfg:
    """Where an episode starts. The stance pose is dropped from ``height_offset_m`` above the
    highest terrain under its CoM and its four feet (so no foot starts inside a bump). A share
    ``air_fraction`` of the episodes starts in the air instead, at the apex of a jump to h_cmd
    with the commanded forward speed (reference-state initialisation: from the first
    iteration on, the policy meets flights and landings, which it would otherwise have to
    discover from standing). 0.25 is the trained task's; evaluation, the scripted behaviours and
    MATRIX set 0 (they always start on the ground: dhim/inference.py, dhim/eval/scripted.py,
    dhim/matrix/env.py), ``reward=paper`` sets 0 too."""

    xy_noise_m: float = 0.5  #: uniform offset from the patch origin
    random_yaw: bool = True
    joint_noise_rad: float = 0.05
    height_offset_m: float = 0.01  #: dropped from this far above the highest ground under the footprint
    air_fraction: float = 0.25  #: episodes that start at the apex of a jump to h_cmd (training)

    def validate(self, path: str) -> None:
        if not 0.0 <= self.air_fraction <= 1.0:
            raise ConfigError(f"{path}.air_fraction must be in [0, 1], got {self.air_fraction}")
        if self.height_offset_m < 0 or self.xy_noise_m < 0 or self.joint_noise_rad < 0:
            raise ConfigError(f"{path}: height_offset_m, xy_noise_m and joint_noise_rad must be >= 0")


@dataclass
class LandingCfg:
    """Touchdown bookkeeping: a touchdown (a landing) is the first foot contact after a jump
    flight (CoM above h_thr) and at least ``min_air_steps`` policy steps with no foot on the
    ground; it is a success when roll and pitch are both within ``roll_pitch_tol_rad``."""

    min_air_steps: int = 5
    roll_pitch_tol_rad: float = 0.25


@dataclass
class EnvCfg:
    num_envs: int = 4096
    seed: int = 1
    episode_length_s: float = 20.0
    action_scale: float = 0.25  #: q* = q_bar + 0.25 a (HIMLoco A1)
    clip_actions: float = 100.0
    #: nominal pose q-bar (FR, FL, RR, RL x hip, thigh, calf) [rad]
    default_joint_pos: list[float] = field(
        default_factory=lambda: [-0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5]
    )
    sim: SimCfg = field(default_factory=SimCfg)
    terrain: TerrainCfg = field(default_factory=TerrainCfg)
    commands: CommandCfg = field(default_factory=CommandCfg)
    obs: ObsCfg = field(default_factory=ObsCfg)
    reward: RewardCfg = field(default_factory=RewardCfg)
    termination: TerminationCfg = field(default_factory=TerminationCfg)
    sim2real: Sim2RealCfg = field(default_factory=Sim2RealCfg)
    domain_rand: DomainRandCfg = field(default_factory=DomainRandCfg)
    spawn: SpawnCfg = field(default_factory=SpawnCfg)
    landing: LandingCfg = field(default_factory=LandingCfg)

    def task_heights(self) -> tuple[float, float]:
        """(h_stance_m, h_thr_m): ``reward.h_stance_m`` / ``reward.h_thr_m`` where set, else
        derived from the robot's MJCF (``derived_heights``)."""
        rc = self.reward
        if rc.h_stance_m is not None and rc.h_thr_m is not None:
            return rc.h_stance_m, rc.h_thr_m
        h_stance, h_thr = derived_heights(self.sim.robot_xml)
        return (h_stance if rc.h_stance_m is None else rc.h_stance_m, h_thr if rc.h_thr_m is None else rc.h_thr_m)

    def validate(self, path: str = "") -> None:
        if self.num_envs < 1:
            raise ConfigError(f"{path + '.' if path else ''}num_envs must be >= 1, got {self.num_envs}")
        if len(self.default_joint_pos) != 12:
            raise ConfigError("default_joint_pos must have 12 entries")
        if self.episode_length_s <= 0:
            raise ConfigError("episode_length_s must be > 0")
