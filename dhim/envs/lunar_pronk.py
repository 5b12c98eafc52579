"""lunar_pronk: continuous pronking of the A1 under lunar gravity, as an rsl-rl 5.5 VecEnv.

One ``step`` = write joint targets, one graph launch of the physics, then tensor code for
state, jump bookkeeping, the phase-gated reward, terminations, disturbances, masked resets
and observations. Nothing on this path waits for the host: resets and randomization are
masked writes over all worlds, and per-episode statistics are accumulated on the device
(``episode_extras="accumulate"``) or, for plain rsl-rl runners, handed over as tensors
indexed by the done mask (``episode_extras="indexed"``, rsl-rl's logger syncs anyway).
"""

from __future__ import annotations

import functools
import math
import operator
from dataclasses import replace

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from dhim.envs import jumps, rewards
from dhim.envs.config import EnvCfg, derived_heights
from dhim.envs.history import HistoryRing, history_windows, ring_size
from dhim.envs.math_utils import heading, quat_rotate, quat_rotate_inverse, roll_pitch, yaw_quat
from dhim.envs.obs_layout import OBS_DIM, OBS_SLICES, obs_noise, obs_scale  # noqa: F401  (OBS_SLICES re-exported)
from dhim.envs.spawn import spawn_base_height, stance_feet_xy
from dhim.sim.model import HeightField
from dhim.sim.simulator import POOL_OVERFLOWS, ROW_OVERFLOWS, Simulator
from dhim.terrain import TerrainCurriculum, generate_terrain
from dhim.utils.config import ConfigError



class LunarPronkEnv(VecEnv):
    """The task of SPEC §4 over ``cfg.num_envs`` MuJoCo-Warp worlds."""

    def __init__(self, cfg: EnvCfg, device: str | None = None, episode_extras: str = "indexed", spec_hook=None):
        cfg.validate()
        self.cfg = cfg
        self.episode_extras = episode_extras
        self.terrain_map = None
        hf = None
        if cfg.terrain.kind != "plane":
            self.terrain_map = generate_terrain(cfg.terrain, cfg.terrain.seed)
            hf = HeightField(self.terrain_map.heights_m, self.terrain_map.cell_size_m)
        sim_cfg = replace(cfg.sim, randomize_friction=cfg.sim.randomize_friction or cfg.domain_rand.friction_enabled)
        self.sim = Simulator(sim_cfg, cfg.num_envs, hf, device, spec_hook=spec_hook)  # spec_hook: e.g. dhim.matrix
        self.device = self.sim.device
        self.num_envs = cfg.num_envs
        self.num_actions = 12
        self.dt = self.sim.dt
        self.max_episode_length = int(math.ceil(cfg.episode_length_s / self.dt))
        self.gen = torch.Generator(device=self.device)
        self.gen.manual_seed(int(cfg.seed))
        n, dev = self.num_envs, self.device

        self.curriculum = None
        if self.terrain_map is not None:
            self.curriculum = TerrainCurriculum(
                cfg.terrain.curriculum, n, self.terrain_map, dev, generator=self.gen,
                enabled=cfg.terrain.kind == "curriculum",
            )

        # constants
        self.default_q = torch.tensor(cfg.default_joint_pos, device=dev)
        #: the task's physical constants, each from its one source: g of v_thr and of the critic's
        #: gravity scale (task.sim.gravity_mps2, the Moon's); the standing CoM height of the spawn
        #: and the critic's height scan (the MJCF's stance keyframe, to the cm: derived_heights)
        self.g_nominal_mps2 = self._nominal_gravity_mps2()
        self.stance_com_m = derived_heights(cfg.sim.robot_xml)[0]
        #: the reward's h_stance (v_thr) and the task's h_thr (gate G, jumps, landings): derived
        #: from the MJCF like stance_com_m unless reward.h_stance_m / reward.h_thr_m override them
        self.h_stance_m, self.h_thr_m = cfg.task_heights()
        #: the reward's terms (dhim.envs.rewards.TERMS) that reward.scales lists: summed, logged
        self.reward_names = cfg.reward.term_names()
        if not self.reward_names:
            raise ConfigError("reward.scales lists no reward term: the reward would be 0 (RewardCfg.scales)")
        self._weighted_terms = [(k, rewards.TERMS[k], float(cfg.reward.scales[k])) for k in self.reward_names]
        s = self.sim
        self.foot_geoms = torch.tensor(s.foot_geoms, device=dev)
        bad_geoms = [g for c in cfg.termination.contact_classes for g in s.geoms_by_class[c] if g in s.colliding_geoms]
        self._bad_lut = s.contact_lookup(bad_geoms)
        self._foot_lut = s.contact_lookup(s.foot_geoms)
        self.foot_radius = float(s.mjm.geom_size[s.foot_geoms[0], 0])
        # the feet's offsets from the base in the stance keyframe (yaw 0, z ignored): spawn clearance
        self._stance_feet_b = (s.geom_xpos[0, self.foot_geoms] - s.qpos[0, :3]).clone()
        self._stance_feet_b[:, 2] = 0.0
        self._noise_drop_m = self._joint_noise_foot_drop()
        k = cfg.obs.scan_points
        ax = (torch.arange(k, device=dev, dtype=torch.float32) - (k - 1) / 2) * cfg.obs.scan_spacing_m
        gx, gy = torch.meshgrid(ax, ax, indexing="ij")
        self.scan_offsets = torch.stack([gx.ravel(), gy.ravel(), torch.zeros_like(gx.ravel())], -1)  # (P, 3)
        self._noise_vec = self._make_noise_vec()
        self._down = torch.tensor([0.0, 0.0, -1.0], device=dev).expand(self.num_envs, 3)
        self._vx_choices = torch.tensor(cfg.commands.vx_choices_mps or [0.0], device=dev)
        self.obs_scale_vec = self._make_obs_scale()

        # per-env state
        z = lambda *shape, dtype=torch.float32: torch.zeros(*shape, device=dev, dtype=dtype)  # noqa: E731
        self.episode_length_buf = z(n, dtype=torch.long)
        #: steps since the last reset; unlike episode_length_buf, which rsl-rl may start at a
        #: random value to spread the time-outs, this is what survival and the curriculum use
        self.alive_steps = z(n, dtype=torch.long)
        self.actions = z(n, 12)
        self.last_actions = z(n, 12)
        self.vx_cmd = z(n)
        self.h_cmd = z(n)
        self.gravity_mps2 = torch.full((n,), cfg.sim.gravity_mps2, device=dev)
        self.friction = torch.full((n,), float(s.mjm.geom_friction[s.foot_geoms[0], 0]), device=dev)
        self.disturb_force = z(n, 3)  # world frame [N]
        self.disturb_steps = z(n, dtype=torch.long)
        self.prev_w_takeoff = z(n)
        self.prev_w_land = z(n)
        # jump bookkeeping (dhim/envs/jumps.py: a jump is a real flight of the policy's)
        #: the flight state: airborne steps, apex, whether it rose above h_thr, whether it is the
        #: drop after an air spawn (spawn.air_fraction: not the policy's, neither counted nor paid)
        self.jump_state = jumps.JumpState(z(n, dtype=torch.long), z(n), z(n, dtype=torch.bool), z(n, dtype=torch.bool))
        self.last_jump_ended = z(n, dtype=torch.bool)  #: a jump landed at the last step
        #: jumps landed this episode, which is the landing count too: a landing is a jump's
        #: touchdown (last_episode has it under both names, "jumps" and "landings")
        self.jump_count = z(n)
        self.apex_err_sum = z(n)
        self.landing_successes = z(n)
        #: landings this episode beyond the tolerance by the nose up (pitch < -tol), the nose down (pitch > tol),
        #: and rolled (|roll| > tol): the failed landings by their cause (one may count in two)
        self.landings_nose_up = z(n)
        self.landings_nose_down = z(n)
        self.landings_rolled = z(n)
        self.touchdown_roll = z(n)
        self.touchdown_pitch = z(n)
        self.episode_sums = {k: z(n) for k in self.reward_names}
        #: the frame ring of H_s and H_l (dhim/envs/history.py, the rule the C-MuJoCo runtime uses too)
        windows = history_windows(cfg.obs)
        self.history = HistoryRing(z(n, ring_size(windows), OBS_DIM), windows, torch)
        # logging accumulators (device)
        self._acc: dict[str, torch.Tensor] = {}
        #: worlds reset for NaN/explosion and for a buffer overflow (of which: past njmax, pool full)
        self.bad_world_counts = {k: z((), dtype=torch.long) for k in ("nonfinite", "overflow", "overflow_rows", "overflow_pool")}

        self.extras: dict = {}
        #: evaluation: per-env commands that replace the sampled ones at every reset (or None)
        self.fixed_vx_cmd: torch.Tensor | None = None
        self.fixed_h_cmd: torch.Tensor | None = None
        #: per-env statistics of the episodes that ended at the last step (full (N,) tensors)
        self.last_episode: dict[str, torch.Tensor] = {}
        self._setup()
        self._update_state()
        self.reset()

    # ------------------------------------------------------------------ setup hooks
    def _setup(self) -> None:
        """Hook: what a scene on top of this task adds (dhim.matrix's MatrixEnv: its rig and digital
        twin), built once the simulator and the per-env state exist, before the first state update
        and reset (here: nothing)."""

    def _reset_scene(self, mask: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor) -> None:
        """Hook: the rest of the reset worlds' state, written in place into the spawn's ``qpos`` /
        ``qvel`` (full (N, nq) / (N, nv); rows where ``mask`` is True are used) before the one
        reset of the simulator (here: nothing; MatrixEnv: platform, belt and counterweight)."""

    # ------------------------------------------------------------------ helpers
    def _nominal_gravity_mps2(self) -> float:
        """The task's nominal gravity: the worlds' gravity without DR (task.sim.gravity_mps2)."""
        return float(self.cfg.sim.gravity_mps2)

    def _rand(self, lo: float, hi: float, *shape: int) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(*shape, device=self.device, generator=self.gen)

    def _joint_noise_foot_drop(self) -> float:
        """How far below the nominal stance the spawn's joint noise can put a foot [m]
        (dhim.sim.model.joint_noise_foot_drop, the rule the C-MuJoCo runtime uses too)."""
        from dhim.sim.model import joint_noise_foot_drop

        q0 = self.sim.stance_qpos.astype("float64").copy()
        q0[7:19] = self.cfg.default_joint_pos
        return joint_noise_foot_drop(self.sim.mjm, q0, [int(g) for g in self.sim.foot_geoms],
                                     self.cfg.spawn.joint_noise_rad)

    def _make_obs_scale(self) -> torch.Tensor:
        """Per-element scale of o_t (dhim.envs.obs_layout)."""
        return torch.tensor(obs_scale(self.cfg.obs), dtype=torch.float32, device=self.device)

    def _make_noise_vec(self) -> torch.Tensor:
        """Per-element noise half-width of o_t (dhim.envs.obs_layout) times ``noise.level``."""
        v = torch.tensor(obs_noise(self.cfg.obs), dtype=torch.float32, device=self.device)
        if self.cfg.obs.noise.enabled:
            v *= self.cfg.obs.noise.level
        return v

    # ------------------------------------------------------------------ state
    def _update_state(self) -> None:
        s = self.sim
        q = s.qpos
        self.base_pos = q[:, 0:3]
        self.base_quat = q[:, 3:7]
        self.base_lin_vel_w = s.qvel[:, 0:3]
        self.base_lin_vel_b = quat_rotate_inverse(self.base_quat, self.base_lin_vel_w)
        self.base_ang_vel_b = s.qvel[:, 3:6]  # free joint: angular velocity in the body frame
        self.projected_gravity = quat_rotate_inverse(self.base_quat, self._down)
        self.joint_pos = q[:, 7:19]
        self.joint_vel = s.qvel[:, 6:18]
        self.com_w = s.subtree_com[:, s.trunk_body]
        self.com_height = self.com_w[:, 2] - s.heights.height_at(self.com_w[:, :2])  #: h [m]
        self.v_z = self.base_lin_vel_w[:, 2]
        feet = s.geom_xpos[:, self.foot_geoms]  # (N, 4, 3)
        self.foot_heights = feet[..., 2] - self.foot_radius - s.heights.height_at(feet[..., :2])
        self.foot_contact = s.in_contact(self._foot_lut)
        self.roll, self.pitch = roll_pitch(self.base_quat, torch)

    # ------------------------------------------------------------------ VecEnv
    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor):
        """One policy step. The hooks a scene on top of this task overrides (dhim.matrix's
        MatrixEnv): _before_physics, _after_physics, _termination_causes, _reward, _after_step;
        and at setup and reset: _setup, _reset_scene."""
        self.sim.step(self._apply_actions(actions))
        self._after_physics()
        bad = self._count_bad_worlds()
        jump_ended = self._update_jumps()
        phase = self.phase()  # once per step, handed to the reward and the disturbance trigger
        causes = self._termination_causes(bad)
        terminated = functools.reduce(operator.or_, causes.values())
        time_out = (self.episode_length_buf >= self.max_episode_length) & ~terminated
        dones = terminated | time_out
        rew = self._reward(phase, jump_ended, terminated)
        rew = torch.where(bad, torch.zeros_like(rew), torch.nan_to_num(rew, 0.0, 0.0, 0.0))
        self._sum_terms(bad)
        self._after_step(phase, dones, time_out, causes)

        self.extras = {"time_outs": time_out}
        self._episode_end(dones, time_out)
        self._reset(dones)
        self._compute_obs(reset_mask=dones)
        return self._obs, rew, dones, self.extras

    # ------------------------------------------------------------------ step phases and hooks
    def _apply_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """Clip and keep the action, apply what else acts during this step; the joint targets."""
        cfg = self.cfg
        a = actions.clamp(-cfg.clip_actions, cfg.clip_actions)
        self.last_actions = self.actions
        self.actions = a
        self._before_physics()
        return self.default_q + cfg.action_scale * a

    def _before_physics(self) -> None:
        """Hook: what acts on the worlds during the physics step besides the joint targets
        (here: the phase-triggered disturbance pulse)."""
        self._apply_disturbance()

    def _after_physics(self) -> None:
        """Hook: step counters and the state tensors after the physics step."""
        self.episode_length_buf = self.episode_length_buf + 1
        self.alive_steps = self.alive_steps + 1
        self._update_state()

    def _count_bad_worlds(self) -> torch.Tensor:
        """(N,) bool: worlds that are non-finite, exploded or overflowed a contact buffer, added
        to ``bad_world_counts`` (logged under Sim/ by pop_episode_stats)."""
        nonfinite, overflow = self.sim.bad_worlds(self.cfg.termination.max_speed_mps)
        flags = self.sim.overflow
        c = self.bad_world_counts
        self.bad_world_counts = {"nonfinite": c["nonfinite"] + nonfinite.sum(), "overflow": c["overflow"] + overflow.sum(),
                                 "overflow_rows": c["overflow_rows"] + ((flags & ROW_OVERFLOWS) != 0).sum(),
                                 "overflow_pool": c["overflow_pool"] + ((flags & POOL_OVERFLOWS) != 0).sum()}
        return nonfinite | overflow

    def _termination_causes(self, bad: torch.Tensor) -> dict[str, torch.Tensor]:
        """Hook: why each world terminates this step, by name ((N,) bool each; a world may
        have several): trunk/thigh contact, tilt beyond the limit, a bad world (_count_bad_worlds)."""
        return {
            "contact": self.sim.in_contact(self._bad_lut).any(-1),
            "tilt": self.projected_gravity[:, 2] > -math.cos(self.cfg.termination.tilt_limit_rad),
            "bad_world": bad,
        }

    def _after_step(self, phase: rewards.Phase, dones: torch.Tensor, time_out: torch.Tensor,
                    causes: dict[str, torch.Tensor]) -> None:
        """Hook: after the reward, before the episode statistics and resets (here: start the
        disturbance pulses of the worlds that entered a phase)."""
        self._trigger_disturbance(phase)

    def reset(self) -> tuple[TensorDict, dict]:
        mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset(mask)
        self._compute_obs(reset_mask=mask)
        return self._obs, self.extras

    # ------------------------------------------------------------------ jumps
    def _update_jumps(self) -> torch.Tensor:
        """The jump rule of dhim/envs/jumps.py on this step's state. Returns ``touchdown`` (N,):
        a jump ends there, where it is counted, its apex scored and its landing judged by roll
        and pitch."""
        self.jump_state, touchdown = jumps.jump_step(self.jump_state, self.com_height, self.foot_contact.any(-1),
                                                 self.h_thr_m, self.cfg.landing.min_air_steps, torch)
        apex = self.jump_state.apex
        self.jump_count = self.jump_count + touchdown.float()
        self.apex_err_sum = self.apex_err_sum + torch.where(touchdown, (apex - self.h_cmd).abs(), torch.zeros_like(apex))
        tol = self.cfg.landing.roll_pitch_tol_rad
        landing_ok = touchdown & (self.roll.abs() <= tol) & (self.pitch.abs() <= tol)
        self.landing_successes = self.landing_successes + landing_ok.float()
        for name, failed in jumps.landing_fails(self.roll, self.pitch, tol).items():
            setattr(self, name, getattr(self, name) + (touchdown & failed).float())
        self.touchdown_roll = torch.where(touchdown, self.roll, self.touchdown_roll)
        self.touchdown_pitch = torch.where(touchdown, self.pitch, self.touchdown_pitch)
        self.last_jump_ended = touchdown  # play.py marks jump cycles with it
        return touchdown

    @property
    def apex_h(self) -> torch.Tensor:
        """(N,) the highest CoM height of the current (or last) flight [m]."""
        return self.jump_state.apex

    @property
    def policy_airborne(self) -> torch.Tensor:
        """(N,) bool: no foot on the ground and not the spawn's drop (what R_apex pays)."""
        return jumps.policy_airborne(self.jump_state)

    # ------------------------------------------------------------------ reward
    def phase(self) -> rewards.Phase:
        """(v_thr, G, I_up, I_down) of the current state."""
        v_thr = rewards.takeoff_velocity_threshold(self.h_cmd, self.h_stance_m, self.g_nominal_mps2, self.cfg.reward.alpha)
        g, up, down = rewards.phase_indicators(self.com_height, self.v_z, self.h_thr_m, v_thr)
        return rewards.Phase(v_thr, g, up, down)

    def _reward(self, phase: rewards.Phase, jump_ended: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """Hook: this step's reward (N,): sum of reward.scales[name] * term, over the terms by
        name (dhim.envs.rewards.TERMS); each weighted term is also in ``reward_terms``."""
        if self.cfg.reward.gated:
            w_takeoff, w_flight, w_land = phase.weights
        else:
            w_takeoff = w_flight = w_land = torch.ones_like(phase.g)
        ctx = rewards.RewardContext(self, self.cfg.reward, phase, w_takeoff, w_flight, w_land, jump_ended, terminated)
        total = torch.zeros(self.num_envs, device=self.device)
        terms = {}
        for name, fn, scale in self._weighted_terms:
            v = torch.nan_to_num(fn(ctx) * scale, 0.0, 0.0, 0.0)
            terms[name] = v
            total = total + v
        self.reward_terms = terms
        return total

    def _sum_terms(self, bad: torch.Tensor) -> None:
        """Add this step's weighted terms to the episode sums, as the policy was paid: a bad
        world's step earns nothing (its reward is zeroed), so its terms are zeroed here too and
        ``reward_terms`` sums to the reward returned."""
        for name, v in self.reward_terms.items():
            v = torch.where(bad, torch.zeros_like(v), v)
            self.reward_terms[name] = v
            self.episode_sums[name] = self.episode_sums[name] + v

    # ------------------------------------------------------------------ disturbances
    def _trigger_disturbance(self, phase: rewards.Phase) -> None:
        """Start a pulse when a world enters the takeoff or landing phase (rising edge of its
        phase weight), with the configured probability, unless one is running."""
        dc = self.cfg.sim2real.disturbance
        w_takeoff, _, w_land = phase.weights
        entered = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        if dc.on_takeoff:
            entered |= (w_takeoff > 0.5) & (self.prev_w_takeoff < 0.5)
        if dc.on_landing:
            entered |= (w_land > 0.5) & (self.prev_w_land < 0.5)
        self.prev_w_takeoff, self.prev_w_land = w_takeoff, w_land
        self.entered_phase = entered
        if not dc.enabled:
            return
        start = entered & (self.disturb_steps <= 0) & (torch.rand(self.num_envs, device=self.device, generator=self.gen) < dc.probability)
        f = self._rand(*dc.force_range_n, self.num_envs)
        steps = (self._rand(*dc.duration_range_s, self.num_envs) / self.dt).round().long().clamp(min=1)
        self.disturb_steps = torch.where(start, steps, self.disturb_steps)
        fz = torch.where(start, -f, self.disturb_force[:, 2])
        self.disturb_force = torch.stack([torch.zeros_like(fz), torch.zeros_like(fz), fz], -1)

    def _apply_disturbance(self) -> None:
        active = self.disturb_steps > 0
        force = torch.where(active.unsqueeze(-1), self.disturb_force, torch.zeros_like(self.disturb_force))
        self.disturb_force = force
        self.sim.xfrc_applied[:, self.sim.trunk_body, 0:3] = force
        self.disturb_steps = (self.disturb_steps - 1).clamp(min=0)
        self.disturb_active = active

    # ------------------------------------------------------------------ resets
    def _episode_end(self, dones: torch.Tensor, time_out: torch.Tensor) -> None:
        """Per-episode statistics of the envs that are done now, and the curriculum update."""
        ep_s = self.alive_steps.float() * self.dt
        # a time-out survived: with rsl-rl's random initial episode lengths the first episodes
        # of a run are cut short, which must neither read as a fall nor demote a terrain level
        surv_s = torch.where(time_out, torch.full_like(ep_s, self.cfg.episode_length_s), ep_s)
        landing_rate = self.landing_successes / self.jump_count.clamp(min=1.0)  # landings = jumps
        apex_err = self.apex_err_sum / self.jump_count.clamp(min=1.0)
        stats = {f"rew_{k}": v / ep_s.clamp(min=self.dt) for k, v in self.episode_sums.items()}
        stats.update({
            "survival_s": surv_s, "episode_s": ep_s, "time_out": time_out.float(), "jumps": self.jump_count,
            "landing_success": landing_rate, "peak_height_error_m": apex_err,
            "jumped": (self.jump_count > 0).float(),  # the share of episodes with a landed jump
        })
        valid = {"landing_success": self.jump_count > 0, "peak_height_error_m": self.jump_count > 0}
        # "landings": an alias of "jumps" (every jump ends in the touchdown that is its landing)
        self.last_episode = dict(stats, done=dones, landings=self.jump_count, landing_successes=self.landing_successes,
                                 apex_err_sum=self.apex_err_sum, **{k: getattr(self, k) for k in jumps.LANDING_FAILS})
        if self.curriculum is not None:
            stats["terrain_level"] = self.curriculum.levels.float()
            ls = torch.where(self.jump_count > 0, landing_rate, torch.full_like(landing_rate, float("nan")))
            self.curriculum.update(dones, surv_s, self.cfg.episode_length_s, ls, self.jump_count)
        if self.episode_extras == "accumulate":
            for k, v in stats.items():
                m = dones & valid.get(k, dones)
                add = torch.stack([torch.where(m, v, torch.zeros_like(v)).sum(), m.float().sum()])
                self._acc[k] = self._acc[k] + add if k in self._acc else add
        else:
            self.extras["episode"] = {k: v[dones & valid.get(k, dones)] for k, v in stats.items()}

    def pop_episode_stats(self) -> dict[str, float]:
        """Means over the episodes finished since the last call (``accumulate`` mode); one
        device read. Also the bad-world counters and the curriculum level distribution."""
        out = {}
        if self._acc:
            keys = list(self._acc)
            vals = torch.stack([self._acc[k] for k in keys]).cpu()
            for k, (s, c) in zip(keys, vals.tolist()):
                if c > 0:
                    out[k] = s / c
            self._acc = {}  # fresh tensors: the old ones may be inference tensors
        counts = torch.stack(list(self.bad_world_counts.values())).cpu().tolist()
        for k, v in zip(self.bad_world_counts, counts):
            out[f"reset_{k}_worlds"] = float(v)
        self.bad_world_counts = {k: torch.zeros((), dtype=torch.long, device=self.device) for k in self.bad_world_counts}
        return out

    def _reset(self, mask: torch.Tensor) -> None:
        cfg, n, dev = self.cfg, self.num_envs, self.device
        m1 = mask.unsqueeze(-1)
        # commands
        cc = cfg.commands
        if cc.vx_choices_mps:
            idx = torch.randint(len(cc.vx_choices_mps), (n,), device=dev, generator=self.gen)
            vx = self._vx_choices[idx]
        else:
            vx = self._rand(*cc.vx_range_mps, n)
        h = self._rand(*cc.h_cmd_range_m, n)
        if self.fixed_vx_cmd is not None:
            vx = self.fixed_vx_cmd
        if self.fixed_h_cmd is not None:
            h = self.fixed_h_cmd
        self.vx_cmd = torch.where(mask, vx, self.vx_cmd)
        self.h_cmd = torch.where(mask, h, self.h_cmd)
        # gravity
        gc = cfg.sim2real.gravity
        g = self._rand(*gc.range_mps2, n) if gc.enabled else torch.full((n,), cfg.sim.gravity_mps2, device=dev)
        self.gravity_mps2 = torch.where(mask, g, self.gravity_mps2)
        self.sim.gravity[:, 2] = -self.gravity_mps2
        # friction of the feet
        if self.cfg.domain_rand.friction_enabled:
            mu = self._rand(*cfg.domain_rand.friction_range, n)
            self.friction = torch.where(mask, mu, self.friction)
            fr = self.sim.geom_friction
            fr[:, self.foot_geoms, 0] = self.friction.unsqueeze(-1)
        # spawn pose (dhim/envs/spawn.py): above the highest ground under the CoM and the feet,
        # no foot inside the terrain whatever the joint noise does to the pose; some in the air
        sc = cfg.spawn
        origin = self.curriculum.env_origins() if self.curriculum is not None else torch.zeros(n, 3, device=dev)
        xy = origin[:, :2] + self._rand(-sc.xy_noise_m, sc.xy_noise_m, n, 2)
        yaw = self._rand(-math.pi, math.pi, n) if sc.random_yaw else torch.zeros(n, device=dev)
        q_yaw = yaw_quat(yaw)
        feet_xy = stance_feet_xy(xy, yaw, self._stance_feet_b[:, :2], torch)  # (n, 4, 2)
        air = self._rand(0.0, 1.0, n) < sc.air_fraction
        z = spawn_base_height(self.sim.heights.height_at(xy), self.sim.heights.height_at(feet_xy),
                              self.sim.stance_qpos_t[2], sc.height_offset_m, self._noise_drop_m, torch,
                              air=air, h_cmd=self.h_cmd, stance_com_m=self.stance_com_m)
        qpos = self.sim.stance_qpos_t.expand(n, -1).clone()
        qpos[:, 0:2] = xy
        qpos[:, 2] = z
        qpos[:, 3:7] = q_yaw
        qpos[:, 7:19] = self.default_q + self._rand(-sc.joint_noise_rad, sc.joint_noise_rad, n, 12)
        qvel = torch.zeros_like(self.sim.qvel)
        vx_air = torch.where(air, self.vx_cmd, torch.zeros_like(self.vx_cmd))  # at the apex: forward speed only
        qvel[:, 0:3] = quat_rotate(q_yaw, torch.stack([vx_air, torch.zeros_like(vx_air), torch.zeros_like(vx_air)], -1))
        self._reset_scene(mask, qpos, qvel)
        self.sim.reset_worlds(mask, qpos, qvel, ctrl=qpos[:, 7:19])
        # bookkeeping
        zero = torch.zeros(n, device=dev)
        self.episode_length_buf = torch.where(mask, torch.zeros_like(self.episode_length_buf), self.episode_length_buf)
        self.alive_steps = torch.where(mask, torch.zeros_like(self.alive_steps), self.alive_steps)
        self.actions = torch.where(m1, torch.zeros_like(self.actions), self.actions)
        self.last_actions = torch.where(m1, torch.zeros_like(self.last_actions), self.last_actions)
        self.disturb_steps = torch.where(mask, torch.zeros_like(self.disturb_steps), self.disturb_steps)
        self.disturb_force = torch.where(m1, torch.zeros_like(self.disturb_force), self.disturb_force)
        for name in ("jump_count", "apex_err_sum", "landing_successes", *jumps.LANDING_FAILS,
                     "prev_w_takeoff", "prev_w_land", "touchdown_roll", "touchdown_pitch"):
            setattr(self, name, torch.where(mask, zero, getattr(self, name)))
        js = self.jump_state
        self.jump_state = jumps.JumpState(torch.where(mask, torch.zeros_like(js.air_steps), js.air_steps),
                                      torch.where(mask, zero, js.apex), js.high & ~mask, torch.where(mask, air, js.spawn))
        for k in self.episode_sums:
            self.episode_sums[k] = torch.where(mask, zero, self.episode_sums[k])
        self._update_state()

    # ------------------------------------------------------------------ observations
    def _proprio(self) -> torch.Tensor:
        """Clean o_t (45), scaled."""
        cmd = torch.stack([self.vx_cmd, torch.zeros_like(self.vx_cmd), self.h_cmd], -1)
        o = torch.cat([cmd, self.base_ang_vel_b, self.projected_gravity, self.joint_pos - self.default_q,
                       self.joint_vel, self.actions], -1)
        return o * self.obs_scale_vec

    def _compute_obs(self, reset_mask: torch.Tensor) -> None:
        oc = self.cfg.obs
        clean = self._proprio()
        noise = (2.0 * torch.rand(clean.shape, device=self.device, generator=self.gen) - 1.0) * self._noise_vec
        o = (clean + noise).clamp(-oc.clip, oc.clip)
        # a reset env's ring holds only its first frame
        self.history.push(o, reset=reset_mask)
        short, long = self.history.window("short"), self.history.window("long")

        # privileged critic input
        yaw_q = yaw_quat(heading(self.base_quat))
        pts = self.com_w.unsqueeze(1) + quat_rotate(yaw_q.unsqueeze(1).expand(-1, self.scan_offsets.shape[0], -1),
                                                    self.scan_offsets.unsqueeze(0).expand(self.num_envs, -1, -1))
        scan = (self.com_w[:, 2:3] - self.sim.heights.height_at(pts[..., :2]) - self.stance_com_m).clamp(-1.0, 1.0)
        critic = torch.cat([
            clean,
            self.base_lin_vel_b * oc.lin_vel_scale,
            self.com_height.unsqueeze(-1),
            (self.gravity_mps2 / self.g_nominal_mps2).unsqueeze(-1),
            self.disturb_force * 0.1,
            self.friction.unsqueeze(-1),
            self.foot_contact.float(),
            self.foot_heights.clamp(-1.0, 1.0),
            scan,
        ], -1)
        target = torch.cat([self.base_lin_vel_b, self.com_height.unsqueeze(-1)], -1)
        self._obs = TensorDict(
            {"policy": o, "critic": torch.nan_to_num(critic), "short_hist": short, "long_hist": long,
             "est_target": torch.nan_to_num(target)},
            batch_size=[self.num_envs], device=self.device,
        )

    # ------------------------------------------------------------------ misc
    def close(self) -> None:
        pass
