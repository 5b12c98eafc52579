"""dhim/envs/spawn.py: where an episode starts, one rule for the env (torch) and the C-MuJoCo
runtime (numpy), against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dhim.envs.spawn import spawn_base_height, stance_feet_xy


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_the_stance_feet_turn_with_the_heading(xp):
    feet_b = xp.asarray([[0.2, 0.1], [-0.2, -0.1]])
    feet = stance_feet_xy(xp.asarray([[1.0, 2.0]]), xp.asarray([math.pi / 2]), feet_b, xp)
    assert feet.shape == (1, 2, 2)
    assert np.asarray(feet[0]).ravel().tolist() == pytest.approx([0.9, 2.2, 1.1, 1.8], abs=1e-6)
    one = stance_feet_xy(xp.asarray([1.0, 2.0]), xp.asarray(0.0), feet_b, xp)  # one world, no batch
    assert np.asarray(one).ravel().tolist() == pytest.approx([1.2, 2.1, 0.8, 1.9])


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_the_spawn_clears_the_highest_ground_and_an_air_spawn_starts_at_the_apex(xp):
    ground_com = xp.asarray([0.0, 0.0, 0.1])
    ground_feet = xp.asarray([[0.0, 0.05, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    # stance base 0.3 above its soles, 1 cm drop, 2 mm joint-noise clearance
    z = spawn_base_height(ground_com, ground_feet, 0.3, 0.01, 0.002, xp)
    assert np.asarray(z).tolist() == pytest.approx([0.362, 0.312, 0.412])
    air = xp.asarray([False, True, True])
    h_cmd = xp.asarray([0.6, 0.6, 0.2])  # world 2: h_cmd below the stance CoM -> no lower than the ground spawn
    z = spawn_base_height(ground_com, ground_feet, 0.3, 0.01, 0.002, xp, air=air, h_cmd=h_cmd, stance_com_m=0.28)
    assert np.asarray(z).tolist() == pytest.approx([0.362, 0.3 + 0.32, 0.412])


def test_the_env_and_the_runtime_run_this_rule():
    import inspect

    from dhim.deploy.mujoco_runtime import MujocoRuntime
    from dhim.envs.lunar_pronk import LunarPronkEnv

    for fn in (LunarPronkEnv._reset, MujocoRuntime.spawn):
        src = inspect.getsource(fn)
        assert "stance_feet_xy(" in src and "spawn_base_height(" in src, fn
