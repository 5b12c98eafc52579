"""The training loop where it meets the world: one iteration on the curriculum terrain through
dhim.train (in process), the one-time warning when worlds overflow the contact buffers, old
checkpoints (with the algo group's dead keys) still loading, and two ranks (gloo, CPU
processes) stopping at the same iteration when only one of them gets SIGTERM."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import torch

from dhim.config import compose

ROOT = Path(__file__).resolve().parents[1]
TINY = ["device=cpu", "algo.num_steps_per_env=8", "estimator.num_mini_batches=2", "algo.algorithm.num_mini_batches=2",
        "algo.algorithm.num_learning_epochs=1", "estimator.num_epochs=1"]


def test_one_iteration_on_the_curriculum_terrain_through_dhim_train(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from dhim.inference import load_policy
    from dhim.train import config_for_resume, train

    run = tmp_path / "run"
    cfg = compose(["terrain=curriculum", "num_envs=4", "max_iterations=1", *TINY, f"log_dir={run}"])
    handlers = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    runner = train(cfg, str(tmp_path / "hydra"))
    assert runner.current_learning_iteration == 1 and runner.env.curriculum is not None
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == handlers  # given back
    ck = torch.load(run / "model_1.pt", weights_only=False)
    assert ck["iter"] == 1 and ck["env_cfg"]["terrain"]["kind"] == "curriculum"
    assert "max_iterations" not in ck["config"]["algo"]  # the dead keys are gone from the group
    ea = EventAccumulator(str(run))
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"Terrain/mean_level", "Sim/reset_overflow_worlds", "Sim/reset_overflow_rows_worlds",
            "Loss/surrogate", "Loss/est_total"} <= tags
    assert all(torch.isfinite(torch.tensor(e.value)) for e in ea.Scalars("Loss/surrogate"))
    # a checkpoint written before the dead keys were removed still loads and resumes
    ck["config"]["algo"].update(max_iterations=6000, save_interval=100)
    old = tmp_path / "old" / "model_1.pt"
    old.parent.mkdir()
    torch.save(ck, old)
    resumed = config_for_resume(compose([f"resume={old}", "max_iterations=2"]), str(old), ["max_iterations=2"])
    assert resumed.max_iterations == 2 and resumed.algo.max_iterations == 6000
    pol = load_policy(str(old), device="cpu", num_envs=2)
    assert pol.iteration == 1


def test_training_warns_once_with_the_counts_when_worlds_overflow_the_buffers():
    from dhim.config import build_env_cfg
    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.train import make_runner

    # 16 rows per world: the 12 friction-loss rows and one foot contact (6 rows) do not fit
    torch.manual_seed(0)
    # (a world reset after an overflow falls ~6 steps from its spawn height before it touches again)
    tiny = [o if not o.startswith("algo.num_steps_per_env") else "algo.num_steps_per_env=16" for o in TINY]
    cfg = compose(["terrain=plane", "num_envs=2", *tiny, "task.sim.njmax=16"])
    env = LunarPronkEnv(build_env_cfg(cfg), device="cpu", episode_extras="accumulate")
    runner = make_runner(cfg, env, log_dir=None)
    per_iteration = []
    pop = env.pop_episode_stats

    def pop_and_keep():  # what the runner logs each iteration, kept for the test
        per_iteration.append(pop())
        return per_iteration[-1]

    env.pop_episode_stats = pop_and_keep
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        runner.learn(3)
    counts = [int(ep["reset_overflow_worlds"]) for ep in per_iteration]
    assert len(counts) == 3 and all(c > 0 for c in counts), counts  # overflows in every iteration ...
    ours = [w for w in caught if "overflowed mujoco-warp's buffers" in str(w.message)]
    assert len(ours) == 1, [str(w.message) for w in caught]  # ... one warning
    msg = str(ours[0].message)
    n = counts[0]
    assert f"iteration 1: {n} world(s) overflowed" in msg and f"({n} past njmax=16 constraint rows" in msg
    assert "task.sim.njmax" in msg and "task.sim.nconmax" in msg
    assert per_iteration[0]["reset_overflow_rows_worlds"] == n and per_iteration[0]["reset_overflow_pool_worlds"] == 0


# ------------------------------------------------------------------ several ranks
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sigterm_to_one_rank_stops_both_ranks_at_the_same_iteration(tmp_path):
    run = tmp_path / "run"
    base = dict(os.environ, PYTHONUNBUFFERED="1", CUDA_VISIBLE_DEVICES="", WORLD_SIZE="2",
                MASTER_ADDR="127.0.0.1", MASTER_PORT=str(_free_port()), OMP_NUM_THREADS="1")
    base["PYTHONPATH"] = str(ROOT) + os.pathsep + base.get("PYTHONPATH", "")
    args = [sys.executable, "scripts/train.py", "task=lunar_pronk", "terrain=plane", "num_envs=2", *TINY,
            "max_iterations=10000", "save_interval=10000", f"log_dir={run}"]
    logs = [tmp_path / f"rank{r}.log" for r in range(2)]
    procs = []
    try:
        for r in range(2):
            with open(logs[r], "w") as f:
                procs.append(subprocess.Popen([*args, f"hydra.run.dir={tmp_path / f'h{r}'}"], cwd=ROOT, stdout=f,
                                              stderr=subprocess.STDOUT,
                                              env=dict(base, RANK=str(r), LOCAL_RANK=str(r))))
        deadline = time.monotonic() + 180
        while "it 3/" not in logs[0].read_text():  # both ranks are in the loop (they all-reduce every update)
            assert all(p.poll() is None for p in procs), logs[0].read_text()[-3000:] + logs[1].read_text()[-3000:]
            assert time.monotonic() < deadline, "training did not get going"
            time.sleep(0.2)
        procs[1].send_signal(signal.SIGTERM)  # rank 1 only
        for p in procs:
            p.wait(timeout=120)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    out = [log.read_text() for log in logs]
    assert [p.returncode for p in procs] == [0, 0], out[0][-3000:] + out[1][-3000:]
    stops = [re.findall(r"\[dhim\] rank (\d): (.*?): stopped after iteration (\d+)", o) for o in out]
    assert [len(s) for s in stops] == [1, 1], out
    (r0, why0, it0), (r1, why1, it1) = stops[0][0], stops[1][0]
    assert (r0, r1) == ("0", "1") and why1 == "stop requested" and why0 == "another rank stopped"
    assert it0 == it1 and int(it0) >= 3
    saved = sorted(p.name for p in run.glob("model_*.pt"))
    assert saved == [f"model_{it0}.pt"]  # rank 0 saved at the common stop, rank 1 wrote none
    assert torch.load(run / saved[0], weights_only=False)["iter"] == int(it0)
