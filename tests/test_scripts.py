"""The user's entry points, end to end on the CPU: train (+ resume, multirun), play, evaluate,
and bad input. Tiny: a few envs, 1-2 iterations."""

from __future__ import annotations

import glob
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
TINY = ["num_envs=4", "terrain=plane", "device=cpu", "save_interval=1",
        "algo.num_steps_per_env=8", "estimator.num_mini_batches=2", "algo.algorithm.num_mini_batches=2"]


def run(*args: str, cwd: Path | None = None, check: bool = True, timeout: int = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1", HYDRA_FULL_ERROR="0")
    r = subprocess.run([sys.executable, *args], cwd=cwd or ROOT, env=env, capture_output=True, text=True,
                       timeout=timeout)
    if check and r.returncode != 0:
        raise AssertionError(f"{args} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("run") / "run"
    r = run("scripts/train.py", "task=lunar_pronk", *TINY, "max_iterations=2", f"hydra.run.dir={d}")
    assert "it 2/2" in r.stdout
    assert "reward phase, " in r.stdout  # the banner names the reward preset
    return d


def test_train_writes_config_events_and_checkpoints(trained):
    assert (trained / "config.yaml").is_file()
    assert (trained / ".hydra" / "overrides.yaml").is_file()  # the command line of a new run
    assert not (trained / "train.log").exists()  # it used to be created, and stay empty
    assert glob.glob(str(trained / "events.out.tfevents.*"))
    assert (trained / "model_1.pt").is_file() and (trained / "model_2.pt").is_file()
    ck = torch.load(trained / "model_2.pt", weights_only=False)
    assert ck["iter"] == 2 and ck["config"]["num_envs"] == 4
    for k in ("actor_state_dict", "critic_state_dict", "optimizer_state_dict"):
        assert k in ck
    # TensorBoard got reward terms, estimator losses and throughput
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(trained))
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"Perf/total_fps", "Loss/est_total", "Loss/surrogate", "Policy/mean_std"} <= tags
    assert any(t.startswith("Loss/mse_") for t in tags)


def _tree(d: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(d)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(d.rglob("*"))}


def test_resume_continues_from_the_next_iteration_with_the_same_config(trained, tmp_path):
    """With the default run dir (the command run from a fresh folder, as in the Quick start): a
    resume writes into the run it continues and leaves its .hydra/ as it was; a refused resume
    writes nothing at all."""
    import shutil

    d, cwd = tmp_path / "resumed", tmp_path / "cwd"
    shutil.copytree(trained, d)
    cwd.mkdir()
    (d / "model_2.pt").unlink()  # "stopped" after iteration 1
    hydra_before = _tree(d / ".hydra")
    r = run(str(ROOT / "scripts/train.py"), f"resume={d}", "max_iterations=3", "device=cpu", cwd=cwd)
    assert "resumed" in r.stdout and "1 iterations done" in r.stdout
    assert "it 2/3" in r.stdout and "it 3/3" in r.stdout and "it 1/3" not in r.stdout
    assert f"run dir {d}" in r.stdout and "reward phase, " in r.stdout
    ck = torch.load(d / "model_3.pt", weights_only=False)
    assert ck["iter"] == 3 and ck["config"]["estimator"]["variant"] == "dual"
    assert not list(cwd.rglob("*")), list(cwd.rglob("*"))  # no new run dir
    assert _tree(d / ".hydra") == hydra_before and not (d / "train.log").exists()
    # a different config on resume is refused, naming the key, and writes nothing
    before = _tree(d)
    r = run(str(ROOT / "scripts/train.py"), f"resume={d}", "estimator=long_only", cwd=cwd, check=False)
    assert r.returncode != 0 and "estimator" in (r.stdout + r.stderr)
    # so is one from a checkpoint file (which would continue in a new run dir)
    r = run(str(ROOT / "scripts/train.py"), f"resume={d / 'model_3.pt'}", "seed=5", cwd=cwd, check=False)
    assert r.returncode != 0 and "seed" in (r.stdout + r.stderr)
    assert _tree(d) == before
    assert not [p for p in cwd.rglob("*") if p.is_file() or any(p.iterdir())], list(cwd.rglob("*"))


def test_a_resume_on_the_curriculum_goes_on_from_the_levels_it_reached(tmp_path):
    """The checkpoint keeps every env's terrain level and column; a resume takes them (before: the levels
    were drawn again from 0..max_init_level, and a GPU fine-tune's behaviour-cloning loss jumped 0.27 -> 0.49
    at its resume, docs/results/2026-12-21_h100_ft_p11)."""
    d = tmp_path / "run"
    tiny = [o for o in TINY if o != "terrain=plane"] + ["num_envs=8", "terrain.num_rows=3", "terrain.num_cols=3"]
    run("scripts/train.py", *tiny, "max_iterations=2", f"log_dir={d}")
    saved = torch.load(d / "model_2.pt", weights_only=False)["terrain_curriculum"]
    assert saved["levels"].shape == (8,) and (saved["num_rows"], saved["num_cols"]) == (3, 3)
    saved["levels"][:] = torch.tensor([2, 2, 2, 2, 2, 2, 1, 0])  # far from the initial draw's levels
    ck = torch.load(d / "model_2.pt", weights_only=False)
    ck["terrain_curriculum"] = saved
    torch.save(ck, d / "model_2.pt")
    r = run("scripts/train.py", f"resume={d}", "max_iterations=3", "device=cpu")
    assert "terrain levels restored (mean level 1.62" in r.stdout, r.stdout[-2000:]
    assert "it 3/3" in r.stdout


def test_multirun_makes_one_run_dir_per_value(tmp_path):
    r = run("scripts/train.py", "-m", "estimator=dual,long_only", *TINY, "max_iterations=1",
            f"hydra.sweep.dir={tmp_path}")
    dirs = sorted(p.name for p in tmp_path.iterdir() if p.is_dir())
    assert len(dirs) == 2, (dirs, r.stdout[-2000:])
    assert any("dual" in x for x in dirs) and any("long_only" in x for x in dirs)
    for x in dirs:
        assert (tmp_path / x / "model_1.pt").is_file()


def strict_json(text: str):
    """json.loads as a strict reader (jq, JavaScript) does it: a bare NaN / Infinity is an error."""
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_strict_json_writes_null_for_what_is_not_a_number():
    import numpy as np

    from dhim.utils import jsonio

    text = jsonio.dumps({"a": float("nan"), "b": [np.float32(np.inf), 1.5], "c": torch.tensor(2.0), "d": np.int64(3)})
    assert strict_json(text) == {"a": None, "b": [None, 1.5], "c": 2.0, "d": 3}
    with pytest.raises(ValueError):
        strict_json(json.dumps({"a": float("nan")}))  # what Python's json writes, and the test's reader refuses


def test_play_writes_video_plot_and_metrics(trained, tmp_path):
    r = run("scripts/play.py", "--checkpoint", str(trained), "--steps", "60", "--num-envs", "2",
            "--device", "cpu", "--out", str(tmp_path))
    png = tmp_path / "estimation.png"
    assert png.is_file() and png.stat().st_size > 10_000
    assert "[play] metrics:" in r.stdout
    # metrics.json (and the printed line) are JSON to a strict reader: no jump, no landing SR: null
    line = strict_json(next(x for x in r.stdout.splitlines() if x.startswith("[play] metrics: "))[16:])
    saved = strict_json((tmp_path / "metrics.json").read_text())
    assert saved == line and saved["steps"] == 60
    if saved["jumps"] == 0:
        assert saved["Landing SR (%)"] is None and saved["Height Err. (m)"] is None
    mp4 = tmp_path / "play.mp4"
    if "video skipped: no offscreen OpenGL" in r.stdout:
        pytest.skip("no offscreen GL on this machine: video not checked (PNG and metrics were)")
    assert mp4.is_file() and mp4.stat().st_size > 1000


def test_plot_training_says_which_panels_have_no_data_yet(trained, tmp_path):
    from dhim.cli.plot_training import PANELS, load_scalars

    r = run("scripts/plot_training.py", "--run", str(trained), "--out", str(tmp_path / "c.png"),
            "--csv", str(tmp_path / "s.csv"))
    assert (tmp_path / "c.png").stat().st_size > 10_000 and (tmp_path / "s.csv").is_file()
    missing = [tag for tag, _ in PANELS if tag not in load_scalars(str(trained))]
    assert missing, "a 2-iteration run has panels without data (no episode ended)"
    line = next(x for x in r.stdout.splitlines() if x.startswith("no data yet"))
    assert f"{len(missing)} of {len(PANELS)} panels" in line and all(f"({t})" in line for t in missing)


def test_evaluate_prints_table_one_for_two_checkpoints(trained, tmp_path):
    r = run("scripts/evaluate.py", "--checkpoint", str(trained / "model_1.pt"), str(trained / "model_2.pt"),
            "--labels", "first", "second", "--episodes", "1", "--speeds", "0.3", "0.7",
            "--episode-length-s", "1.0", "--device", "cpu", "--out", str(tmp_path))
    head = next(line for line in r.stdout.splitlines() if line.startswith("| Method"))
    for col in ("v_z MSE", "v_x MSE", "v_y MSE", "h MSE", "Survival (s)", "Landing SR (%)", "Height Err. (m)"):
        assert col in head
    assert "| first |" in r.stdout and "| second |" in r.stdout
    assert (tmp_path / "table1.csv").is_file() and (tmp_path / "table1.md").is_file()


@pytest.mark.parametrize("args,needle", [
    (["num_env=4"], "num_env"),                        # misspelled top-level key
    (["+task.sim.kpp=3"], "task.sim.kpp"),             # misspelled nested key (past Hydra's struct check)
    (["estimator=dual_horizon"], "dual_horizon"),      # unknown group option
    (["terrain.cell_size_m=-1"], "cell_size_m"),       # out-of-range value
    (["resume=/nonexistent/run"], "/nonexistent/run"),  # missing checkpoint
])
def test_bad_input_fails_at_once_naming_it(args, needle, tmp_path):
    d = tmp_path / "run"
    r = run("scripts/train.py", "num_envs=2", "device=cpu", *args, f"hydra.run.dir={d}", check=False,
            timeout=120)
    assert r.returncode != 0
    assert needle in r.stdout + r.stderr
    assert not d.exists()  # a refused command leaves no run dir behind


def test_the_banner_names_the_reward_preset(tmp_path):
    """reward=paper (the issue: the banner said "reward phase", from reward.gated alone); the
    config.yaml it writes is the paper's reward. With log_dir= everything goes there (.hydra/ too),
    no run dir under runs/ beside it."""
    d, cwd = tmp_path / "run", tmp_path / "cwd"
    cwd.mkdir()
    r = run(str(ROOT / "scripts/train.py"), "reward=paper", *TINY, "max_iterations=0", f"log_dir={d}", cwd=cwd,
            timeout=300)
    assert "reward paper, " in r.stdout and "nothing to do" in r.stdout, r.stdout[-2000:]
    assert (d / ".hydra" / "overrides.yaml").is_file() and not list(cwd.iterdir())
    import yaml

    saved = yaml.safe_load((d / "config.yaml").read_text())
    assert set(saved["reward"]["scales"]) == {"velocity", "regularization", "peak", "takeoff", "flight", "land"}


def test_reward_preset_is_read_from_the_config():
    from dhim.config import build_env_cfg, compose, reward_preset

    def name(*ov):
        return reward_preset(build_env_cfg(compose([*ov, "device=cpu"]), num_envs=1).reward)

    assert name() == "phase" and name("reward=no_phase") == "no_phase" and name("reward=paper") == "paper"
    assert name("reward.gated=false") == "no_phase"  # the same reward is the same preset
    assert name("reward=paper", "reward.w_f=2") == "paper, changed: w_f"
    assert name("reward.scales.peak=20") == "phase, changed: scales.peak"


def test_incompatible_checkpoint_is_refused(tmp_path):
    bad = tmp_path / "model_1.pt"
    torch.save({"foo": 1}, bad)
    r = run("scripts/play.py", "--checkpoint", str(bad), "--device", "cpu", "--no-video", check=False)
    assert r.returncode != 0 and "not a dhim checkpoint" in r.stdout + r.stderr


def test_the_shipped_checkpoint_plays_on_a_fresh_clone(tmp_path):
    """checkpoints/lunar_pronk_dual.pt (the GPU-trained policy, checkpoints/README.md) loads through
    today's migrations and plays: its iteration is the one the README table gives, and the metrics
    line is printed."""
    import re

    ck = torch.load(ROOT / "checkpoints" / "lunar_pronk_dual.pt", map_location="cpu", weights_only=False)
    table = (ROOT / "checkpoints" / "README.md").read_text()
    row = next(line for line in table.splitlines() if line.startswith("| `lunar_pronk_dual.pt`"))
    assert f"| {int(ck['iter'])} |" in row
    r = run("scripts/play.py", "--checkpoint", "checkpoints/lunar_pronk_dual.pt", "--steps", "40",
            "--num-envs", "2", "--device", "cpu", "--terrain", "plane", "--no-video", "--out", str(tmp_path))
    import json
    import math

    m = re.search(r"\[play\] metrics: (.*)", r.stdout)
    assert m, r.stdout[-2000:]
    metrics = json.loads(m.group(1))
    assert metrics["steps"] == 40 and metrics["envs"] == 2
    assert all(math.isfinite(metrics[k]) for k in ("v_z MSE", "v_x MSE", "v_y MSE", "h MSE")), metrics
