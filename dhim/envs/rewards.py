"""The Phase-Adaptive Gated Reward (paper Sec. II-C): small pure tensor functions, and the
reward's terms by name.

Every function takes tensors of shape (N,) (or (N, k)) and returns (N,). Symbols follow the
paper: h = CoM height above the terrain [m], v_z = vertical CoM velocity [m/s] (world frame),
h_thr = near-ground threshold, v_thr = alpha * sqrt(2 g_moon (h_cmd - h_stance)).

``TERMS`` (end of this file) names the terms of R: each is a function of the step's
``RewardContext`` returning the term unweighted; the env multiplies it by its outer weight
``reward.scales[name]`` and sums. Adding a term: one ``@term("name")`` function here and one
``"name": weight`` entry in the default of ``RewardCfg.scales`` (dhim/envs/config.py; reward=phase
is those defaults, reward=paper names its own terms) (+ its test).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import torch


def takeoff_velocity_threshold(h_cmd: torch.Tensor, h_stance: float, g_moon: float, alpha: float) -> torch.Tensor:
    """v_thr = alpha * sqrt(2 g_moon (h_cmd - h_stance)), clamped at 0 under the root."""
    return alpha * torch.sqrt(2.0 * g_moon * (h_cmd - h_stance).clamp(min=0.0))


def phase_indicators(h: torch.Tensor, v_z: torch.Tensor, h_thr: float, v_thr: torch.Tensor):
    """(G, I_up, I_down) as float tensors: G = 1[h <= h_thr], I_up = 1[v_z > v_thr],
    I_down = 1[v_z < -v_thr]."""
    g = (h <= h_thr).float()
    up = (v_z > v_thr).float()
    down = (v_z < -v_thr).float()
    return g, up, down


def phase_weights(g: torch.Tensor, up: torch.Tensor, down: torch.Tensor):
    """(w_takeoff, w_flight, w_land) = (G I_up, 1 - G, G I_down)."""
    return g * up, 1.0 - g, g * down


class Phase(NamedTuple):
    """One step's phase: v_thr and the indicators (G, I_up, I_down), float tensors (N,)."""

    v_thr: torch.Tensor
    g: torch.Tensor
    up: torch.Tensor
    down: torch.Tensor

    @property
    def weights(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The gated stage weights (w_takeoff, w_flight, w_land) = (G I_up, 1 - G, G I_down)."""
        return phase_weights(self.g, self.up, self.down)


def velocity_tracking(v_x: torch.Tensor, v_x_cmd: torch.Tensor, k_v: float) -> torch.Tensor:
    """exp(-k_v (v_x - v_x_cmd)^2)."""
    return torch.exp(-k_v * (v_x - v_x_cmd).square())


def regularization(torques: torch.Tensor, action: torch.Tensor, last_action: torch.Tensor, joint_vel: torch.Tensor,
                   c_torque: float, c_action_rate: float, c_joint_vel: float) -> torch.Tensor:
    """R_reg = c_torque sum tau^2 + c_action_rate sum (a_t - a_{t-1})^2 + c_joint_vel sum qdot^2 (>= 0)."""
    return (
        c_torque * torques.square().sum(-1)
        + c_action_rate * (action - last_action).square().sum(-1)
        + c_joint_vel * joint_vel.square().sum(-1)
    )


def peak_bonus(apex_h: torch.Tensor, h_cmd: torch.Tensor, delta_h: float, jump_ended: torch.Tensor) -> torch.Tensor:
    """R_peak = 1[|max h over the jump - h_cmd| <= delta_h], paid only at the step a jump ends
    (its touchdown, dhim/envs/jumps.py)."""
    hit = ((apex_h - h_cmd).abs() <= delta_h).float()
    return hit * jump_ended.float()


def predicted_apex(h: torch.Tensor, v_z: torch.Tensor, in_flight: torch.Tensor, apex_so_far: torch.Tensor,
                   g: torch.Tensor) -> torch.Tensor:
    """The apex height of the current flight, known from the first airborne step: the ballistic
    apex h + max(v_z, 0)^2 / (2 g) (g: this world's gravity), and on the way down the highest h
    seen in this flight (``apex_so_far``). Not in flight: the ballistic apex of the current state."""
    ballistic = h + v_z.clamp(min=0.0).square() / (2.0 * g)
    return torch.where(in_flight, torch.maximum(apex_so_far, ballistic), ballistic)


def apex_tracking(apex: torch.Tensor, h_cmd: torch.Tensor, sigma: float) -> torch.Tensor:
    """exp(-((apex - h_cmd) / sigma)^2): the dense companion of the one-time R_peak indicator."""
    return torch.exp(-((apex - h_cmd) / sigma).square())


def takeoff_reward(v_z: torch.Tensor, v_thr: torch.Tensor, k_z: float) -> torch.Tensor:
    """R_takeoff = exp(-k_z (v_z - v_thr)^2)."""
    return torch.exp(-k_z * (v_z - v_thr).square())


def flight_reward(roll: torch.Tensor, pitch: torch.Tensor, w_f: float) -> torch.Tensor:
    """R_flight = -w_f (roll^2 + pitch^2)."""
    return -w_f * (roll.square() + pitch.square())


def landing_reward(v_z: torch.Tensor, foot_heights: torch.Tensor, w_h: float) -> torch.Tensor:
    """R_land = -v_z^2 - w_h max_i h_foot,i (foot heights above the terrain, (N, 4))."""
    return -v_z.square() - w_h * foot_heights.amax(-1)


# ====================================================================== the terms by name
class RewardContext(NamedTuple):
    """What a reward term reads at one step."""

    env: Any  #: the LunarPronkEnv after this step's physics and jump bookkeeping (its state tensors)
    cfg: Any  #: the RewardCfg: the paper's coefficients (k_v, c_*, delta_h_m, apex_sigma_m, k_z, w_f, w_h)
    phase: Phase  #: this step's v_thr, G, I_up, I_down
    w_takeoff: torch.Tensor  #: the stage gates G I_up, 1 - G, G I_down (all 1 when reward.gated is false)
    w_flight: torch.Tensor
    w_land: torch.Tensor
    jump_ended: torch.Tensor  #: (N,) bool: a jump landed at this step (R_peak is paid; dhim/envs/jumps.py)
    terminated: torch.Tensor  #: (N,) bool: a failure ends the episode at this step (not a time-out)


#: name -> fn(RewardContext) -> (N,): the reward's terms, each as it enters R (a penalty is
#: negative) before its outer weight ``reward.scales[name]``. The env computes, weights, sums
#: and logs (``Episode/rew_<name>``) the terms that ``reward.scales`` lists, in this order.
TERMS: dict[str, Callable[[RewardContext], torch.Tensor]] = {}


def term(name: str):
    """Decorator: register ``fn(ctx: RewardContext) -> (N,) tensor`` as the reward term ``name``."""

    def register(fn):
        if name in TERMS:
            raise ValueError(f"reward term {name!r} is registered twice")
        TERMS[name] = fn
        return fn

    return register


@term("velocity")
def _velocity(c: RewardContext) -> torch.Tensor:
    """R_global's exp(-k_v (v_x - v_x^cmd)^2); its outer weight is the paper's w_v."""
    return velocity_tracking(c.env.base_lin_vel_b[:, 0], c.env.vx_cmd, c.cfg.k_v)


@term("regularization")
def _regularization(c: RewardContext) -> torch.Tensor:
    """R_global's -R_reg; its outer weight is the paper's w_r."""
    e, rc = c.env, c.cfg
    return -regularization(e.sim.actuator_force, e.actions, e.last_actions, e.joint_vel,
                           rc.c_torque, rc.c_action_rate, rc.c_joint_vel)


@term("peak")
def _peak(c: RewardContext) -> torch.Tensor:
    """R_peak, once per jump."""
    return peak_bonus(c.env.apex_h, c.env.h_cmd, c.cfg.delta_h_m, c.jump_ended)


@term("apex")
def _apex(c: RewardContext) -> torch.Tensor:
    """Ours: w_flight 1[airborne] exp(-((apex - h_cmd) / sigma)^2), the dense companion of R_peak,
    paid only in a real flight: no foot on the ground and not the drop after an air spawn
    (dhim/envs/jumps.py). Gated by w_flight = 1 - G alone, rearing on the hind legs (CoM above
    h_thr, feet down) would be paid as a flight. ``reward.gated=false`` sets w_flight to 1 and
    keeps the airborne condition: it belongs to this term, not to the paper's phase gates."""
    e = c.env
    airborne = e.policy_airborne
    apex = predicted_apex(e.com_height, e.v_z, airborne, e.apex_h, e.gravity_mps2)
    return c.w_flight * airborne.float() * apex_tracking(apex, e.h_cmd, c.cfg.apex_sigma_m)


@term("takeoff")
def _takeoff(c: RewardContext) -> torch.Tensor:
    """w_takeoff R_takeoff."""
    return c.w_takeoff * takeoff_reward(c.env.v_z, c.phase.v_thr, c.cfg.k_z)


@term("flight")
def _flight(c: RewardContext) -> torch.Tensor:
    """w_flight R_flight (with the paper's coefficient w_f inside)."""
    return c.w_flight * flight_reward(c.env.roll, c.env.pitch, c.cfg.w_f)


@term("land")
def _land(c: RewardContext) -> torch.Tensor:
    """w_land R_land (with the paper's coefficient w_h inside)."""
    return c.w_land * landing_reward(c.env.v_z, c.env.foot_heights.clamp(min=0.0), c.cfg.w_h)


@term("termination")
def _termination(c: RewardContext) -> torch.Tensor:
    """1 on a failure (not on a time-out); the paper has none (weight 0)."""
    return c.terminated.float()
