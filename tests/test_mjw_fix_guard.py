"""mujoco-warp's heightfield fix (dhim/sim/mjw_fixes.py) cannot lapse silently: an unreadable or
changed source is a warning at import, never a crash; ``apply()`` after mujoco-warp kernels were
built fails; training refuses a heightfield without the fix unless the user opts out; and whether
the fix was on is in the checkpoint, config.yaml and TensorBoard."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

from dhim.config import compose
from dhim.sim import mjw_fixes
from dhim.sim import simulator as simulator_module

ROOT = Path(__file__).resolve().parents[1]
TINY = ["device=cpu", "terrain=plane", "num_envs=2", "max_iterations=1", "algo.num_steps_per_env=8",
        "estimator.num_mini_batches=1", "algo.algorithm.num_mini_batches=1", "algo.algorithm.num_learning_epochs=1",
        "estimator.num_epochs=1"]


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    e = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]), **env}
    e.pop("DHIM_MJW_HFIELD_FIX", None)
    e.update(env)
    r = subprocess.run([sys.executable, "-W", "always", "-c", textwrap.dedent(code)], cwd=ROOT, env=e,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def _last_json(r: subprocess.CompletedProcess) -> dict:
    return json.loads([ln for ln in r.stdout.splitlines() if ln.startswith("{")][-1])


def test_the_fix_is_applied_and_says_which_sources_it_matched():
    st = simulator_module.MJW_HFIELD_FIX_STATUS
    assert st is mjw_fixes.STATUS and st.applied and simulator_module.MJW_HFIELD_FIX
    assert st.matched_sources in mjw_fixes.KNOWN_SOURCES and st.mujoco_warp_version == mjw_fixes.mujoco_warp_version()
    assert mjw_fixes.apply() is True  # idempotent


def test_the_docstring_names_the_four_rebound_call_sites():
    """The call sites the fix changes are the ones in mujoco-warp's source (4 in 3 functions)."""
    import inspect
    import re

    from mujoco_warp._src import collision_gjk

    src = inspect.getsource(collision_gjk)
    per_function: dict[str, int] = {}
    current = None
    for line in src.splitlines():
        m = re.match(r"def (\w+)\(", line)
        if m:
            current = m.group(1)
        elif "_tri_affine_coord(" in line and current is not None:
            per_function[current] = per_function.get(current, 0) + 1
    per_function.pop("_tri_affine_coord", None)
    assert per_function == {"_tri_point_intersect": 1, "_epa_witness": 2, "_inflate": 1}
    assert tuple(sorted(per_function)) == tuple(sorted(mjw_fixes.CALLERS))
    doc = mjw_fixes.__doc__
    assert "4 call sites in 3 functions" in doc and all(f"``{f}``" in doc for f in per_function)


@pytest.mark.parametrize("break_it", ["del collision_gjk._inflate",
                                      "collision_gjk._epa_witness = collision_gjk._tri_point_intersect"])
def test_an_unknown_or_unreadable_source_warns_at_import_and_never_raises(break_it):
    """A release that renames a function (getattr fails) or changes one: importing dhim's
    simulator warns and records the refusal (before: an AttributeError at import)."""
    r = _python(f"""
        import json, warnings
        from mujoco_warp._src import collision_gjk
        {break_it}
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            from dhim.sim import simulator
        st = simulator.MJW_HFIELD_FIX_STATUS
        print(json.dumps({{"status": st.as_dict(), "fix": simulator.MJW_HFIELD_FIX,
                           "warnings": [str(x.message) for x in w if "NOT applied" in str(x.message)]}}))
        """)
    out = _last_json(r)
    assert out["status"]["state"] == "refused" and out["fix"] is False
    assert len(out["warnings"]) == 1 and "allow_unfixed_hfield" in out["warnings"][0]
    assert ("_inflate" if "del" in break_it else "_epa_witness") in out["status"]["reason"]


def test_apply_fails_when_mujoco_warp_kernels_were_built_before_it():
    r = _python("""
        import json, warnings
        import mujoco, mujoco_warp as mjw
        mjm = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><body><freejoint/><geom type='sphere' size='0.1'/></body></worldbody></mujoco>")
        m, d = mjw.put_model(mjm), mjw.make_data(mjm, nworld=1)
        mjw.kinematics(m, d)  # mujoco-warp's kernels are built (or loaded from the cache) here
        from dhim.sim import mjw_fixes
        try:
            mjw_fixes.apply()
            raised = None
        except mjw_fixes.FixTooLate as e:
            raised = str(e)
        from mujoco_warp._src import collision_gjk
        with warnings.catch_warnings(record=True):
            from dhim.sim import simulator  # the import still works, and records the refusal
        print(json.dumps({"raised": raised, "state": simulator.MJW_HFIELD_FIX_STATUS.state,
                          "rebound": collision_gjk._tri_affine_coord is mjw_fixes.tri_affine_coord_local}))
        """)
    out = _last_json(r)
    assert out["raised"] and "already built" in out["raised"] and "mujoco_warp._src.smooth" in out["raised"]
    assert out["state"] == "refused" and out["rebound"] is False


def _refused(version: str = "9.9.9") -> mjw_fixes.FixStatus:
    return mjw_fixes.FixStatus("refused", "mujoco-warp 9.9.9's _inflate differ from ...", version)


def test_training_refuses_a_heightfield_without_the_fix(tmp_path, monkeypatch):
    from dhim.train import train

    monkeypatch.setattr(mjw_fixes, "STATUS", _refused())
    cfg = compose([*[o for o in TINY if o != "terrain=plane"], "terrain=curriculum", f"log_dir={tmp_path / 'run'}"])
    with pytest.raises(mjw_fixes.UnfixedHeightfield) as e:
        train(cfg, str(tmp_path / "hydra"))
    msg = str(e.value)
    assert "9.9.9" in msg and "allow_unfixed_hfield=true" in msg and "DHIM_MJW_HFIELD_FIX=0" in msg
    assert "pip install 'mujoco-warp>=4.0,<4.2'" in msg
    assert not (tmp_path / "run").exists()  # refused before anything was written
    # the explicit opt-outs: the config key, or the environment variable (state "disabled")
    with pytest.warns(RuntimeWarning, match="WITHOUT dhim's mujoco-warp fix"):
        assert mjw_fixes.require(True, has_heightfield=True, status=_refused()).state == "refused"
    disabled = mjw_fixes.FixStatus("disabled", "DHIM_MJW_HFIELD_FIX=0", "9.9.9")
    with pytest.warns(RuntimeWarning, match="WITHOUT"):
        mjw_fixes.require(False, has_heightfield=True, status=disabled)
    assert mjw_fixes.require(False, has_heightfield=False, status=_refused()).state == "refused"  # a plane


def test_the_evaluation_warning_names_the_state_and_only_on_a_heightfield():
    for st in (_refused(), mjw_fixes.FixStatus("disabled", "DHIM_MJW_HFIELD_FIX=0: mujoco-warp left as it is", "9.9.9")):
        line = mjw_fixes.unfixed_warning(True, status=st)
        assert "\n" not in line and st.describe() in line and "cannot be trusted" in line, line
    assert mjw_fixes.unfixed_warning(False, status=_refused()) is None  # a plane: no heightfield contacts
    assert mjw_fixes.unfixed_warning(True, status=simulator_module.MJW_HFIELD_FIX_STATUS) is None  # applied


@pytest.mark.parametrize("kind", ["random", "plane"])
def test_evaluate_says_once_on_stderr_when_the_fix_is_off_and_goes_on(kind, tmp_path, monkeypatch, capsys):
    """Two checkpoints, one warning line (before any simulation), then the evaluation as usual."""
    import dhim.eval.evaluate as ev
    from dhim.cli.evaluate import main

    monkeypatch.setattr(mjw_fixes, "STATUS", _refused())
    monkeypatch.setattr(ev, "plan_evaluation", lambda c, spec: ev.EvalPlan(
        types=["flat"] if kind != "plane" else ["plane"], num_rows=4 if kind != "plane" else None, num_envs=1))
    ran = []

    def evaluate_checkpoint(c, spec):
        ran.append(c)
        return {"variant": "dual", "path": c, "episodes": 1}

    monkeypatch.setattr(ev, "evaluate_checkpoint", evaluate_checkpoint)
    monkeypatch.setattr(ev, "write_tables", lambda results, out: "| table |")
    cks = [tmp_path / "a.pt", tmp_path / "b.pt"]
    for c in cks:
        c.write_bytes(b"")
    assert main(["--checkpoint", *map(str, cks), "--device", "cpu"]) == 0
    out = capsys.readouterr()
    warned = [ln for ln in out.err.splitlines() if "WARNING" in ln]
    assert len(ran) == 2 and "| table |" in out.out
    if kind == "plane":
        assert warned == []
    else:
        assert len(warned) == 1 and _refused().describe() in warned[0] and "cannot be trusted" in warned[0]
        assert "WARNING" not in out.out


@pytest.mark.parametrize("kind", ["random", "plane"])
def test_play_says_on_stderr_when_the_fix_is_off(kind, tmp_path, monkeypatch, capsys):
    import types

    import dhim.inference
    from dhim.cli.play import main

    class Replayed(Exception):  # the replay started: the warning, if any, came before it
        pass

    class Commands:
        @property
        def h_cmd_range_m(self):
            raise Replayed

    env = types.SimpleNamespace(cfg=types.SimpleNamespace(terrain=types.SimpleNamespace(kind=kind), commands=Commands()))
    monkeypatch.setattr(mjw_fixes, "STATUS", _refused())
    monkeypatch.setattr(dhim.inference, "load_policy", lambda *a, **k: types.SimpleNamespace(env=env))
    ck = tmp_path / "a.pt"
    ck.write_bytes(b"")
    with pytest.raises(Replayed):
        main(["--checkpoint", str(ck), "--no-video", "--out", str(tmp_path / "out")])
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "WARNING" in ln]
    assert warned == ([] if kind == "plane" else [mjw_fixes.unfixed_warning(True, _refused())])


def test_whether_the_fix_was_on_is_in_the_checkpoint_config_yaml_and_tensorboard(tmp_path, monkeypatch):
    """A run with the fix refused and the opt-out given records "refused" everywhere (a plane, so
    it trains in seconds; what is recorded is the process's state, whatever the terrain)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from dhim.train import fix_from_config_yaml, train

    monkeypatch.setattr(mjw_fixes, "STATUS", _refused())
    run = tmp_path / "run"
    train(compose([*TINY, "allow_unfixed_hfield=true", f"log_dir={run}"]), str(tmp_path / "hydra"))
    ck = torch.load(run / "model_1.pt", weights_only=False)
    assert ck["mjw_hfield_fix"]["state"] == "refused" and ck["mjw_hfield_fix"]["applied"] is False
    assert ck["mjw_hfield_fix"]["mujoco_warp_version"] == "9.9.9" and ck["config"]["allow_unfixed_hfield"] is True
    text = (run / "config.yaml").read_text()
    assert fix_from_config_yaml(text) == ck["mjw_hfield_fix"]
    ea = EventAccumulator(str(run), size_guidance={"tensors": 0})
    ea.Reload()
    assert [e.value for e in ea.Scalars("Sim/mjw_hfield_fix")] == [0.0]
    assert "Sim/mjw_hfield_fix/text_summary" in ea.Tags()["tensors"]
    # and the real state of this process, as a fresh runner records it
    monkeypatch.setattr(mjw_fixes, "STATUS", simulator_module.MJW_HFIELD_FIX_STATUS)
    run2 = tmp_path / "run2"
    train(compose([*TINY, f"log_dir={run2}"]), str(tmp_path / "hydra2"))
    ck2 = torch.load(run2 / "model_1.pt", weights_only=False)
    assert ck2["mjw_hfield_fix"]["applied"] is True and fix_from_config_yaml((run2 / "config.yaml").read_text())["applied"]


def test_the_upstream_report_carries_its_standalone_repro():
    """docs/upstream: the repro imports no dhim (mujoco + mujoco_warp only), and the report pastes
    it verbatim (a maintainer reads one page)."""
    import ast

    script = (ROOT / "docs" / "upstream" / "hfield_witness_repro.py").read_text()
    report = (ROOT / "docs" / "upstream" / "mujoco_warp_hfield_witness.md").read_text()
    imported = set()
    for node in ast.walk(ast.parse(script)):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "argparse", "importlib", "mujoco", "mujoco_warp", "numpy", "warp"}, imported
    assert f"```python\n{script}```" in report
    for cited in ("#1546", "#1613", "_tri_affine_coord", "_epa_witness", "_inflate", "4.0.0", "4.1.0"):
        assert cited in report, cited
