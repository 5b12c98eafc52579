"""scripts/evaluate.py beyond the plane: a checkpoint trained on the curriculum terrain (the
default) and a terrain preset, end to end on the CPU; bad flags refused before any simulator
is built; and what --matrix passes on to the MATRIX command line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from test_scripts import ROOT, TINY, run

from dhim.eval.metrics import FAIL_COLUMNS
from dhim.terrain.config import TERRAIN_TYPES


@pytest.fixture(scope="session")
def curriculum_run(tmp_path_factory) -> Path:
    """One PPO iteration of 4 envs on the default curriculum terrain (10 x 20 patches)."""
    d = tmp_path_factory.mktemp("run_curriculum") / "run"
    args = [a for a in TINY if not a.startswith("terrain=")] + ["terrain=curriculum"]
    r = run("scripts/train.py", "task=lunar_pronk", *args, "max_iterations=1", f"hydra.run.dir={d}")
    assert "it 1/1" in r.stdout
    ck = torch.load(d / "model_1.pt", weights_only=False)
    assert ck["config"]["terrain"]["kind"] == "curriculum"
    return d


def _cells(out: Path) -> tuple[dict, dict[tuple[str, float], int]]:
    """(overall row, {(terrain type, speed): episodes}) of table1.csv."""
    with open(out / "table1.csv") as f:
        rows = list(csv.DictReader(f))
    overall = [r for r in rows if r["terrain"] == "all"]
    assert len(overall) == 1
    return overall[0], {(r["terrain"], float(r["speed_mps"])): int(r["episodes"]) for r in rows if r["terrain"] != "all"}


def _section(stdout: str, title: str) -> list[str]:
    """The first column of the Markdown table under ``### ...title``."""
    lines = stdout.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("###") and title in line)
    body = []
    for line in lines[i + 4:]:  # title, blank, header, separator
        if not line.startswith("|"):
            break
        body.append(line.split("|")[1].strip())
    return body


def test_evaluate_on_the_curriculum_terrain_covers_all_nine_types(curriculum_run, tmp_path):
    r = run("scripts/evaluate.py", "--checkpoint", str(curriculum_run), "--episodes", "2", "--speeds", "0.3", "0.7",
            "--episode-length-s", "0.5", "--device", "cpu", "--out", str(tmp_path), timeout=300)
    assert "[evaluate] dual" in r.stdout and "36 episodes" in r.stdout  # 2 x 9 types x 2 speeds
    overall, cells = _cells(tmp_path)
    assert int(overall["episodes"]) == 36
    assert cells == {(t, v): 2 for t in TERRAIN_TYPES for v in (0.3, 0.7)}
    assert float(overall["Survival (s)"]) > 0.0 and float(overall["v_z MSE"]) >= 0.0
    assert _section(r.stdout, "by terrain type") == list(TERRAIN_TYPES)
    assert _section(r.stdout, "by speed") == ["0.3", "0.7"]


def test_two_checkpoints_are_compared_on_the_same_episodes(curriculum_run, tmp_path):
    """The same checkpoint twice in one run: every episode is the same, so the paired difference is
    exactly zero; each row's jumps and survival carry their standard error, in the CSV too."""
    ck = str(curriculum_run / "model_1.pt")
    r = run("scripts/evaluate.py", "--checkpoint", ck, ck, "--labels", "a", "b", "--episodes", "2", "--speeds", "0.5",
            "--episode-length-s", "0.5", "--device", "cpu", "--out", str(tmp_path), timeout=300)
    lines = r.stdout.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("### against a, episode by episode"))
    assert lines[i + 2].split("|")[2:4] == [" Jumps/ep. ", " Survival (s) "]
    assert lines[i + 4] == "| b | 0.00 ± 0.00 | 0.00 ± 0.00 |"
    row = next(line for line in lines if line.startswith("| a |"))
    assert row.count(" ± ") >= 2  # survival and jumps at least (no jump: no landing or height error)
    with open(tmp_path / "table1.csv") as f:
        overall = [x for x in csv.DictReader(f) if x["terrain"] == "all"]
    assert [x["label"] for x in overall] == ["a", "b"]
    assert float(overall[0]["Survival (s) SE"]) >= 0.0 and overall[0]["Jumps/ep. SE"] != ""
    # the failed landings by cause: a table of their own (one row per checkpoint) and the CSV's last columns
    assert set(FAIL_COLUMNS) <= set(overall[0]) and list(overall[0])[-len(FAIL_COLUMNS):] == list(FAIL_COLUMNS)
    i = next(k for k, line in enumerate(lines) if line.startswith("### failed landings by cause"))
    assert [c.strip() for c in lines[i + 2].split("|")[2:-1]] == list(FAIL_COLUMNS)
    assert [line.split("|")[1].strip() for line in lines[i + 4:i + 6]] == ["a", "b"]


def test_evaluate_on_a_terrain_preset_with_levels_and_types(curriculum_run, tmp_path):
    # uneven_ground: 4 x 4 patches, columns flat / perlin_flat x 2 / discrete_obstacles
    r = run("scripts/evaluate.py", "--checkpoint", str(curriculum_run / "model_1.pt"), "--labels", "ours",
            "--terrain", "uneven_ground", "--levels", "0", "3", "--types", "discrete_obstacles", "perlin_flat",
            "--episodes", "3", "--speeds", "0.3", "0.5", "--episode-length-s", "0.5", "--device", "cpu",
            "--out", str(tmp_path), timeout=300)
    assert "[evaluate] ours: 12 episodes" in r.stdout
    overall, cells = _cells(tmp_path)
    assert int(overall["episodes"]) == 12
    assert cells == {(t, v): 3 for t in ("discrete_obstacles", "perlin_flat") for v in (0.3, 0.5)}
    assert _section(r.stdout, "by terrain type") == ["discrete_obstacles", "perlin_flat"]
    assert "| ours |" in r.stdout


_BAD_INPUT_DRIVER = r"""
import contextlib, io, json, sys
from dhim.cli.evaluate import main
ck, cases = sys.argv[1], json.loads(sys.argv[2])
out = []
for argv in cases:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            main([a.replace("CKPT", ck) for a in argv])
            code = 0
        except SystemExit as e:
            code = e.code
    out.append([code, err.getvalue()])
print(json.dumps({"results": out, "simulator_imported": "dhim.sim.simulator" in sys.modules}))
"""

BAD = [
    (["--levels", "99"], "--levels 99"),                    # beyond the 10 rows of the curriculum terrain
    (["--levels", "0", "-1"], "--levels"),                  # negative
    (["--terrain", "mare_plains", "--levels", "4"], "rows 0..3"),  # the preset's 4 rows, not the checkpoint's 10
    (["--terrain", "plane", "--levels", "0"], "--levels"),  # a plane has no rows
    (["--episodes", "0"], "--episodes"),
    (["--episodes", "-2"], "--episodes"),
    (["--types", "moon_dust"], "--types"),                  # unknown type
    (["--terrain", "mare_plains", "--types", "crater"], "--types crater"),  # known, but not in the preset
    (["--speeds", "-0.3"], "--speeds"),
    (["--h-cmd", "0"], "--h-cmd"),
    (["--h-cmd", "-0.5"], "--h-cmd"),
    (["--episode-length-s", "0"], "--episode-length-s"),
    (["--terrain", "moon"], "--terrain"),
    (["--sim2real", "dr_typo"], "--sim2real"),
]


def test_bad_flags_are_refused_naming_them_before_any_simulator(curriculum_run):
    cases = [["--checkpoint", "CKPT", "--device", "cpu", *argv] for argv, _ in BAD]
    r = subprocess.run([sys.executable, "-c", _BAD_INPUT_DRIVER, str(curriculum_run), json.dumps(cases)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    for (argv, needle), (code, err) in zip(BAD, res["results"]):
        assert code == 2, (argv, code, err[-500:])
        assert needle in err, (argv, err[-500:])
    assert not res["simulator_imported"]  # every check ran on the checkpoint's config alone


def test_episode_spread_visits_every_column_and_row_pair():
    from dhim.eval.evaluate import spread_episodes

    cols, rows = torch.tensor([4, 5]), torch.arange(10)
    c, r = spread_episodes(torch.arange(20), cols, rows)
    assert {(int(a), int(b)) for a, b in zip(c, r)} == {(a, b) for a in (4, 5) for b in range(10)}


# ------------------------------------------------------------------ --matrix


def _matrix_args(argv: list[str]):
    from dhim.cli.evaluate import build_parser, matrix_argv
    from dhim.cli.matrix_eval import build_parser as matrix_parser

    args, rest = build_parser().parse_known_args(argv)
    return matrix_parser().parse_args(matrix_argv(args, rest))


def test_matrix_gets_every_mapped_flag():
    m = _matrix_args(["--matrix", "--checkpoint", "a", "b", "--labels", "x", "y", "--episodes", "3",
                      "--speeds", "0.5", "--episode-length-s", "2.5", "--h-cmd", "0.55", "--seed", "7",
                      "--device", "cpu", "--out", "o", "--terrain", "crater", "--tables", "III"])
    assert m.checkpoint == ["a", "b"] and m.labels == ["x", "y"]
    assert m.trials == 3 and m.speeds == [0.5] and m.duration == 2.5 and m.h_cmd == 0.55 and m.seed == 7
    assert m.device == "cpu" and m.out == "o" and m.scenes == ["crater"] and m.table2_scene == "crater"
    assert m.tables == ["III"]  # a matrix_eval.py flag passes through


def test_matrix_keeps_its_own_defaults_for_flags_not_given():
    m = _matrix_args(["--matrix", "--checkpoint", "a", "--trials", "2", "--set", "protocol.seed=3"])
    assert m.trials == 2 and m.set == ["protocol.seed=3"]
    # evaluate.py's own defaults (seed 12345, 100 episodes, ...) do not override the MATRIX config
    assert m.seed is None and m.speeds is None and m.duration is None and m.scenes is None and m.h_cmd is None


@pytest.mark.parametrize("argv,needle", [
    (["--types", "crater"], "--types"),
    (["--levels", "0"], "--levels"),
    (["--sim2real", "dr"], "--sim2real"),
    (["--episodes", "3", "--trials", "4"], "--episodes"),             # the same thing twice
    (["--episode-length-s", "5", "--duration", "4"], "--episode-length-s"),
    (["--terrain", "hilly", "--scenes", "crater"], "--terrain"),
])
def test_matrix_refuses_flags_without_a_meaning_there(argv, needle, capsys):
    from dhim.cli.evaluate import main

    with pytest.raises(SystemExit) as e:
        main(["--matrix", "--checkpoint", "a", *argv])
    assert e.value.code == 2
    assert needle in capsys.readouterr().err


def test_matrix_flag_reaches_the_matrix_config():
    """--episodes arrives as the protocol's trials: the MATRIX config's own check refuses 0 trials
    (before anything is built); no --checkpoint is needed with --scripted."""
    from dhim.cli.evaluate import main
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match="trials must be >= 1"):
        main(["--matrix", "--scripted", "zero", "--episodes", "0"])


def test_table_one_counts_jumps_so_that_standing_cannot_pass_for_pronking():
    """Three episodes: one stands the whole 20 s (no jump), two pronk; Table I's survival and
    landing columns alone would not tell them apart, its jump columns do."""
    from dhim.eval.metrics import TABLE_COLUMNS, EpisodeMetrics

    assert "Jumps/ep." in TABLE_COLUMNS and "Jumped (%)" in TABLE_COLUMNS
    m = EpisodeMetrics(3)
    t = torch.tensor
    m.add_episode_ends(t([True, True, True]), {
        "survival_s": t([20.0, 20.0, 12.0]), "time_out": t([1.0, 1.0, 0.0]), "jumps": t([0.0, 12.0, 6.0]),
        "landing_successes": t([0.0, 11.0, 4.0]), "apex_err_sum": t([0.0, 0.36, 0.3]),
        "landings_nose_up": t([0.0, 1.0, 1.0]), "landings_nose_down": t([0.0, 0.0, 1.0]), "landings_rolled": t([0.0, 0.0, 1.0])})
    s = m.summary()
    # the 3 failed landings by cause, per landing (the third episode's second failure was nose down and rolled)
    assert (s["Landed nose up (%)"], s["Landed nose down (%)"], s["Landed rolled (%)"]) == pytest.approx(
        (100.0 * 2 / 18, 100.0 / 18, 100.0 / 18))
    assert s["Jumps/ep."] == pytest.approx(6.0) and s["Jumped (%)"] == pytest.approx(200.0 / 3)
    assert s["Landing SR (%)"] == pytest.approx(100.0 * 15 / 18) and s["Height Err. (m)"] == pytest.approx(0.66 / 18)
    # one standard error over the episodes: a mean's, and the per-jump columns' a ratio's (the delta method)
    assert s["Jumps/ep. SE"] == pytest.approx(6.0 / 3 ** 0.5) and s["Survival (s) SE"] == pytest.approx(8.0 / 3)
    assert s["Height Err. (m) SE"] == pytest.approx((0.0128 / 6) ** 0.5 / 6)  # residuals 0, -0.08, +0.08
    assert s["Landing SR (%) SE"] == pytest.approx(100.0 * (2.0 / 6) ** 0.5 / 6)  # residuals 0, +1, -1
    from dhim.eval.metrics import format_table
    assert "| 6.00 ± 3.46 |" in format_table([("x", s)])
    stand = m.summary(t([True, False, False]))
    assert stand["Survival (s)"] == 20.0 and stand["Jumps/ep."] == 0.0 and stand["Jumped (%)"] == 0.0


@pytest.mark.parametrize("command", ["evaluate", "matrix_eval"])
def test_a_missing_checkpoint_or_a_label_count_is_refused_before_anything_loads(command, tmp_path, capsys):
    import importlib

    main = importlib.import_module(f"dhim.cli.{command}").main
    there = tmp_path / "model_1.pt"
    there.write_bytes(b"")  # exists: the checks come before any loading
    for argv, needle in ([["--checkpoint", str(tmp_path / "nope.pt")], "checkpoint not found: " + str(tmp_path / "nope.pt")],
                         [["--checkpoint", str(there), "--labels", "a", "b"], "--labels needs one label per checkpoint"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2 and needle in capsys.readouterr().err
