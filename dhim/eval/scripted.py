"""What the reward pays scripted behaviours, per second: the reward grid.

A reward is only right if the behaviour it pays most is the one we want. Before any GPU minute
is spent on training, this module drives ``LunarPronkEnv`` (real physics, the env's own reward
and bookkeeping) with the hand-written controllers of ``dhim.envs.scripted`` (stand, shuffle,
bob, rear, pronk, pronk_fwd) and reports the return per second of episode, term by term.
Every world gets the same command (v_x^cmd, h_cmd) and starts on the ground.
"""

from __future__ import annotations

import dataclasses

import torch

from dhim.envs.scripted import BEHAVIOURS, PRONKS, ScriptedController, push_for_h_cmd  # noqa: F401  (re-exported)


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


#: the command grid the reward is checked over (tests/test_reward_behaviours.py, docs/task.md)
GRID_H_CMD_M = (0.5, 0.575, 0.65)
GRID_VX_CMD_MPS = (0.0, 0.5)


def run_behaviours(env_cfg, worlds_per_behaviour: int = 2, vx_cmd: float = 0.0, h_cmd: float = 0.575,
                   seconds: float = 10.0, push: float | None = None, device: str = "cpu",
                   behaviours: tuple[str, ...] = BEHAVIOURS) -> dict[str, dict[str, float]]:
    """Run each behaviour in ``worlds_per_behaviour`` worlds for one episode of ``seconds``.

    Returns {behaviour: {"return_per_s", "return_per_alive_s", "rew_<term>" (per second),
    "jumps", "apex_err_m", "survived_s", "landing_success", "vx_mps"}}, means over that behaviour's
    worlds; vx_mps is the trunk's mean forward speed (its x displacement over the time alive, the
    standing start included).
    A world that falls keeps what it earned until then: its return per second counts the whole
    episode time, its return per second alive only the time until the fall.
    """
    grid = run_grid(env_cfg, [(vx_cmd, h_cmd)], worlds_per_behaviour, seconds, push, device, behaviours)
    return grid[(vx_cmd, h_cmd)]


def run_grid(env_cfg, commands: list[tuple[float, float]], worlds_per_behaviour: int = 2, seconds: float = 10.0,
             push: float | None = None, device: str = "cpu", behaviours: tuple[str, ...] = BEHAVIOURS
             ) -> dict[tuple[float, float], dict[str, dict[str, float]]]:
    """``run_behaviours`` for every command (v_x^cmd, h_cmd) of ``commands`` at once, in one env
    (one world per command x behaviour x repeat): {command: {behaviour: results}}."""
    from dhim.envs.lunar_pronk import LunarPronkEnv

    cells = [(c, b) for c in commands for b in behaviours for _ in range(worlds_per_behaviour)]
    names = [b for _, b in cells]
    cfg = scripted_env_cfg(env_cfg, len(cells), commands[0][0], commands[0][1], seconds)
    env = LunarPronkEnv(cfg, device=device, episode_extras="accumulate")
    env.fixed_vx_cmd = torch.tensor([c[0] for c, _ in cells], device=env.device)
    env.fixed_h_cmd = torch.tensor([c[1] for c, _ in cells], device=env.device)
    env.reset()
    ctrl = ScriptedController(env, names, push=push)
    n = env.num_envs
    ctrl.reset(torch.ones(n, dtype=torch.bool, device=env.device))
    sums = {k: torch.zeros(n, device=env.device) for k in env.reward_names}
    total = torch.zeros(n, device=env.device)
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    jumps = torch.zeros(n, device=env.device)
    apex_err = torch.zeros(n, device=env.device)
    good = torch.zeros(n, device=env.device)
    survived = torch.zeros(n, device=env.device)
    x0 = env.base_pos[:, 0].clone()
    # the trunk's x and the time at the last step before the episode's end (its reset moves x)
    x_last, t_last = x0.clone(), torch.full((n,), env.dt, device=env.device)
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
            good = torch.where(ended, last["landing_successes"], good)
            survived = torch.where(ended, last["survival_s"], survived)
            going = alive & ~dones
            x_last = torch.where(going, env.base_pos[:, 0], x_last)
            t_last = torch.where(going, torch.full_like(t_last, (t + 1) * env.dt), t_last)
            alive = alive & ~dones
            if not bool(alive.any()):
                break
    seconds_run = steps * env.dt
    out: dict = {}
    for c in commands:
        out[c] = {}
        for b in behaviours:
            m = torch.tensor([cc == c and x == b for cc, x in cells], device=env.device)
            j = float(jumps[m].sum())
            alive_s = survived[m].clamp(min=env.dt)
            # per second of the episode (a fall forfeits the rest), and per second alive (what the
            # behaviour earns while it lasts: a rear that falls early is not paid less per step)
            res = {"return_per_s": float(total[m].mean()) / seconds_run,
                   "return_per_alive_s": float((total[m] / alive_s).mean())}
            res.update({f"rew_{k}": float(v[m].mean()) / seconds_run for k, v in sums.items()})
            res.update({
                "jumps": float(jumps[m].mean()),
                "apex_err_m": float(apex_err[m].sum()) / j if j > 0 else float("nan"),
                "landing_success": float(good[m].sum() / jumps[m].sum()) if j > 0 else float("nan"),  # landings = jumps
                "survived_s": float(survived[m].mean()),
                "vx_mps": float(((x_last - x0) / t_last)[m].mean()),
            })
            out[c][b] = res
    return out
