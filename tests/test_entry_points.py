"""The commands: every ``[project.scripts]`` entry point is a ``main`` inside the dhim package,
every scripts/<name>.py is a thin wrapper calling that same ``main`` (no sys.path edits), each
command answers --help, and the one ``key=value`` override syntax of the non-Hydra options."""

from __future__ import annotations

import ast
import contextlib
import importlib
import io
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from dhim.utils.config import ConfigError, parse_overrides

ROOT = Path(__file__).resolve().parents[1]
ENTRY_POINTS: dict[str, str] = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def _target(spec: str):
    mod, _, fn = spec.partition(":")
    return importlib.import_module(mod), fn


def _wrapper_import(path: Path) -> str:
    """'module:main' that scripts/<name>.py imports and calls."""
    tree = ast.parse(path.read_text())
    found = [f"{n.module}:{a.name}" for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names]
    return next(f for f in found if f.endswith(":main"))


def test_every_script_is_a_thin_wrapper_around_its_entry_point():
    scripts = sorted(ROOT.glob("scripts/*.py"))
    assert {f"dhim-{p.stem.replace('_', '-')}" for p in scripts} == set(ENTRY_POINTS)
    for p in scripts:
        spec = ENTRY_POINTS[f"dhim-{p.stem.replace('_', '-')}"]
        assert spec.startswith("dhim.") and _wrapper_import(p) == spec, p.name
        text = p.read_text()
        assert "sys.path" not in text, p.name
        assert len(text.splitlines()) < 20, f"{p.name} is more than a wrapper"
        mod, fn = _target(spec)
        assert callable(getattr(mod, fn)), spec


def test_every_command_lives_in_dhim_cli_under_its_own_name():
    """One home for the commands: ``dhim-<name>`` is ``dhim.cli.<name>:main`` (dashes as
    underscores), and dhim.cli holds no module that is not a command."""
    assert {n: s for n, s in ENTRY_POINTS.items() if s != f"dhim.cli.{n[5:].replace('-', '_')}:main"} == {}
    modules = {p.stem for p in (ROOT / "dhim" / "cli").glob("*.py")} - {"__init__"}
    assert modules == {n[5:].replace("-", "_") for n in ENTRY_POINTS}
    assert not list(ROOT.glob("dhim/*/cli.py"))


#: the Hydra apps (their command line is Hydra's: no argparse --help of ours)
HYDRA_APPS = ("dhim-train", "dhim-imitate")


@pytest.mark.parametrize("name", sorted(n for n in ENTRY_POINTS if n not in HYDRA_APPS))
def test_each_command_answers_help(name):
    mod, fn = _target(ENTRY_POINTS[name])
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as e:
        getattr(mod, fn)(["--help"])
    assert e.value.code == 0 and "usage:" in out.getvalue()


def test_the_train_command_runs_as_script_and_module_main():
    """dhim-train is a Hydra app: --cfg job prints the composed config without training."""
    code = "import sys; from dhim.cli.train import main; sys.argv = ['dhim-train', '--cfg', 'job', 'sim2real=pd']; main()"
    for argv in ([sys.executable, "-c", code], [sys.executable, "scripts/train.py", "--cfg", "job", "sim2real=pd"]):
        r = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
        assert r.returncode == 0, r.stderr[-2000:]
        assert "name: pd" in r.stdout and "variant: dual" in r.stdout


def test_the_imitate_command_composes_the_training_config_and_its_own_group():
    """dhim-imitate is a Hydra app on configs/imitate.yaml: the training config plus ``imitation``."""
    r = subprocess.run([sys.executable, "scripts/imitate.py", "--cfg", "job", "imitation.rounds=2", "sim2real=pd"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "rounds: 2" in r.stdout and "teacher: pronk_fwd" in r.stdout and "name: pd" in r.stdout


def test_overrides_are_one_dotlist_syntax():
    assert parse_overrides(["cone=pyramidal", "iterations=15", "impratio=1e-3", "foot_condim=3",
                            "terrain_collision_classes=[foot,trunk]", "nconmax=null", "use_graph=false"]) == {
        "cone": "pyramidal", "iterations": 15, "impratio": 0.001, "foot_condim": 3,
        "terrain_collision_classes": ["foot", "trunk"], "nconmax": None, "use_graph": False}
    assert parse_overrides(["protocol.start_rows=[0,1]", "protocol.seed=3", "treadmill.mode=twin"]) == {
        "protocol": {"start_rows": [0, 1], "seed": 3}, "treadmill": {"mode": "twin"}}
    assert parse_overrides(None) == {}
    for bad in ("cone", "=3"):
        with pytest.raises(ConfigError, match="expected key=value"):
            parse_overrides([bad])


def test_the_matrix_set_option_uses_it_and_refuses_a_bad_item(capsys):
    from dhim.cli.matrix_eval import main

    with pytest.raises(SystemExit) as e:
        main(["--tension-demo", "--set", "suspension.pulley_friction_n"])
    assert e.value.code == 2 and "--set: expected key=value" in capsys.readouterr().err
    from dhim.matrix.config import load_matrix_cfg

    cfg = load_matrix_cfg(None, parse_overrides(["suspension.pulley_friction_n=0", "protocol.start_rows=[1]"]))
    assert cfg.suspension.pulley_friction_n == 0.0 and cfg.protocol.start_rows == [1]


def test_the_quick_start_commands_are_typed_as_they_run():
    """Each README Quick start command runs as written: an existing script, and no ``[optional]``
    brackets (``reward_check.py [reward=no_phase]`` typed as shown is a Hydra parse error); the
    options it passes are the script's (argparse ones answer in --help)."""
    text = (ROOT / "README.md").read_text()
    block = text.split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    commands = [ln.split("#", 1)[0].strip() for ln in block.splitlines() if ln.startswith("python scripts/")]
    assert len(commands) >= 15
    for cmd in commands:
        assert "[" not in cmd and "]" not in cmd, cmd
        script = cmd.split()[1]
        assert (ROOT / script).is_file(), cmd
        name = Path(script).stem.replace("_", "-")
        if f"dhim-{name}" in HYDRA_APPS:  # Hydra's command line (key=value), composed by other tests
            continue
        mod, fn = _target(ENTRY_POINTS[f"dhim-{name}"])
        out = io.StringIO()
        with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
            getattr(mod, fn)(["--help"])
        for opt in (w for w in cmd.split() if w.startswith("--")):
            assert opt in out.getvalue(), (cmd, opt)
