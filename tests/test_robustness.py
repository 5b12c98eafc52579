"""A world whose state goes NaN or flies off never crashes the step nor touches the other
worlds: it is reset and counted (CPU, real physics, a heightfield so every height lookup runs)."""

from __future__ import annotations

import dataclasses

import torch

from dhim.config import build_env_cfg, compose
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.sim.model import HeightField
from dhim.sim.terrain_query import HeightQuery


def _env() -> LunarPronkEnv:
    cfg = build_env_cfg(compose(["device=cpu", "terrain=uneven_ground", "sim2real=none"]), num_envs=4)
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
