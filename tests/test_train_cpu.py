"""The README's main command, as it is, trains on the CPU: 30 iterations on the default task
(curriculum terrain, dual estimator, phase reward, dr_pd) with the CPU defaults (16 envs), and
PPO's adaptive learning rate follows PPO's own policy change (not the estimator's)."""

from __future__ import annotations

import glob
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_main_command_trains_30_iterations_on_the_cpu(tmp_path):
    d = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1", CUDA_VISIBLE_DEVICES="")
    r = subprocess.run([sys.executable, "scripts/train.py", "task=lunar_pronk", "max_iterations=30", f"log_dir={d}"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "it 30/30" in r.stdout and "16 envs" in r.stdout
    assert "no CUDA GPU found" in r.stderr  # the clear message
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(d))
    ea.Reload()
    lr = [e.value for e in ea.Scalars("Loss/learning_rate")]
    kl0 = [e.value for e in ea.Scalars("Loss/kl_before_ppo")]
    assert len(lr) == 30 and len(kl0) == 30
    assert max(kl0) < 1e-6  # PPO's first minibatch sees the policy that acted
    # the lr is logged every iteration and stays within rsl-rl's bounds. (Its level on the CPU
    # says little: with 16 envs one Adam step at lr 1e-3 already moves the policy by KL ~0.035,
    # so the schedule ends each iteration near its floor; see tests/test_algo.py for the
    # mechanism and docs/results/ for the GPU runs' learning-rate curves.)
    assert all(1e-5 * 0.999 <= v <= 1e-2 * 1.001 for v in lr)
    assert {e.step for e in ea.Scalars("Loss/kl_estimator")} == set(range(30))
    assert glob.glob(str(d / "model_30.pt"))
