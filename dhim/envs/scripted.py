"""Scripted behaviours of the A1 on ``LunarPronkEnv``: hand-written controllers that read the env's
(privileged) state and return actions in the policy's units.

They live beside the env, below the algorithm, because two layers use them: the reward grid
(``dhim.eval.scripted``: what the reward pays each behaviour, per second) and imitation
(``dhim.algo.imitation``: the pronks are the DAgger teacher of the policy). The behaviours:

- ``stand``: hold the nominal pose (a = 0): the best any ground-bound behaviour can do on
  velocity tracking at v_cmd = 0, with almost no regularization cost;
- ``shuffle``: a trot in place, diagonal leg pairs stepping at 2 Hz (feet never all in the air);
- ``bob``: crouch and extend all legs together at 2 Hz without leaving the ground (farms the
  takeoff/landing gates near the ground, if they pay);
- ``rear``: rearing on the hind legs, a 1.6 s cycle: the front legs load and push the trunk
  up, then tuck while the hind legs extend; the trunk pitches up to 0.4-0.6 rad and the CoM
  rises above h_thr with the hind feet on the ground (the paper's G alone calls that a
  flight); now and then the push throws it off the ground altogether;
- ``pronk``: a feedback-timed pronk: on touchdown crouch, then extend all legs at once, hold the
  nominal pose through the flight (still on the ground 0.2 s after a push-off: crouch and push again); the push-off follows h_cmd: its extension starts from a
  calibrated guess for h_cmd and is corrected after every landing by the apex error;
- ``pronk_fwd``: the same pronk, travelling at v_x^cmd: during the push-off the thighs lean back
  (the feet push backwards, the ground reaction tilts forward) by a lean that starts from a guess
  for v_x^cmd and is corrected after every landing by the error of the mean forward speed since the
  landing before; the trunk's pitch at each touchdown shifts lean between the front and rear legs,
  and in stance a roll damper lengthens the legs of the side that drops (and, with ``roll_gain``,
  the legs of the side that is down shorten by the roll angle). At v_x^cmd <= 0 it is the in-place
  pronk, action for action. Both pronks, with ``flight_level_gain``: coming down, the legs meet the
  ground as under a level trunk (thighs and lengths follow the trunk's pitch and roll).

Actions are joint-target offsets in the policy's units (q* = q_bar + action_scale * a).
"""

from __future__ import annotations

import math

import torch

from dhim.envs.math_utils import heading
# PRONKS (re-exported): the pronking behaviours; the grid's claim is that the better paid of them beats every other one
from dhim.envs.scripted_limits import PRONKS, RAMP_FROM, RETRY_STEPS, bound_error  # noqa: F401

BEHAVIOURS = ("stand", "shuffle", "bob", "rear", "pronk", "pronk_fwd")

# joint offsets [rad] of the scripted poses, per leg (hip, thigh, calf); legs FR, FL, RR, RL
_CROUCH = (0.0, 0.4, -0.5)
_EXTEND = (0.0, -0.2, 0.35)
_TUCK = (0.0, 0.6, -0.9)  # a front leg lifted off the ground (rear)

#: the push-off's strength p for h_cmd (measured on the plane, v_cmd 0): p = 0.6 at h_cmd 0.575 m,
#: + 1 per 0.31 m above it (full crouch, extension scale p: 1.0 -> a ~0.7 m apex) and + 1 per
#: 0.5 m below it (extension 0.6, the crouch p / 0.6 as deep: a weaker extension tips the trunk);
#: each landing then corrects p by PUSH_GAIN per metre of apex error
PUSH_AT_575, APEX_PER_PUSH_ABOVE_M, APEX_PER_PUSH_BELOW_M, PUSH_GAIN = 0.6, 0.31, 0.5, 1.5

#: pronk_fwd's lean: a thigh offset [rad] during the push-off (the feet sweep back), LEAN_PER_MPS per
#: m/s of v_x^cmd to start (measured on the plane: 0.4 rad -> ~0.45 m/s from landing to landing;
#: the trunk stops in each landing's crouch and the push-off accelerates it again), + LEAN_GAIN per
#: m/s of each landing-to-landing mean speed error, within +-LEAN_MAX (from ~0.5 rad on the pitch
#: at takeoff runs away: at v_x^cmd 0.7 it falls); the front thighs lean LEAN_FRONT times the lean,
#: the rear 2 - LEAN_FRONT times (an even lean pitches the trunk nose-up in flight)
LEAN_PER_MPS, LEAN_GAIN, LEAN_MAX, LEAN_FRONT = 0.8, 0.3, 0.6, 1.2
#: pronk_fwd's attitude: each touchdown's pitch [rad] moves PITCH_SHIFT_GAIN rad of lean per rad from
#: the front to the rear thighs (nose-down: less front lean), within +-PITCH_SHIFT_MAX; in stance
#: (crouch and push-off) the legs of the side that rolls down lengthen (along extend - crouch) by
#: ROLL_KD per rad/s of roll rate, the other side's shorten as much (without it the one-foot-first
#: landings of a travelling pronk build up roll over the cycles; a term in the roll angle that
#: lengthens the low side did not help, one that shortens it does at low speed: roll_gain below)
PITCH_SHIFT_GAIN, PITCH_SHIFT_MAX, ROLL_KD = 0.1, 0.3, 0.2
#: the pronks with ``flight_level_gain`` g: coming down (airborne, v_z < 0), the legs meet the ground as if the
#: trunk were level: the thighs turn by -g x pitch (the feet toward the world's vertical under the hips), and the
#: legs lengthen (along extend - crouch) by -g FLIGHT_PITCH_LEN x pitch at the front and as much shorter at the
#: rear, and by -g FLIGHT_ROLL_LEN x roll on the right and shorter on the left: the hips' height differences of a
#: tilted trunk (0.18 m half-length and 0.13 m half-width over the ~0.12 m an extend - crouch changes a leg)
FLIGHT_PITCH_LEN, FLIGHT_ROLL_LEN = 1.5, 1.1
#: the pronks with ``ramp``: the crouch's depth at its k-th step (k = 0 ... crouch_steps - 1) is
#: ramp_from + (1 - ramp_from) (k + 1) / crouch_steps of the full crouch (ramp_from: RAMP_FROM unless given),
#: so that each crouch step's label differs from the one before and the policy, which observes its last
#: action, can tell the step (RAMP_FROM, in scripted_limits: the imitation config's default too)


def push_for_h_cmd(h_cmd: torch.Tensor) -> torch.Tensor:
    """The initial push-off strength p for each world's h_cmd (see PUSH_AT_575)."""
    d = h_cmd - 0.575
    return (PUSH_AT_575 + torch.where(d > 0, d / APEX_PER_PUSH_ABOVE_M, d / APEX_PER_PUSH_BELOW_M)).clamp(0.3, 1.3)


def _pose(offsets: tuple[float, float, float], legs: tuple[int, ...] = (0, 1, 2, 3)) -> torch.Tensor:
    q = torch.zeros(12)
    for leg in legs:
        q[3 * leg: 3 * leg + 3] = torch.tensor(offsets)
    return q


class ScriptedController:
    """Actions (N, 12) for ``behaviour`` in each world: ``behaviours`` is a list of names, one
    per world. ``push`` is the pronks' push-off strength p, the same for every world: extension
    max(p, 0.6), crouch min(1, p / 0.6) (0.6: a ~0.58 m apex, 1.0: ~0.7 m; see PUSH_AT_575);
    None: p from each world's h_cmd, corrected after every landing. pronk_fwd's lean follows each
    world's v_x^cmd (LEAN_PER_MPS), corrected after every landing."""

    def __init__(self, env, behaviours: list[str], push: float | None = None, stand_s: float = 0.5,
                 rear_scale: float = 1.6, adapt: bool = True, push_until_liftoff: bool = False,
                 push_hold_steps: int = 0, h_offset: float = 0.0, roll_gain: float = 0.0, ramp: bool = False,
                 ramp_from: float = RAMP_FROM, h_offset_per_mps: float = 0.0, flight_level_gain: float = 0.0):
        bad = sorted(set(behaviours) - set(BEHAVIOURS))
        if bad:
            raise ValueError(f"unknown behaviour {bad[0]!r} (known: {', '.join(BEHAVIOURS)})")
        if len(behaviours) != env.num_envs:
            raise ValueError(f"{len(behaviours)} behaviours for {env.num_envs} worlds")
        options = dict(push_hold_steps=push_hold_steps, h_offset=h_offset, h_offset_per_mps=h_offset_per_mps,
                       roll_gain=roll_gain, ramp_from=ramp_from, flight_level_gain=flight_level_gain)
        for kw, value in options.items():  # (their bounds: scripted_limits.OPTION_BOUNDS)
            if (msg := bound_error(kw, value)) is not None:
                raise ValueError(msg)
        self.env = env
        #: correct the push-off (apex error), the lean (cycle speed) and its front/rear shift (touchdown
        #: pitch) after every landing; False: each is a function of the commands alone (a teacher whose
        #: action the student can tell from what it observes, without the corrections' hidden state)
        self.adapt = bool(adapt)
        #: the pronks' push-off lasts its extend_steps and then, while a foot is still on the ground, on
        #: until the retry (RETRY_STEPS): the push is ended by the lift-off, not by the clock alone. Its own
        #: pronk lifts off within the extend_steps, so it moves as without; a student that pushed late or
        #: weakly is told to keep pushing rather than to hold the nominal pose on the ground
        self.push_until_liftoff = bool(push_until_liftoff)
        #: the pronks' extension is held this many steps past the push-off's extend_steps, on the ground or
        #: in the air (then the nominal pose): the pose of the legs barely changes a flight, and a student,
        #: which cannot see the lift-off, is not told to drop its push at a moment it cannot tell
        self.push_hold_steps = int(push_hold_steps)
        #: the pronks' push-off is sized (and, adapting, corrected) for an apex of h_cmd + h_offset [m]: a
        #: teacher whose student copies its push short (imitation's teacher_h_offset) labels a harder one
        self.h_offset = float(h_offset)
        #: ... + h_offset_per_mps * |v_x^cmd| [m per m/s]: travelling, the same push flies lower (the teacher
        #: alone, ramp from 0.9: apex - h_cmd +0.04 / -0.01 / -0.07 m at 0.3 / 0.5 / 0.7 m/s, docs/imitation.md)
        self.h_offset_per_mps = float(h_offset_per_mps)
        #: pronk_fwd, travelling, in stance (crouch and push-off): the legs of the side that is down (by
        #: the trunk's roll) shorten by roll_gain per rad of roll (along crouch - extend), the other side's
        #: lengthen as much, on top of the roll damper. 0: the damper alone. Measured on the plane (teacher
        #: alone, v_x^cmd 0.2, 64 worlds x 20 s): 0.39 falls per 20 s at 0 (18 of 25 roll tilts), 0.03 at 0.5,
        #: 0.00 at 1.0 (the low side lengthening instead, at 0.5 per rad: 0.69; docs/imitation.md). It reads the roll, which
        #: the policy observes (projected gravity)
        self.roll_gain = float(roll_gain)
        #: the pronks' labels change at every step of a cycle but the flight's: the crouch deepens from
        #: RAMP_FROM of its depth to all of it, and the held extension (push_hold_steps, once airborne)
        #: shrinks step by step to the nominal pose. The step a label belongs to (the teacher's clock,
        #: steps since the touchdown) is then readable from the last action, which the policy observes;
        #: with constant labels it could tell a crouch's 3rd step from its 9th only by counting
        self.ramp = bool(ramp)
        #: with ramp: the crouch's first step's share of its full depth (RAMP_FROM_RANGE). Nearer 1 the crouch
        #: is deeper on average (the ramping teacher's apex is lower than the constant one's, a shallower
        #: stroke), and the steps' labels are closer together
        self.ramp_from = float(ramp_from)
        #: the pronks, coming down: the legs' compensation of the trunk's pitch and roll (FLIGHT_PITCH_LEN), 0 ...
        #: FLIGHT_LEVEL_GAIN_MAX. Measured (teacher alone, ramp from 0.9, roll_gain 1, perlin_flat levels 0-5,
        #: 64 worlds x 10 s): 0.88 falls per 20 s at 1 against 3.03 at 0, level landings 24 % against 30 %;
        #: on pure_flat 84 % against 97 % (docs/imitation.md). It reads the pitch and
        #: roll (the policy observes them: projected gravity) and the vertical speed (the estimator's v_z)
        self.flight_level_gain = float(flight_level_gain)
        dev = env.device
        self.kind = torch.tensor([BEHAVIOURS.index(b) for b in behaviours], device=dev)
        self.scale = 1.0 / env.cfg.action_scale
        self.crouch = _pose(_CROUCH).to(dev) * self.scale
        #: the push-off pose at scale 1 (front legs; the rear ones rear_scale times as far)
        self.extend_unit = (_pose(_EXTEND, (0, 1)) + _pose(tuple(rear_scale * x for x in _EXTEND), (2, 3))).to(dev) * self.scale
        n = env.num_envs
        self.follow_h_cmd = push is None
        #: push-off strength p per world: extension scale max(p, 0.6), crouch depth min(1, p / 0.6)
        self.push = self._push_guess() if self.follow_h_cmd else torch.full((n,), float(push), device=dev)
        # rear: hind legs extended, front legs push then tuck
        self.rear_load = _pose(_CROUCH, (0, 1)).to(dev) * self.scale
        self.rear_push = _pose(tuple(0.5 * x for x in _EXTEND), (0, 1)).to(dev) * self.scale
        self.rear_tuck = (_pose(_TUCK, (0, 1)) + _pose(_EXTEND, (2, 3))).to(dev) * self.scale
        self.bob_low = 0.5 * self.crouch
        lift = (0.0, 0.3, -0.6)
        self.trot_a = _pose(lift, (0, 3)).to(dev) * self.scale  # FR + RL swing
        self.trot_b = _pose(lift, (1, 2)).to(dev) * self.scale  # FL + RR swing
        self.stand_steps = int(round(stand_s / env.dt))
        self.crouch_steps = 10
        self.extend_steps = 5
        n = env.num_envs
        self.t = torch.zeros(n, dtype=torch.long, device=dev)
        #: pronk phase clock: steps since the last touchdown (or since the start)
        self.since_touchdown = torch.zeros(n, dtype=torch.long, device=dev)
        self.airborne = torch.zeros(n, dtype=torch.long, device=dev)
        # pronk_fwd: thigh units; +1 front / -1 rear; +1 right / -1 left (legs FR, FL, RR, RL)
        self.thigh_unit = torch.zeros(12, device=dev)
        self.thigh_unit[1::3] = self.scale
        self.front_sign = torch.tensor([1.0] * 6 + [-1.0] * 6, device=dev)
        self.right_sign = torch.tensor(([1.0] * 3 + [-1.0] * 3) * 2, device=dev)
        self.lean_split = torch.where(self.front_sign > 0, LEAN_FRONT, 2.0 - LEAN_FRONT) * self.thigh_unit
        self.lengthen = _pose(tuple(e - c for e, c in zip(_EXTEND, _CROUCH))).to(dev) * self.scale
        #: pronk_fwd's lean [rad] and its front-to-rear shift [rad], per world
        self.lean = (LEAN_PER_MPS * env.vx_cmd).clamp(-LEAN_MAX, LEAN_MAX)
        self.pitch_shift = torch.zeros(n, device=dev)
        #: pronk_fwd: the trunk's xy at the last jump's touchdown (at the start before the first), steps
        #: since then, and whether a jump has landed yet (the first cycle includes the standing start);
        #: the cycle's speed is its displacement along the heading (the worlds may spawn with any yaw)
        self.cycle_xy = env.base_pos[:, :2].clone()
        self.cycle_steps = torch.zeros(n, dtype=torch.long, device=dev)
        self.landed = torch.zeros(n, dtype=torch.bool, device=dev)

    def _push_guess(self) -> torch.Tensor:
        """(N,) the push-off strength each world starts an episode from: the calibrated guess for its
        apex target (_apex_target)."""
        return push_for_h_cmd(self._apex_target())

    def _apex_target(self) -> torch.Tensor:
        """(N,) the apex each world's push-off is sized (and, adapting, corrected) for: h_cmd + h_offset +
        h_offset_per_mps * |v_x^cmd|."""
        env = self.env
        return env.h_cmd + self.h_offset + self.h_offset_per_mps * env.vx_cmd.abs()

    def reset(self, mask: torch.Tensor) -> None:
        self.t = torch.where(mask, torch.zeros_like(self.t), self.t)
        self.since_touchdown = torch.where(mask, torch.full_like(self.t, -self.stand_steps), self.since_touchdown)
        self.airborne = torch.where(mask, torch.zeros_like(self.t), self.airborne)
        env = self.env
        self.lean = torch.where(mask, (LEAN_PER_MPS * env.vx_cmd).clamp(-LEAN_MAX, LEAN_MAX), self.lean)
        self.pitch_shift = torch.where(mask, torch.zeros_like(self.pitch_shift), self.pitch_shift)
        self.cycle_xy = torch.where(mask.unsqueeze(-1), env.base_pos[:, :2], self.cycle_xy)
        if self.follow_h_cmd:  # a new episode's h_cmd: the push-off starts from its guess again
            self.push = torch.where(mask, self._push_guess(), self.push)
        self.cycle_steps = torch.where(mask, torch.zeros_like(self.cycle_steps), self.cycle_steps)
        self.landed = self.landed & ~mask

    def __call__(self) -> torch.Tensor:
        env, n = self.env, self.env.num_envs
        if self.follow_h_cmd and self.adapt:  # a jump landed at the last step: correct the push-off by its apex error
            err = self._apex_target() - env.apex_h
            self.push = torch.where(env.last_jump_ended, (self.push + PUSH_GAIN * err).clamp(0.3, 1.3), self.push)
        # pronk_fwd: a jump landed at the last step: the mean forward speed since the landing before
        # corrects the lean, the touchdown pitch shifts it between front and rear
        jump = env.last_jump_ended
        self.cycle_steps = self.cycle_steps + 1
        yaw = heading(env.base_quat)
        forward = torch.stack([yaw.cos(), yaw.sin()], -1)
        v = ((env.base_pos[:, :2] - self.cycle_xy) * forward).sum(-1) / (self.cycle_steps.float() * env.dt)
        cycle = jump & self.landed
        self.lean = torch.where(cycle & self.adapt, (self.lean + LEAN_GAIN * (env.vx_cmd - v)).clamp(-LEAN_MAX, LEAN_MAX), self.lean)
        shift = (self.pitch_shift - PITCH_SHIFT_GAIN * env.pitch).clamp(-PITCH_SHIFT_MAX, PITCH_SHIFT_MAX)
        self.pitch_shift = torch.where(jump & self.adapt, shift, self.pitch_shift)
        self.cycle_xy = torch.where(jump.unsqueeze(-1), env.base_pos[:, :2], self.cycle_xy)
        self.cycle_steps = torch.where(jump, torch.zeros_like(self.cycle_steps), self.cycle_steps)
        self.landed = self.landed | jump
        contact = env.foot_contact.any(-1)
        # pronk: a touchdown after >= 5 airborne steps restarts the crouch/extend cycle
        touchdown = contact & (self.airborne >= 5)
        # still on the ground RETRY_STEPS after a push-off: no flight came of it; crouch and push again
        # (a policy that imitates this teacher must learn to recover a missed jump, not to stand)
        retry = contact & (self.since_touchdown >= self.crouch_steps + self.extend_steps + RETRY_STEPS)
        self.airborne = torch.where(contact, torch.zeros_like(self.airborne), self.airborne + 1)
        self.since_touchdown = torch.where(touchdown | retry, torch.zeros_like(self.since_touchdown),
                                           self.since_touchdown + 1)
        k = self.since_touchdown.unsqueeze(-1)
        p = self.push.unsqueeze(-1)
        extend = p.clamp(min=0.6) * self.extend_unit
        crouch = (p / 0.6).clamp(max=1.0) * self.crouch
        crouching = (k >= 0) & (k < self.crouch_steps)
        after = self.crouch_steps + self.extend_steps
        pushing = (k >= self.crouch_steps) & (k < after + self.push_hold_steps)
        if self.push_until_liftoff:
            pushing = pushing | ((k >= after) & (k < after + RETRY_STEPS) & contact.unsqueeze(-1))
        # ramp: the crouch's depth, the held extension's share once airborne (1: the pose as without)
        push_scale = torch.ones_like(k, dtype=crouch.dtype)
        if self.ramp:
            crouch = crouch * (self.ramp_from + (1.0 - self.ramp_from) * ((k + 1).clamp(min=1, max=self.crouch_steps)
                                                                 / self.crouch_steps))
            held = ((k - after + 1).clamp(min=0) / (self.push_hold_steps + 1)).clamp(max=1.0)
            push_scale = torch.where(contact.unsqueeze(-1), push_scale, 1.0 - held)
        #: (N,) whether this step's action is a pronk's push-off (imitation weighs these rare steps up)
        self.pushing_now = pushing.squeeze(-1)
        zero = torch.zeros_like(self.crouch)
        pronk = torch.where(crouching, crouch, torch.where(pushing, push_scale * extend, zero))
        # pronk_fwd: + the lean (shifted front to rear) in the push-off, + the roll damper in stance
        lean = push_scale * (self.lean.unsqueeze(-1) * self.lean_split
                             + self.pitch_shift.unsqueeze(-1) * self.front_sign * self.thigh_unit)
        roll = ((ROLL_KD * env.base_ang_vel_b[:, 0] - self.roll_gain * env.roll).unsqueeze(-1)
                * self.right_sign * self.lengthen)
        travel = (env.vx_cmd > 0).unsqueeze(-1)  # at v_x^cmd <= 0: the in-place pronk
        pronk_fwd = (pronk + torch.where(travel & pushing, lean, zero)
                     + torch.where(travel & (crouching | pushing), roll, zero))
        if self.flight_level_gain > 0.0:  # coming down: the legs meet the ground as under a level trunk
            g = self.flight_level_gain
            pitch, roll_a = env.pitch.unsqueeze(-1), env.roll.unsqueeze(-1)
            level = -g * (pitch * self.thigh_unit + (FLIGHT_PITCH_LEN * pitch * self.front_sign
                                                       + FLIGHT_ROLL_LEN * roll_a * self.right_sign) * self.lengthen)
            level = torch.where((~contact & (env.v_z < 0.0)).unsqueeze(-1), level, zero)
            pronk, pronk_fwd = pronk + level, pronk_fwd + level
        # rear: a 1.6 s cycle: load the front legs, push them straight, tuck them while the trunk tips back
        c = (self.t % 80).unsqueeze(-1)
        rear = torch.where(c < 15, self.rear_load, torch.where(c < 22, self.rear_push, self.rear_tuck))
        phase = (2.0 * math.pi * 2.0 * self.t.float() * env.dt).unsqueeze(-1)  # 2 Hz
        bob = self.bob_low * (0.5 - 0.5 * torch.cos(phase))
        shuffle = torch.where(torch.sin(phase) > 0, self.trot_a, self.trot_b) * torch.sin(phase).abs()
        stand = torch.zeros(n, 12, device=env.device)
        out = torch.stack([stand, shuffle, bob, rear, pronk, pronk_fwd], 0)  # (6, N, 12) in BEHAVIOURS order
        self.t = self.t + 1
        return out.gather(0, self.kind.view(1, n, 1).expand(1, n, 12)).squeeze(0)
