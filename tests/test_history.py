"""dhim/envs/history.py: the frame ring of H_s and H_l, one rule for the env (torch) and the
C-MuJoCo runtime (numpy), checked against hand-written windows."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dhim.envs.history import HistoryRing, history_windows, ring_size, window_slots

WINDOWS = {"short": (3, 1), "long": (3, 2)}  # o_{t-2..t}; o_{t-4}, o_{t-2}, o_t


def test_the_task_windows_and_ring_size():
    from dhim.envs.config import ObsCfg

    w = history_windows(ObsCfg())
    assert w == {"short": (6, 1), "long": (15, 3)}
    assert ring_size(w) == 43  # o_{t-42} .. o_t
    assert ring_size(WINDOWS) == 5
    assert window_slots(1, 3, 2, 5, np).tolist() == [2, 4, 1]  # oldest first, wrapping round the ring


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_windows_are_the_last_frames_oldest_first_and_a_reset_fills_the_ring(xp):
    batch = 2
    buf = xp.zeros((batch, ring_size(WINDOWS), 1))
    ring = HistoryRing(buf, WINDOWS, xp)
    frame = lambda v: xp.asarray([[float(v)], [float(10 * v)]])  # noqa: E731
    ring.fill(frame(0))
    for t in range(1, 7):
        ring.push(frame(t))
    assert ring.window("short").tolist() == [[4.0, 5.0, 6.0], [40.0, 50.0, 60.0]]
    assert ring.window("long").tolist() == [[2.0, 4.0, 6.0], [20.0, 40.0, 60.0]]
    assert ring.newest.tolist() == [[6.0], [60.0]]
    # world 1 starts an episode: its windows hold only its first frame, world 0 keeps its frames
    ring.push(frame(7), reset=xp.asarray([False, True]))
    assert ring.window("short").tolist() == [[5.0, 6.0, 7.0], [70.0, 70.0, 70.0]]
    assert ring.window("long").tolist() == [[3.0, 5.0, 7.0], [70.0, 70.0, 70.0]]


def test_one_world_without_a_batch_dimension_as_the_runtime_keeps_it():
    ring = HistoryRing(np.zeros((ring_size(WINDOWS), 2), dtype=np.float32), WINDOWS, np)
    ring.fill(np.array([1.0, 2.0], dtype=np.float32))
    ring.push(np.array([3.0, 4.0], dtype=np.float32))
    assert ring.window("short").tolist() == [1.0, 2.0, 1.0, 2.0, 3.0, 4.0]


def test_the_env_and_the_runtime_use_this_ring():
    from dhim.deploy.mujoco_runtime import history_ring
    from dhim.deploy.spec import default_spec
    from dhim.envs.config import ObsCfg
    from dhim.envs.lunar_pronk import LunarPronkEnv

    rt = history_ring(45, default_spec()["history"])
    assert isinstance(rt, HistoryRing) and rt.windows == history_windows(ObsCfg()) and rt.buf.shape == (43, 45)
    assert "HistoryRing(" in open(LunarPronkEnv.__init__.__code__.co_filename).read()
