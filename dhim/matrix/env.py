"""The lunar_pronk task on the emulated MATRIX testbed: the policy's observations, histories
and terminations exactly as in training (LunarPronkEnv's code), the robot on a treadmill on a
tilting platform under Earth gravity, held by the counterweight cable.

One world = one trial. Per world: the trial's speed (the command v_x^cmd and, in ``fixed``
treadmill mode, the belt speed), h_cmd, the scene of the virtual terrain and the avatar's
start there. A world that ends (fall or 20 s) is reset and keeps running, so that physics
stays sane, but its trial is over: ``trial_over`` / ``trial_survival_s`` / ``trial_reason``
keep the first outcome, and the cable statistics stop with it.

What differs from training, on purpose (it is the testbed, not the training simulator):
gravity 9.81 with the counterweight (no gravity DR, no synthetic disturbances: the cable makes
the real ones), the ground is the belt (friction fixed, no friction DR), the robot starts at
the deck's centre heading along the belt, and "the robot left the treadmill" is a failure.
"""

from __future__ import annotations

import dataclasses

import torch

from dhim.envs.config import EnvCfg
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.envs.math_utils import quat_rotate_inverse
from dhim.matrix.config import MatrixCfg
from dhim.matrix.rig import DigitalTwin, MatrixRig
from dhim.matrix.scene import MatrixScene
from dhim.terrain.config import TerrainCfg

#: why a trial ended (``trial_reason`` codes)
REASONS = ("running", "time_out", "contact", "tilt", "off_deck", "nonfinite")
#: the termination causes (LunarPronkEnv._termination_causes + off_deck) as trial reasons, and
#: which one a trial is recorded under when several hold (the last of these that holds)
_REASON_OF_CAUSE = {"off_deck": "off_deck", "tilt": "tilt", "contact": "contact", "bad_world": "nonfinite"}
_REASON_PRIORITY = ("off_deck", "tilt", "contact", "bad_world")


@dataclasses.dataclass
class Trials:
    """Per-world trial settings (all length n)."""

    speed: torch.Tensor  #: treadmill / command speed [m/s]
    h_cmd: torch.Tensor  #: commanded apex height [m]
    scene: torch.Tensor  #: index into the VirtualTerrain's scenes
    start_xy: torch.Tensor  #: (n, 2) avatar start on its scene [m]
    yaw: torch.Tensor  #: treadmill heading in the virtual world [rad]

    def __len__(self) -> int:
        return int(self.speed.shape[0])

    def to(self, device: str) -> "Trials":
        return Trials(*(getattr(self, f.name).to(device) for f in dataclasses.fields(self)))


def matrix_env_cfg(env_cfg: EnvCfg, num_envs: int, mcfg: MatrixCfg) -> EnvCfg:
    """The training EnvCfg turned into the testbed's: n worlds, no heightfield (the belt is the
    ground), Earth gravity, no DR, no synthetic disturbances, spawn at the deck's centre."""
    s2r = env_cfg.sim2real
    noise = dataclasses.replace(env_cfg.obs.noise, enabled=env_cfg.obs.noise.enabled and mcfg.protocol.obs_noise)
    return dataclasses.replace(
        env_cfg,
        num_envs=int(num_envs),
        episode_length_s=float(mcfg.protocol.duration_s),
        sim=dataclasses.replace(env_cfg.sim, gravity_mps2=mcfg.suspension.earth_gravity_mps2, randomize_friction=False),
        terrain=TerrainCfg(kind="plane"),
        sim2real=dataclasses.replace(
            s2r, name=f"matrix({s2r.name})",
            gravity=dataclasses.replace(s2r.gravity, enabled=False),
            disturbance=dataclasses.replace(s2r.disturbance, enabled=False)),
        domain_rand=dataclasses.replace(env_cfg.domain_rand, friction_enabled=False),
        # on the deck, from as low as the joint noise allows (the cable starts just taut), never in the air
        spawn=dataclasses.replace(env_cfg.spawn, xy_noise_m=0.0, random_yaw=False, air_fraction=0.0, height_offset_m=0.0),
        obs=dataclasses.replace(env_cfg.obs, noise=noise),
    )


class MatrixEnv(LunarPronkEnv):
    """``LunarPronkEnv`` on the MATRIX scene, driven by the digital twin over ``terrain``."""

    def __init__(self, env_cfg: EnvCfg, mcfg: MatrixCfg, trials: Trials, terrain, device: str | None = None):
        mcfg.validate()
        self.mcfg = mcfg
        # the testbed emulates the gravity the policy was trained for (unless the MATRIX config sets one)
        self.scene = MatrixScene(mcfg, env_cfg.sim.robot_xml, env_cfg.sim.terrain_friction,
                                 task_gravity_mps2=env_cfg.sim.gravity_mps2)
        self._trials_host = trials
        self._virtual = terrain
        super().__init__(matrix_env_cfg(env_cfg, len(trials), mcfg), device=device, episode_extras="accumulate",
                         spec_hook=self.scene.spec_hook)

    # ------------------------------------------------------------------ setup
    def _nominal_gravity_mps2(self) -> float:
        """The task's gravity is the one the testbed emulates (its physics runs at g_earth)."""
        return self.scene.target_gravity_mps2

    def _setup(self) -> None:
        """The rig, the twin and the trial records (LunarPronkEnv's hook: the simulator exists, the
        first reset has not run). Each trial's speed and h_cmd are its worlds' commands at every
        reset (the base env's fixed commands, as evaluation sets them)."""
        n, dev = self.num_envs, self.device
        self.trials = self._trials_host.to(dev)
        self.fixed_vx_cmd, self.fixed_h_cmd = self.trials.speed, self.trials.h_cmd
        self.rig = MatrixRig(self.scene, self.sim)
        self.twin = DigitalTwin(self.mcfg, self._virtual, n, dev)
        self.g_earth = float(self.mcfg.suspension.earth_gravity_mps2)
        p = self.mcfg.platform
        self.deck_half = (0.5 * p.deck_length_m, 0.5 * p.deck_width_m)
        z = lambda *s, dtype=torch.float32: torch.zeros(*s, device=dev, dtype=dtype)  # noqa: E731
        self.trial_over = z(n, dtype=torch.bool)
        self.trial_survival_s = z(n)
        self.trial_reason = z(n, dtype=torch.long)
        self.trial_jumps = z(n)
        self.trial_landing_successes = z(n)
        # cable statistics over the running part of each trial (lift f = 2 T, N)
        self.cable_settle_steps = int(round(0.5 / self.dt))  # skip the first 0.5 s (spawn drop)
        self.cable_n = z(n)
        self.cable_sum = z(n)
        self.cable_sumsq = z(n)
        self.cable_min = torch.full((n,), float("inf"), device=dev)
        self.cable_max = torch.full((n,), float("-inf"), device=dev)
        self.cable_slack_steps = z(n)
        self.belt_speed_sum = z(n)
        self.avatar_distance = z(n)
        self.off_deck = z(n, dtype=torch.bool)
        self.deck_xy = z(n, 2)

    # ------------------------------------------------------------------ state
    def _update_state(self) -> None:
        super()._update_state()
        # heights relative to the belt plane (the platform tilts about a pivot on it)
        com_p = self.rig.to_platform(self.com_w)
        self.com_height = com_p[:, 2]
        feet = self.sim.geom_xpos[:, self.foot_geoms]  # (n, 4, 3)
        q = self.rig.platform_quat().unsqueeze(1).expand(-1, 4, -1)
        self.foot_heights = quat_rotate_inverse(q, feet)[..., 2] - self.foot_radius
        self.deck_xy = com_p[:, :2]

    # ------------------------------------------------------------------ reset
    def _reset_scene(self, mask: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor) -> None:
        """The testbed's part of a reset (LunarPronkEnv's hook, before its one reset of the
        worlds): the lab's gravity in every world (the base env writes -gravity_mps2, which here is
        what the critic would be told), platform level (it slews to the twin's first command), belt
        at the trial speed, counterweight with the cable just taut for the spawn pose, the avatar at
        its start."""
        tr = self.trials
        self.sim.gravity[:, 2] = -self.g_earth
        self.gravity_mps2 = torch.where(mask, torch.full_like(self.gravity_mps2, self.scene.effective_gravity_mps2),
                                        self.gravity_mps2)  # what the critic would be told
        zero = torch.zeros(self.num_envs, device=self.device)
        self.rig.set_tilt(zero, zero, mask)
        self.twin.reset(mask, tr.start_xy, tr.yaw, tr.scene, tr.speed)
        self.rig.belt_speed = torch.where(mask, tr.speed, self.rig.belt_speed)
        self.rig.fill_reset(qpos, qvel, self.rig.belt_speed)

    # ------------------------------------------------------------------ step hooks
    # LunarPronkEnv.step runs the step; the testbed differs in what acts on the worlds (the
    # twin drives platform and belt, no synthetic disturbances), in the avatar's motion, in
    # one more way to fail (off the deck), in paying no reward and in keeping trial records.
    def _before_physics(self) -> None:
        """The twin's commands from the avatar's current state: platform tilt and belt speed."""
        phi, theta = self.twin.tilt_target()
        self.rig.slew_tilt(phi, theta, self.dt)
        self.rig.belt_speed = self.twin.belt_command(self.deck_xy[:, 0])
        self.rig.apply_belt()

    def _after_physics(self) -> None:
        super()._after_physics()  # step counters (what _episode_end's seconds count) and state
        # the avatar moves by the robot's motion over the belt
        v_rel = self.rig.to_platform(self.base_lin_vel_w - self.rig.belt_surface_velocity())
        self.twin.advance(v_rel, self.rig.tilt, self.dt)

    def _termination_causes(self, bad: torch.Tensor) -> dict[str, torch.Tensor]:
        hx, hy = self.deck_half
        off = (self.deck_xy[:, 0].abs() > hx) | (self.deck_xy[:, 1].abs() > hy)
        return {**super()._termination_causes(bad), "off_deck": off}

    def _reward(self, phase, jump_ended: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """The testbed pays no reward (no terms)."""
        self.reward_terms = {}
        return torch.zeros(self.num_envs, device=self.device)

    def _after_step(self, phase, dones: torch.Tensor, time_out: torch.Tensor, causes: dict[str, torch.Tensor]) -> None:
        super()._after_step(phase, dones, time_out, causes)  # phase edges (synthetic disturbances are off)
        reason = torch.zeros_like(self.trial_reason)
        for cause in _REASON_PRIORITY:  # later wins: the most basic cause
            code = REASONS.index(_REASON_OF_CAUSE[cause])
            reason = torch.where(causes[cause], torch.full_like(reason, code), reason)
        reason = torch.where(time_out, torch.full_like(reason, REASONS.index("time_out")), reason)
        self._trial_bookkeeping(dones, reason)

    def _trial_bookkeeping(self, dones: torch.Tensor, reason: torch.Tensor) -> None:
        running = ~self.trial_over
        f = self.rig.cable_force()
        log = running & (self.episode_length_buf > self.cable_settle_steps)
        lf = log.float()
        self.cable_n = self.cable_n + lf
        self.cable_sum = self.cable_sum + lf * f
        self.cable_sumsq = self.cable_sumsq + lf * f * f
        self.cable_min = torch.where(log, torch.minimum(self.cable_min, f), self.cable_min)
        self.cable_max = torch.where(log, torch.maximum(self.cable_max, f), self.cable_max)
        self.cable_slack_steps = self.cable_slack_steps + lf * (f <= 0.0).float()
        self.belt_speed_sum = self.belt_speed_sum + running.float() * self.rig.belt_speed
        self.avatar_distance = torch.where(running, self.twin.distance, self.avatar_distance)
        ends = running & dones
        t = self.episode_length_buf.float() * self.dt
        self.trial_survival_s = torch.where(ends, t, self.trial_survival_s)
        self.trial_reason = torch.where(ends, reason, self.trial_reason)
        self.trial_jumps = torch.where(running, self.jump_count, self.trial_jumps)
        self.trial_landing_successes = torch.where(running, self.landing_successes, self.trial_landing_successes)
        self.trial_over = self.trial_over | dones

    # ------------------------------------------------------------------ results
    def trial_results(self) -> dict[str, torch.Tensor]:
        """Per-world results on the host (one device read)."""
        steps_run = torch.where(self.trial_over, self.trial_survival_s / self.dt, self.episode_length_buf.float())
        n = self.cable_n.clamp(min=1.0)
        mean = self.cable_sum / n
        std = (self.cable_sumsq / n - mean * mean).clamp(min=0.0).sqrt()
        g = self.g_earth
        out = {
            "survival_s": torch.where(self.trial_over, self.trial_survival_s, self.episode_length_buf.float() * self.dt),
            "reason": torch.where(self.trial_over, self.trial_reason, torch.zeros_like(self.trial_reason)),
            "jumps": self.trial_jumps,
            "landings": self.trial_jumps,  # an alias: a landing is a jump's touchdown
            "landing_success": self.trial_landing_successes / self.trial_jumps.clamp(min=1.0),
            "mean_belt_speed_mps": self.belt_speed_sum / steps_run.clamp(min=1.0),
            "avatar_distance_m": self.avatar_distance,
            "lift_mean_kg": mean / g,
            "lift_std_kg": std / g,
            "lift_min_kg": torch.where(self.cable_n > 0, self.cable_min, torch.zeros_like(mean)) / g,
            "lift_max_kg": torch.where(self.cable_n > 0, self.cable_max, torch.zeros_like(mean)) / g,
            "slack_fraction": self.cable_slack_steps / n,
            "cable_samples": self.cable_n,
        }
        return {k: v.detach().cpu() for k, v in out.items()}
