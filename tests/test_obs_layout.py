"""The one table of o_t (dhim.envs.obs_layout): each named slice holds what its name says in the
env's real observations, and every other user of o_t's layout (scales, noise, the estimator's
reduced frame, policy.json) reads this table."""

from __future__ import annotations

import torch

from dhim.config import build_env_cfg, compose
from dhim.envs.obs_layout import (
    OBS_DIM,
    OBS_LAYOUT,
    OBS_SLICES,
    obs_noise,
    obs_scale,
    obs_slice,
)


def test_the_table_tiles_o_t_in_order():
    pos = 0
    for name, size in OBS_LAYOUT:
        assert OBS_SLICES[name] == (pos, pos + size)
        pos += size
    assert pos == OBS_DIM == 45
    assert obs_slice("ang_vel", "joint_pos") == slice(3, 21)


def test_named_slices_of_the_env_observation_hold_the_named_quantities():
    from dhim.envs.lunar_pronk import LunarPronkEnv

    cfg = compose(["terrain=plane", "device=cpu", "sim2real=none", "task.obs.noise.enabled=false"])
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=2), device="cpu")
    oc = env.cfg.obs
    g = torch.Generator().manual_seed(0)
    for _ in range(5):
        a = 0.3 * torch.randn(2, 12, generator=g)
        obs, *_ = env.step(a)
    o = obs["policy"]
    close = lambda x, y: torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-5)
    cmd = o[:, obs_slice("command")]
    close(cmd[:, 0], env.vx_cmd * oc.lin_vel_scale)
    close(cmd[:, 2], env.h_cmd * oc.h_cmd_scale)
    assert not cmd[:, 1].any()
    close(o[:, obs_slice("ang_vel")], env.base_ang_vel_b * oc.ang_vel_scale)
    close(o[:, obs_slice("gravity")], env.projected_gravity)
    close(o[:, obs_slice("joint_pos")], (env.joint_pos - env.default_q) * oc.joint_pos_scale)
    close(o[:, obs_slice("joint_vel")], env.joint_vel * oc.joint_vel_scale)
    close(o[:, obs_slice("last_action")], a)
    # the env's scale and noise vectors are the table's
    assert env.obs_scale_vec.tolist() == torch.tensor(obs_scale(oc)).tolist()
    noisy = build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1).obs
    nz = obs_noise(noisy)
    for name in ("command", "last_action"):
        assert not any(nz[obs_slice(name)])
    assert set(nz[obs_slice("gravity")]) == {noisy.noise.gravity}


def test_the_estimators_reduced_frame_and_policy_json_read_the_table():
    from dhim.deploy.spec import default_spec
    from dhim.estimator import REDUCED_FRAME_SLICE, EstimatorCfg

    # reduced = angular velocity, projected gravity, joint positions
    assert REDUCED_FRAME_SLICE == (OBS_SLICES["ang_vel"][0], OBS_SLICES["joint_pos"][1])
    assert EstimatorCfg(long_input="reduced").long_frame_dim == 3 + 3 + 12
    assert EstimatorCfg().obs_dim == OBS_DIM
    spec = default_spec()
    layout = spec["observation"]["layout"]
    assert [(x["name"], x["start"], x["end"]) for x in layout] == [(n, *OBS_SLICES[n]) for n, _ in OBS_LAYOUT]
    oc = build_env_cfg(compose(["device=cpu"]), num_envs=1).obs
    assert spec["observation"]["scale"] == obs_scale(oc)
