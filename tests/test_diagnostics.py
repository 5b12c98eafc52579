"""The diagnostic commands (dhim/cli/blowup_probe.py, dhim/cli/contact_budget.py) on the CPU,
through the Simulator's public diagnostics (observe_substeps, active_contacts,
default_buffer_sizes): the probe's replay of a recorded step reproduces it exactly, the budget
tool counts every substep and reports the default sizing rule."""

from __future__ import annotations

from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke_checkpoint_a4aded8.pt"


def test_the_blowup_probe_replays_a_policy_step_exactly(tmp_path, capsys):
    from dhim.cli.blowup_probe import main

    save = tmp_path / "events.pt"
    # --thr 0: every world's first step counts as an event, so the replay path runs
    assert main(["--checkpoint", str(SMOKE), "--num-envs", "2", "--steps", "2", "--terrain", "plane", "--thr", "0",
                 "--max-events", "1", "--save", str(save)]) == 0
    out = capsys.readouterr().out
    assert "=== t=0 world 0" in out and out.count("  substep ") == 4  # decimation substeps, replayed
    assert "max|qpos diff| 0 " in out or "max|qpos diff| 0\n" in out  # the recorded state, ctrl and forces
    assert "C engine, same step: finite True" in out
    assert "2 worlds x 2 steps = 4 world-steps" in out
    blob = torch.load(save, weights_only=False)
    assert len(blob["events"]) == 1 and {"qpos", "qvel", "ctrl", "xfrc", "t", "world"} <= set(blob["events"][0])


def test_the_blowup_probe_runs_random_actions_without_a_checkpoint(capsys):
    from dhim.cli.blowup_probe import main

    assert main(["--num-envs", "2", "--steps", "2", "--terrain", "plane", "--quiet",
                 "--set", "task.sim.iterations=20"]) == 0
    out = capsys.readouterr().out
    assert "'iterations': 20" in out and "random actions N(0, 1)" in out and "non-finite: 0" in out


def test_the_contact_budget_counts_every_substep_and_reports_the_default_sizes():
    from dhim.cli.contact_budget import run
    from dhim.sim.config import SimCfg
    from dhim.sim.simulator import Simulator

    r = run("drop", worlds_per_col=1, seconds=0.3, seed=1)
    assert r["worlds"] == 20 and r["steps"] == 15 and set(r["by_type_max_contacts_rows"]) >= {"crater", "pure_flat"}
    plain = Simulator(SimCfg(), nworld=1, device="cpu")
    assert r["sized_nconmax_njmax"] == [plain.nconmax, plain.njmax]  # the rule, not the run's 200 / 1000
    assert r["overflow"] == {} and 0 < r["max_rows"] < 1000
    assert r["max_contacts"] >= r["max_contacts_rows_no_trunk_thigh_contact"][0]
