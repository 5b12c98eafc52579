"""Scripted behaviours run through the real env: what the reward pays for each, per second.

A reward is only right if the behaviour it pays most is the one we want. Before any GPU minute
is spent on training, this module drives ``LunarPronkEnv`` (real physics, the env's own reward
and bookkeeping) with hand-written controllers and reports the return per second of episode,
term by term:

- ``stand``: hold the nominal pose (a = 0): the best any ground-bound behaviour can do on
  velocity tracking at v_cmd = 0, with almost no regularization cost;
- ``shuffle``: a trot in place, diagonal leg pairs stepping at 2 Hz (feet never all in the air);
- ``bob``: crouch and extend all legs together at 2 Hz without leaving the ground (farms the
  takeoff/landing gates near the ground, if they pay);
- ``pronk``: a feedback-timed pronk: on touchdown crouch, then extend all legs at once, hold the
  nominal pose through the flight; the extension is scaled to reach about h_cmd.

Every world gets the same command (v_x^cmd, h_cmd) and starts on the ground. Actions are
joint-target offsets in the policy's units (q* = q_bar + action_scale * a).
"""

from __future__ import annotations

import dataclasses
import math

import torch

BEHAVIOURS = ("stand", "shuffle", "bob", "pronk")

# joint offsets [rad] of the scripted poses, per leg (hip, thigh, calf); legs FR, FL, RR, RL
_CROUCH = (0.0, 0.4, -0.5)
_EXTEND = (0.0, -0.2, 0.35)


def _pose(offsets: tuple[float, float, float], legs: tuple[int, ...] = (0, 1, 2, 3)) -> torch.Tensor:
    q = torch.zeros(12)
    for leg in legs:
        q[3 * leg: 3 * leg + 3] = torch.tensor(offsets)
    return q


class ScriptedController:
    """Actions (N, 12) for ``behaviour`` in each world: ``behaviours`` is a list of names, one
    per world. ``extend_scale`` scales the pronk's push-off pose (1.0: a ~0.7 m apex)."""

    def __init__(self, env, behaviours: list[str], extend_scale: float = 0.6, stand_s: float = 0.5,
                 rear_scale: float = 1.6):
        bad = sorted(set(behaviours) - set(BEHAVIOURS))
        if bad:
            raise ValueError(f"unknown behaviour {bad[0]!r} (known: {', '.join(BEHAVIOURS)})")
        if len(behaviours) != env.num_envs:
            raise ValueError(f"{len(behaviours)} behaviours for {env.num_envs} worlds")
        self.env = env
        dev = env.device
        self.kind = torch.tensor([BEHAVIOURS.index(b) for b in behaviours], device=dev)
        self.scale = 1.0 / env.cfg.action_scale
        self.crouch = _pose(_CROUCH).to(dev) * self.scale
        ext = tuple(extend_scale * x for x in _EXTEND)
        self.extend = (_pose(ext, (0, 1)) + _pose(tuple(rear_scale * x for x in ext), (2, 3))).to(dev) * self.scale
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

    def reset(self, mask: torch.Tensor) -> None:
        self.t = torch.where(mask, torch.zeros_like(self.t), self.t)
        self.since_touchdown = torch.where(mask, torch.full_like(self.t, -self.stand_steps), self.since_touchdown)
        self.airborne = torch.where(mask, torch.zeros_like(self.t), self.airborne)

    def __call__(self) -> torch.Tensor:
        env, n = self.env, self.env.num_envs
        contact = env.foot_contact.any(-1)
        # pronk: a touchdown after >= 5 airborne steps restarts the crouch/extend cycle
        touchdown = contact & (self.airborne >= 5)
        self.airborne = torch.where(contact, torch.zeros_like(self.airborne), self.airborne + 1)
        self.since_touchdown = torch.where(touchdown, torch.zeros_like(self.since_touchdown), self.since_touchdown + 1)
        k = self.since_touchdown.unsqueeze(-1)
        pronk = torch.where((k >= 0) & (k < self.crouch_steps), self.crouch,
                            torch.where((k >= self.crouch_steps) & (k < self.crouch_steps + self.extend_steps),
                                        self.extend, torch.zeros_like(self.crouch)))
        phase = (2.0 * math.pi * 2.0 * self.t.float() * env.dt).unsqueeze(-1)  # 2 Hz
        bob = self.bob_low * (0.5 - 0.5 * torch.cos(phase))
        shuffle = torch.where(torch.sin(phase) > 0, self.trot_a, self.trot_b) * torch.sin(phase).abs()
        stand = torch.zeros(n, 12, device=env.device)
        out = torch.stack([stand, shuffle, bob, pronk], 0)  # (4, N, 12) in BEHAVIOURS order
        self.t = self.t + 1
        return out.gather(0, self.kind.view(1, n, 1).expand(1, n, 12)).squeeze(0)


def scripted_env_cfg(env_cfg, num_envs: int, vx_cmd: float, h_cmd: float, seconds: float):
    """The config the behaviours run under: plane, the given commands, no randomness that
    would blur a comparison (no DR, no disturbances, no observation noise, no air spawns)."""
    from dhim.terrain.config import TerrainCfg

    r = dataclasses.replace
    return r(
        env_cfg, num_envs=num_envs, episode_length_s=float(seconds),
        terrain=TerrainCfg(kind="plane"),
        commands=r(env_cfg.commands, vx_range_mps=[vx_cmd, vx_cmd], vx_choices_mps=[], h_cmd_range_m=[h_cmd, h_cmd]),
        sim2real=r(env_cfg.sim2real, gravity=r(env_cfg.sim2real.gravity, enabled=False),
                   disturbance=r(env_cfg.sim2real.disturbance, enabled=False)),
        domain_rand=r(env_cfg.domain_rand, friction_enabled=False),
        obs=r(env_cfg.obs, noise=r(env_cfg.obs.noise, enabled=False)),
        spawn=r(env_cfg.spawn, air_fraction=0.0, random_yaw=False, xy_noise_m=0.0),
    )


def run_behaviours(env_cfg, worlds_per_behaviour: int = 2, vx_cmd: float = 0.0, h_cmd: float = 0.575,
                   seconds: float = 10.0, extend_scale: float = 0.6, device: str = "cpu",
                   behaviours: tuple[str, ...] = BEHAVIOURS) -> dict[str, dict[str, float]]:
    """Run each behaviour in ``worlds_per_behaviour`` worlds for one episode of ``seconds``.

    Returns {behaviour: {"return_per_s", "rew_<term>" (per second), "jumps", "apex_err_m",
    "survived_s", "landing_success"}}, means over that behaviour's worlds. A world that falls
    keeps what it earned until then (its return per second counts the whole episode time).
    """
    from dhim.envs.lunar_pronk import LunarPronkEnv

    names = [b for b in behaviours for _ in range(worlds_per_behaviour)]
    cfg = scripted_env_cfg(env_cfg, len(names), vx_cmd, h_cmd, seconds)
    env = LunarPronkEnv(cfg, device=device, episode_extras="accumulate")
    ctrl = ScriptedController(env, names, extend_scale=extend_scale)
    n = env.num_envs
    ctrl.reset(torch.ones(n, dtype=torch.bool, device=env.device))
    sums = {k: torch.zeros(n, device=env.device) for k in env.reward_names}
    total = torch.zeros(n, device=env.device)
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    jumps = torch.zeros(n, device=env.device)
    apex_err = torch.zeros(n, device=env.device)
    landings = torch.zeros(n, device=env.device)
    good = torch.zeros(n, device=env.device)
    survived = torch.zeros(n, device=env.device)
    steps = env.max_episode_length
    with torch.inference_mode():
        for t in range(steps):
            _, rew, dones, _ = env.step(ctrl())
            a = alive.float()
            total += rew * a
            for k in env.reward_names:
                sums[k] += env.reward_terms[k] * a
            ended = dones & alive
            last = env.last_episode
            jumps = torch.where(ended, last["jumps"], jumps)
            apex_err = torch.where(ended, last["apex_err_sum"], apex_err)
            landings = torch.where(ended, last["landings"], landings)
            good = torch.where(ended, last["landing_successes"], good)
            survived = torch.where(ended, last["survival_s"], survived)
            alive = alive & ~dones
            if not bool(alive.any()):
                break
    seconds_run = steps * env.dt
    out = {}
    for b in behaviours:
        m = torch.tensor([x == b for x in names], device=env.device)
        j = float(jumps[m].sum())
        res = {"return_per_s": float(total[m].mean()) / seconds_run}
        res.update({f"rew_{k}": float(v[m].mean()) / seconds_run for k, v in sums.items()})
        res.update({
            "jumps": float(jumps[m].mean()),
            "apex_err_m": float(apex_err[m].sum()) / j if j > 0 else float("nan"),
            "landing_success": float(good[m].sum() / landings[m].sum()) if float(landings[m].sum()) > 0 else float("nan"),
            "survived_s": float(survived[m].mean()),
        })
        out[b] = res
    return out
