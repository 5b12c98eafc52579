"""Configuration of the emulated MATRIX testbed: the defaults (no YAML repeats them; a file for
``matrix_eval.py --config`` holds what differs, ``--set key=value`` overrides one).

Numbers that describe hardware we do not have are engineering guesses, each justified where
it is defined; the ones that the paper gives (2:1 pulley, m_cw sizing, 0.3/0.5/0.7 m/s, four
scenes, 10 trials of 20 s) are used as given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dhim.sim.config import G_EARTH_MPS2
from dhim.utils.config import ConfigError


@dataclass
class SuspensionCfg:
    """Cable from the trunk harness over a 2:1 pulley block to a counterweight.

    - ``target_gravity_mps2``: the gravity the testbed emulates; null = the task's
      (``task.sim.gravity_mps2`` of the policy's config, the Moon's 1.62: one source).
    - ``counterweight_kg``: null = sized by the law m_cw = m (1 - g/g_earth) / 2 for the
      robot's mass in the MJCF (12.45 kg -> 5.20 kg for g = 1.62).
    - ``pulley_height_m``: ceiling pulley 2.5 m above the belt surface: a lab crane rail over a
      treadmill on a motion platform. The cable to the harness (~2.1 m) then tilts 8 deg when
      the robot drifts 0.3 m sideways — the "lateral motion tilts the cable" disturbance.
    - ``cable_timeconst_s`` / ``cable_dampratio``: the cable's elasticity and damping as the
      softness of the tendon-limit constraint (MuJoCo solref; 0.02 s critically damped is
      MuJoCo's default). Measured: 0.45 mm of static stretch under the 102 N pull, i.e.
      ~220 kN/m at the harness — a steel or Dyneema cable of a few metres (EA/L ~ 10^5 N/m).
      The stiffness sets how hard the cable snaps taut after a slack phase (the peak, not the
      p5-p95 band, of the tension: ``--tension-demo`` peaks at ~130 / 55 / 31 kg-equivalent
      for 0.02 / 0.05 / 0.1 s); a softer harness strap is a larger value.
    - ``pulley_friction_n``: dry (Coulomb) friction on the counterweight's motion: the pulley
      bearings and the cable running over the sheaves, referred to the counterweight branch.
      ~3 % of the 51 N cable tension. It is a joint friction of the counterweight, not MuJoCo's
      tendon frictionloss, because the latter acts on a slack cable too (it would push).
    - ``pulley_inertia_kg``: the sheaves' rotational inertia referred to the counterweight
      (I / r^2), added to its inertia (armature).
    - ``counterweight_travel_m``: +- travel of the counterweight on its guide before it hits
      an end stop (a joint limit).
    """

    target_gravity_mps2: float | None = None
    earth_gravity_mps2: float = G_EARTH_MPS2  #: the lab
    counterweight_kg: float | None = None
    pulley_height_m: float = 2.5
    counterweight_offset_y_m: float = 1.0  #: the counterweight hangs beside the platform (+y)
    counterweight_rest_height_m: float = 1.25  #: its height above the belt when the robot stands
    counterweight_travel_m: float = 1.1
    harness_pos: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.06])  #: on the trunk (top)
    cable_timeconst_s: float = 0.02
    cable_dampratio: float = 1.0
    pulley_friction_n: float = 1.5
    pulley_inertia_kg: float = 0.1

    def validate(self, path: str = "suspension") -> None:
        if self.target_gravity_mps2 is not None and not 0.0 <= self.target_gravity_mps2 <= self.earth_gravity_mps2:
            raise ConfigError(f"{path}.target_gravity_mps2 must be in [0, earth_gravity_mps2]")
        if self.counterweight_kg is not None and self.counterweight_kg < 0:
            raise ConfigError(f"{path}.counterweight_kg must be >= 0 or null")
        if len(self.harness_pos) != 3:
            raise ConfigError(f"{path}.harness_pos must have 3 entries")
        if self.pulley_height_m <= self.counterweight_rest_height_m + 0.1:
            raise ConfigError(f"{path}: the counterweight must rest below the pulley")
        if self.counterweight_rest_height_m - self.counterweight_travel_m < -0.9:
            raise ConfigError(f"{path}: counterweight travel reaches below the lab floor")
        for k in ("cable_timeconst_s", "cable_dampratio"):
            if getattr(self, k) <= 0:
                raise ConfigError(f"{path}.{k} must be > 0")
        for k in ("pulley_friction_n", "pulley_inertia_kg", "counterweight_travel_m"):
            if getattr(self, k) < 0:
                raise ConfigError(f"{path}.{k} must be >= 0")


@dataclass
class PlatformCfg:
    """Motion platform (roll/pitch only, as the paper drives its Stewart platform) with a
    treadmill on top.

    - The platform tilts about a pivot at the belt surface under the robot (the robot's
      footing does not rise or fall with the tilt), within +-``max_tilt_deg`` (a typical 6-DoF
      platform's roll/pitch range) at most ``max_rate_dps`` (a typical platform's angular
      speed; the virtual terrain asks ~30 deg/s at 0.7 m/s over a 20 deg slope change in 0.5 m).
    - Deck: ``deck_length_m`` x ``deck_width_m`` usable belt (a treadmill's running surface);
      a robot whose CoM leaves it has left the treadmill (a failed trial).
    - The belt is a box on a slide joint along the platform's x axis. Its speed is held by
      making it very heavy (``belt_inertia_kg``: the robot's friction forces change its speed by
      < 1e-3 m/s per policy step) and re-setting its velocity every policy step: an ideal speed
      servo, as a treadmill's drive is, without an actuator (the robot's 12-actuator ctrl layout
      stays as it is). The box is longer than the deck by ``belt_wrap_m`` at each end and its
      position is wrapped back by 2 x belt_wrap_m when it has run that far, which leaves the
      surface under the robot unchanged (a conveyor's belt is endless).
    """

    max_tilt_deg: float = 25.0
    max_rate_dps: float = 60.0
    deck_length_m: float = 2.0
    deck_width_m: float = 0.8
    belt_thickness_m: float = 0.04
    belt_wrap_m: float = 1.0
    belt_inertia_kg: float = 1000.0
    belt_friction: float | None = None  #: null: the sim's terrain_friction (the training ground's)

    def validate(self, path: str = "platform") -> None:
        for k in ("max_tilt_deg", "max_rate_dps", "deck_length_m", "deck_width_m", "belt_thickness_m",
                  "belt_wrap_m", "belt_inertia_kg"):
            if getattr(self, k) <= 0:
                raise ConfigError(f"{path}.{k} must be > 0")
        if self.max_tilt_deg >= 60:
            raise ConfigError(f"{path}.max_tilt_deg must be < 60")


@dataclass
class TreadmillCfg:
    """How the belt speed is set.

    - ``fixed`` (the paper's protocol, Tables II-III: "a treadmill operating at three speeds"):
      the belt runs at the trial's speed, which is also the robot's command v_x^cmd and the
      avatar's commanded forward velocity. The avatar still moves over the virtual terrain by
      the robot's actual velocity over the belt, so the terrain is where the robot really is;
      a robot slower than the belt drifts back and leaves the deck.
    - ``twin``: the belt follows the avatar's forward velocity (the robot's velocity over the
      belt, low-passed with ``time_constant_s``) plus a centring term ``centering_gain`` x the
      robot's offset along the deck (velocity matching alone lets the position drift), within
      +-``max_speed_mps``. The trial speed is the command and the initial belt speed.
    """

    mode: str = "fixed"
    time_constant_s: float = 0.5
    centering_gain: float = 0.5  #: 1/s
    max_speed_mps: float = 1.5

    def validate(self, path: str = "treadmill") -> None:
        if self.mode not in ("fixed", "twin"):
            raise ConfigError(f"{path}.mode must be 'fixed' or 'twin', got {self.mode!r}")
        if self.time_constant_s <= 0 or self.max_speed_mps <= 0 or self.centering_gain < 0:
            raise ConfigError(f"{path}: time_constant_s, max_speed_mps must be > 0, centering_gain >= 0")


@dataclass
class TwinCfg:
    """The digital twin's rays: F/B/L/R at +-``ray_dx_m`` / +-``ray_dy_m`` of the footprint
    centre. The A1's feet stand at x +-0.19 m, y +-0.13 m: rays just outside the support
    polygon give the slope the four feet stand on (wider rays would average away the bumps
    the feet feel; narrower ones would alias the 0.1 m terrain cells)."""

    ray_dx_m: float = 0.3
    ray_dy_m: float = 0.2

    def validate(self, path: str = "twin") -> None:
        if self.ray_dx_m <= 0 or self.ray_dy_m <= 0:
            raise ConfigError(f"{path}: ray_dx_m and ray_dy_m must be > 0")


@dataclass
class ProtocolCfg:
    """The paper's real-world protocol (Sec. IV-D): speeds x scenes x trials of <= 20 s.

    Trial starts: the centre of patch (row, col) of the scene's 4 x 4 grid (rows
    ``start_rows``, columns cycling), plus a uniform offset of +-``start_xy_noise_m``, heading
    +x (along the rows): 20 s at 0.7 m/s from row 1 stays on the scene's patches. The
    platform starts level and slews to the twin's first command at its rate limit.
    ``h_cmd_m`` null: the middle of the checkpoint's training range. ``obs_noise``: keep the
    training observation noise (a real robot's sensors are noisy too).
    """

    speeds_mps: list[float] = field(default_factory=lambda: [0.3, 0.5, 0.7])
    scenes: list[str] = field(default_factory=lambda: ["mare_plains", "uneven_ground", "hilly", "crater"])
    table2_scene: str = "mare_plains"  #: the paper's Table II terrain
    trials: int = 10
    duration_s: float = 20.0
    h_cmd_m: float | None = None
    start_rows: list[int] = field(default_factory=lambda: [0, 1])
    start_xy_noise_m: float = 1.0
    start_yaw_noise_deg: float = 0.0
    obs_noise: bool = True
    seed: int = 0

    def validate(self, path: str = "protocol") -> None:
        if not self.speeds_mps or any(v < 0 for v in self.speeds_mps):
            raise ConfigError(f"{path}.speeds_mps must be a non-empty list of speeds >= 0")
        if not self.scenes:
            raise ConfigError(f"{path}.scenes must not be empty")
        if self.trials < 1 or self.duration_s <= 0:
            raise ConfigError(f"{path}: trials must be >= 1 and duration_s > 0")
        if not self.start_rows or any(r < 0 for r in self.start_rows):
            raise ConfigError(f"{path}.start_rows must be non-empty row indices")


@dataclass
class MatrixCfg:
    suspension: SuspensionCfg = field(default_factory=SuspensionCfg)
    platform: PlatformCfg = field(default_factory=PlatformCfg)
    treadmill: TreadmillCfg = field(default_factory=TreadmillCfg)
    twin: TwinCfg = field(default_factory=TwinCfg)
    protocol: ProtocolCfg = field(default_factory=ProtocolCfg)

    def validate(self, path: str = "") -> None:
        p = f"{path}." if path else ""
        self.suspension.validate(p + "suspension")
        self.platform.validate(p + "platform")
        self.treadmill.validate(p + "treadmill")
        self.twin.validate(p + "twin")
        self.protocol.validate(p + "protocol")


def load_matrix_cfg(path: str | None = None, overrides: dict | None = None) -> MatrixCfg:
    """MatrixCfg: these dataclasses' defaults, the YAML file ``path`` if given (what differs from
    them) on top, and a nested dict of overrides on top of that; unknown keys fail with their full
    name. The defaults live here only (there is no default YAML to repeat them)."""
    from pathlib import Path

    import yaml

    from dhim.utils.config import from_dict

    data = (yaml.safe_load(Path(path).read_text()) or {}) if path else {}
    if overrides:
        data = _merge(data, overrides)
    return from_dict(MatrixCfg, data, "matrix")


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
