"""The reward's terms by name (dhim.envs.rewards.TERMS, ``reward.scales``): a term is one
registered function plus one weight, a term left out of the scales is off, an unknown scale is a
config error naming the key (CPU, real physics)."""

from __future__ import annotations

import pytest

from dhim.config import build_env_cfg, compose


def test_an_unknown_reward_scale_is_a_config_error_naming_the_key():
    import dataclasses

    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match=r"reward\.scales\.velocty"):
        build_env_cfg(compose(["device=cpu", "terrain=plane", "+reward.scales.velocty=1.0"]), num_envs=1)
    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=1)
    bad = dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales={**ecfg.reward.scales, "bogus": 1.0}))
    with pytest.raises(ConfigError, match=r"reward\.scales\.bogus"):  # also when built in code
        LunarPronkEnv(bad, device="cpu")
    with pytest.raises(ConfigError, match="lists no reward term"):
        LunarPronkEnv(dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales={})), device="cpu")


@pytest.fixture
def dummy_term():
    """A reward term registered for one test: 0.1 + h_cmd per step (known exactly)."""
    from dhim.envs import rewards

    @rewards.term("dummy")
    def _dummy(c: rewards.RewardContext):
        return 0.1 + c.env.h_cmd

    yield "dummy"
    del rewards.TERMS["dummy"]


def test_a_term_is_one_registered_function_plus_one_scale(dummy_term):
    import torch

    from dhim.envs.lunar_pronk import LunarPronkEnv

    h = 0.6
    over = ["device=cpu", "terrain=plane", "sim2real=none", f"task.commands.h_cmd_range_m=[{h},{h}]",
            "task.episode_length_s=0.1"]  # 5 steps: one episode ends by time-out
    base = LunarPronkEnv(build_env_cfg(compose(over), num_envs=2), device="cpu", episode_extras="accumulate")
    env = LunarPronkEnv(build_env_cfg(compose([*over, f"+reward.scales.{dummy_term}=0.5"]), num_envs=2),
                        device="cpu", episode_extras="accumulate")
    assert env.reward_names == (*base.reward_names, "dummy") and "dummy" not in base.reward_names
    zero = torch.zeros(2, 12)
    for _ in range(5):
        _, rew_base, _, _ = base.step(zero)
        _, rew, dones, _ = env.step(zero)
        torch.testing.assert_close(env.reward_terms["dummy"], torch.full((2,), 0.5 * (0.1 + h)))
        torch.testing.assert_close(rew, rew_base + 0.5 * (0.1 + h))  # in the sum, weighted; the rest unchanged
    assert dones.all()
    stats, stats_base = env.pop_episode_stats(), base.pop_episode_stats()
    assert stats["rew_dummy"] == pytest.approx(0.5 * (0.1 + h) / env.dt, rel=1e-5)  # logged, per second
    assert "rew_dummy" not in stats_base
    assert {k for k in stats if k.startswith("rew_")} == {f"rew_{k}" for k in env.reward_names}


def test_a_term_left_out_of_scales_is_off():
    import dataclasses

    import torch

    from dhim.envs.lunar_pronk import LunarPronkEnv

    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane", "sim2real=none"]), num_envs=2)
    scales = {k: v for k, v in ecfg.reward.scales.items() if k != "termination"}
    env = LunarPronkEnv(dataclasses.replace(ecfg, reward=dataclasses.replace(ecfg.reward, scales=scales)), device="cpu")
    assert "termination" not in env.reward_names and "termination" not in env.episode_sums
    env.step(torch.zeros(2, 12))
    assert set(env.reward_terms) == set(scales)
