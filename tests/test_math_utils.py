"""dhim/envs/math_utils.py: roll and pitch, one rule for the env (torch) and the C-MuJoCo runtime
(numpy), against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from dhim.envs.math_utils import roll_pitch


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_roll_pitch_of_known_rotations(xp):
    q = xp.asarray([[math.cos(0.15), math.sin(0.15), 0.0, 0.0],  # roll 0.3 about x
                    [math.cos(-0.1), 0.0, math.sin(-0.1), 0.0],  # pitch -0.2 about y
                    [math.cos(0.4), 0.0, 0.0, math.sin(0.4)],  # yaw only
                    [0.70710679, 0.0, 0.70710679, 0.0]],  # pitch +90 deg: asin's argument just above 1, clipped
                   dtype=xp.float64)
    roll, pitch = roll_pitch(q, xp)
    assert [float(v) for v in roll[:3]] == pytest.approx([0.3, 0.0, 0.0], abs=1e-6)
    assert [float(v) for v in pitch] == pytest.approx([0.0, -0.2, 0.0, math.pi / 2], abs=1e-6)


def test_one_function_for_the_env_the_reward_module_and_the_runtime():
    from dhim.deploy import mujoco_runtime
    from dhim.envs import rewards

    assert mujoco_runtime.roll_pitch is roll_pitch
    assert not hasattr(rewards, "roll_pitch_from_quat")
    q = np.array([0.9, 0.1, -0.2, 0.3])
    q /= np.linalg.norm(q)
    r_np, p_np = roll_pitch(q, np)
    r_t, p_t = roll_pitch(torch.tensor(q), torch)
    assert (float(r_np), float(p_np)) == pytest.approx((float(r_t), float(p_t)), abs=1e-12)
