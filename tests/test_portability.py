"""The tests pass on any fresh machine: nothing depends on the checkout's path or folder name,
and CI runs the README's test command in a folder named ``dhim``, as a user's clone is."""

from __future__ import annotations

import re
import types
from pathlib import Path

from dhim.utils.sync_check import in_package, is_under

ROOT = Path(__file__).resolve().parents[1]


def _touch(p: Path) -> str:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("")
    return str(p)


def test_package_files_are_told_apart_from_a_venv_inside_a_checkout_named_dhim(tmp_path):
    """A user's clone: <somewhere>/dhim/ with dhim/ (the package) and .venv/ inside. rsl-rl's
    files then lie under .../dhim/.venv/.../site-packages/, which a "/dhim/" substring matches."""
    clone = tmp_path / "dhim"
    pkg = types.SimpleNamespace(__file__=_touch(clone / "dhim" / "__init__.py"))
    ours = _touch(clone / "dhim" / "algo" / "ppo.py")
    rsl = _touch(clone / ".venv" / "lib" / "python3.11" / "site-packages" / "rsl_rl" / "modules" / "normalization.py")
    beside = _touch(tmp_path / "dhim-old" / "dhim" / "algo" / "ppo.py")
    assert "/dhim/" in rsl  # what the old filter matched
    assert in_package(ours, pkg)
    assert not in_package(rsl, pkg)
    assert not in_package(beside, pkg)
    # a package installed into a venv that lies inside its own directory (pip install -e inside
    # dhim/dhim/ is odd, but possible): the site-packages below it are still not the package's
    inner = _touch(clone / "dhim" / ".venv" / "lib" / "python3.11" / "site-packages" / "torch" / "x.py")
    assert not in_package(inner, pkg)
    assert is_under(ours, str(clone)) and not is_under(beside, str(clone))


def _readme_test_command() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"# install, then run the test suite[^\n]*\n([^\n]+)\n", text)
    assert m, "the README's test command (after '# install, then run the test suite') was not found"
    return m.group(1).strip()


def test_ci_runs_the_readme_test_command_in_a_fresh_folder_named_dhim():
    ci = (ROOT / ".ci" / "run").read_text()
    lines = [ln.strip() for ln in ci.splitlines()]
    cmd = _readme_test_command()
    assert cmd in lines, f"the README's test command is not a line of .ci/run: {cmd!r}"
    # the clone/copy goes into a folder named dhim, and the venv and the command run inside it
    assert re.search(r'(git clone|cp -a)[^\n]*"\$work/dhim"', ci), ci
    cd = lines.index('cd "$work/dhim"')
    assert cd < lines.index("python3 -m venv .venv") < lines.index(cmd)
