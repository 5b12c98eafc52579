"""A wheel works like a checkout: build it, install it (no dependencies: they come from this
test's environment) into a fresh venv, and train one iteration with ``dhim-train`` from a folder
outside the checkout, where neither configs/ nor assets/ exist."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: what a build needs from the checkout (pyproject's readme included)
SOURCES = ("dhim", "configs", "assets", "pyproject.toml", "setup.py", "README.md")
TINY = ["device=cpu", "max_iterations=1", "num_envs=2", "algo.num_steps_per_env=8", "estimator.num_mini_batches=1",
        "algo.algorithm.num_mini_batches=1", "algo.algorithm.num_learning_epochs=1", "estimator.num_epochs=1"]


def _run(argv: list, cwd: Path, env: dict | None = None, timeout: int = 300) -> subprocess.CompletedProcess:
    r = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{argv}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def _build_wheel(tmp: Path) -> Path:
    src = tmp / "src"  # a copy: an in-tree build would leave build/ and *.egg-info in the checkout
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=ignore)
        else:
            shutil.copy2(p, src / name)
    isolation = [] if importlib.util.find_spec("setuptools") is None else ["--no-build-isolation"]
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *isolation, "-w", tmp / "dist", src], cwd=tmp)
    (wheel,) = (tmp / "dist").glob("dhim-*.whl")
    return wheel


def test_a_wheel_installed_in_a_fresh_venv_trains_from_any_folder(tmp_path):
    wheel = _build_wheel(tmp_path)
    names = set(zipfile.ZipFile(wheel).namelist())
    want = {f"dhim/{p.relative_to(ROOT).as_posix()}" for d in ("configs", "assets") for p in (ROOT / d).rglob("*")
            if p.is_file()}
    want |= {p.relative_to(ROOT).as_posix() for p in (ROOT / "dhim").rglob("*.py")}
    assert want <= names, sorted(want - names)[:10]

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    py = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).stdout.strip())
    # the dependencies: this environment's site-packages, after the venv's own (plain path entries:
    # their .pth files, e.g. an editable dhim's finder, are not run)
    parent = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    (site / "_dhim_test_parent_site.pth").write_text("\n".join(parent) + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "-q", "--no-deps", "--no-index", wheel], cwd=tmp_path)

    elsewhere = tmp_path / "elsewhere"  # no configs/, no assets/, no dhim/ here
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DHIM_MJW_HFIELD_FIX")}
    env["PYTHONUNBUFFERED"] = "1"
    where = _run([py, "-c", "import dhim, dhim.paths as p; print(dhim.__file__); print(p.CONFIG_DIR); print(p.DATA_ROOT)"],
                 cwd=elsewhere, env=env).stdout.split()
    assert all(Path(w).resolve().is_relative_to(site.resolve()) for w in where), where
    scripts = py.parent
    r = _run([scripts / "dhim-train", *TINY], cwd=elsewhere, env=env, timeout=600)
    assert "it 1/1" in r.stdout, r.stdout[-2000:]
    assert len(list(elsewhere.glob("runs/*/model_1.pt"))) == 1
    _run([scripts / "dhim-evaluate", "--help"], cwd=elsewhere, env=env)
