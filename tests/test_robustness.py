"""A world whose state goes NaN or flies off never crashes the step nor touches the other
worlds: it is reset and counted (CPU, real physics, a heightfield so every height lookup runs)."""

from __future__ import annotations

import dataclasses

import torch

from dhim.config import build_env_cfg, compose
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.sim.model import HeightField
from dhim.sim.terrain_query import HeightQuery


def _env(*overrides: str) -> LunarPronkEnv:
    cfg = build_env_cfg(compose(["device=cpu", "terrain=uneven_ground", "sim2real=none", *overrides]), num_envs=4)
    cfg = dataclasses.replace(cfg, obs=dataclasses.replace(cfg.obs, noise=dataclasses.replace(cfg.obs.noise, enabled=False)))
    return LunarPronkEnv(cfg, device="cpu", episode_extras="accumulate")


def test_height_query_never_indexes_out_of_range():
    hf = HeightField(torch.arange(12, dtype=torch.float32).reshape(3, 4).numpy(), 0.5, x0=-1.0, y0=-1.0)
    q = HeightQuery(hf, "cpu")
    nan, inf = float("nan"), float("inf")
    xy = torch.tensor([[nan, 0.0], [0.0, nan], [inf, -inf], [-1e30, 1e30], [-1.0, -1.0]])
    h = q.height_at(xy)  # before the fix: IndexError (NaN.long() = INT64_MIN)
    assert torch.isfinite(h).all()
    assert h[4].item() == 0.0 and h[3].item() == q.h[0, -1].item()


def test_nan_and_far_off_worlds_are_reset_without_touching_the_others():
    a, b = _env(), _env()
    zeros = torch.zeros(4, 12)
    for _ in range(5):
        a.step(zeros)
        b.step(zeros)
    a.sim.qpos[1, 2] = float("nan")  # a blown-up world
    a.sim.qvel[2, 0:3] = 1.0e6  # a world flying off
    a.sim.qpos[2, 0:2] = 1.0e7
    a.sim.forward_kinematics()
    _, rew, dones, _ = a.step(zeros)  # must not raise
    _, rew_b, _, _ = b.step(zeros)
    assert dones[1] and dones[2] and not dones[0] and not dones[3]
    assert torch.isfinite(rew).all() and rew[1] == 0 and rew[2] == 0
    assert torch.isfinite(a.sim.qpos).all() and a.sim.qvel[:, :3].abs().max() < 10.0  # the bad two are reset
    for _ in range(10):
        a.step(zeros)
        b.step(zeros)
    for w in (0, 3):  # the others: bit-identical to the run without the bad worlds
        assert torch.equal(a.sim.qpos[w], b.sim.qpos[w])
        assert torch.equal(a.get_observations()["policy"][w], b.get_observations()["policy"][w])
    stats = a.pop_episode_stats()
    assert stats["reset_nonfinite_worlds"] == 2


def test_a_world_past_the_speed_limit_is_a_blown_up_world_and_is_paid_nothing():
    """15 m/s is impossible for the A1 (TerminationCfg.max_speed_mps = 10): the world is reset and
    counted, its reward is 0, and its terms stay out of the episode sums and the logged per-term
    rates (before, -v_z^2 = -225 per step reached the logs while the trained reward was zeroed)."""
    env = _env("reward=no_phase")  # every stage term active: R_land pays -v_z^2 in any phase
    assert env.cfg.termination.max_speed_mps == 10.0
    zeros = torch.zeros(4, 12)
    for _ in range(5):
        env.step(zeros)
    env.pop_episode_stats()
    env.sim.qvel[2, 2] = 15.0  # flung up at 15 m/s: R_land = -v_z^2 = -225 per step if it were paid
    unpaid = {}
    sum_terms = env._sum_terms

    def recording(bad):
        unpaid.update({k: v.clone() for k, v in env.reward_terms.items()})
        sum_terms(bad)

    env._sum_terms = recording
    _, rew, dones, _ = env.step(zeros)
    assert sum(unpaid.values())[2] < -100.0  # what the world's terms were before the bad-world mask
    assert dones[2] and not dones[[0, 1, 3]].any() and rew[2] == 0
    assert all(float(v[2]) == 0.0 for v in env.reward_terms.values())
    assert abs(float(sum(env.reward_terms.values())[0] - rew[0])) < 1e-6  # the terms sum to the reward
    stats = env.pop_episode_stats()
    assert stats["reset_nonfinite_worlds"] == 1
    assert stats["rew_land"] > -50.0, stats["rew_land"]  # with the unpaid step: about -225 / 0.12 s
