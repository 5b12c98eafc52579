"""dhim.matrix.env.MatrixEnv runs the base env's step through its hooks: steps, resets and
bad-world counters as LunarPronkEnv's, and a trial that ends when a world does (CPU, real
physics)."""

from __future__ import annotations

import pytest

from dhim.config import build_env_cfg, compose


def test_matrix_env_runs_the_base_step_and_counts_bad_worlds_like_it():
    import numpy as np
    import torch

    from dhim.matrix.config import load_matrix_cfg
    from dhim.matrix.env import REASONS, MatrixEnv, Trials
    from dhim.matrix.virtual import VirtualTerrain
    from dhim.terrain import TerrainMap

    flat = TerrainMap(heights_m=np.zeros((41, 41), dtype=np.float32), cell_size_m=0.1,
                      patch_origins=np.array([[[2.0, 2.0, 0.0]]], dtype=np.float32),
                      row_difficulty=np.array([0.0]), col_types=np.array([0]), size_m=(4.0, 4.0))
    trials = Trials(speed=torch.zeros(2), h_cmd=torch.full((2,), 0.55), scene=torch.zeros(2, dtype=torch.long),
                    start_xy=torch.full((2, 2), 2.0), yaw=torch.zeros(2))
    ecfg = build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1)
    env = MatrixEnv(ecfg, load_matrix_cfg(None, {"protocol": {"duration_s": 2.0}}), trials,
                    VirtualTerrain({"flat": flat}), device="cpu")
    assert env.g_nominal_mps2 == pytest.approx(1.62) and env.h_thr_m == 0.36  # the task's, not the lab's 9.81
    zero = torch.zeros(2, 12)
    for _ in range(5):
        env.step(zero)
    assert env.alive_steps.tolist() == [5, 5] and env.episode_length_buf.tolist() == [5, 5]
    env.sim.qvel[1, 0:3] = 1.0e6  # world 1 explodes
    _, rew, dones, _ = env.step(zero)
    assert dones.tolist() == [False, True] and torch.equal(rew, torch.zeros(2))  # the testbed pays nothing
    assert env.alive_steps.tolist() == [6, 0]  # world 1 was reset and keeps running, its trial is over
    assert env.trial_over.tolist() == [False, True]
    assert int(env.trial_reason[1]) == REASONS.index("nonfinite")
    assert env.trial_survival_s[1].item() == pytest.approx(6 * env.dt)
    stats = env.pop_episode_stats()  # the base env's bad-world counters, now on the testbed too
    assert stats["reset_nonfinite_worlds"] == 1.0 and stats["reset_overflow_worlds"] == 0.0
    assert env.pop_episode_stats()["reset_nonfinite_worlds"] == 0.0


def test_matrix_env_resets_each_world_once_through_the_base_envs_hooks():
    """MatrixEnv builds its rig in the _setup hook and writes its joints into the spawn state in the
    _reset_scene hook: one reset of the simulator per env reset, no lazy guard."""
    import numpy as np
    import torch

    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.matrix.config import load_matrix_cfg
    from dhim.matrix.env import MatrixEnv, Trials
    from dhim.matrix.virtual import VirtualTerrain
    from dhim.terrain import TerrainMap

    assert MatrixEnv._setup is not LunarPronkEnv._setup and MatrixEnv._reset is LunarPronkEnv._reset
    flat = TerrainMap(heights_m=np.zeros((41, 41), dtype=np.float32), cell_size_m=0.1,
                      patch_origins=np.array([[[2.0, 2.0, 0.0]]], dtype=np.float32),
                      row_difficulty=np.array([0.0]), col_types=np.array([0]), size_m=(4.0, 4.0))
    trials = Trials(speed=torch.tensor([0.3, 0.5]), h_cmd=torch.full((2,), 0.55), scene=torch.zeros(2, dtype=torch.long),
                    start_xy=torch.full((2, 2), 2.0), yaw=torch.zeros(2))
    ecfg = build_env_cfg(compose(["terrain=plane", "device=cpu"]), num_envs=1)
    env = MatrixEnv(ecfg, load_matrix_cfg(None, {"protocol": {"duration_s": 2.0}}), trials,
                    VirtualTerrain({"flat": flat}), device="cpu")
    assert not hasattr(env, "_matrix_ready")
    calls = []
    reset_worlds = env.sim.reset_worlds
    env.sim.reset_worlds = lambda *a, **k: (calls.append(1), reset_worlds(*a, **k))[1]
    env.reset()
    assert len(calls) == 1
    assert env.vx_cmd.tolist() == pytest.approx([0.3, 0.5])  # the trials' commands
    assert env.rig.belt_speed.tolist() == pytest.approx([0.3, 0.5])
    # the counterweight was placed for the spawn pose, in the same reset: the cable starts just taut
    q = env.sim.qpos
    assert torch.equal(q[:, env.rig.cw_q], env.rig.taut_cw_qpos(q[:, 0:3], q[:, 3:7]))
    assert env.sim.gravity[:, 2].tolist() == pytest.approx([-9.81, -9.81])
