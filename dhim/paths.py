"""Where dhim's data lives: ``configs/`` (Hydra) and ``assets/`` (the A1 MJCF).

In a checkout (and an editable install) they sit beside the package, at the repository's root;
a wheel (``pip install .``, ``pip install dhim-*.whl``) ships them inside the package as
``dhim/configs`` and ``dhim/assets`` (setup.py maps them there).
Both layouts resolve here, so every command works the same from any folder.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """``dhim/<name>`` when installed from a wheel, else ``<checkout>/<name>``."""
    installed = PACKAGE_DIR / name
    return installed if installed.is_dir() else PACKAGE_DIR.parent / name


#: the Hydra config tree (configs/config.yaml and its groups)
CONFIG_DIR = data_dir("configs")
#: what relative asset paths (``task.sim.robot_xml = "assets/a1/a1.xml"``) are relative to: the
#: repository's root in a checkout, the package's directory in a wheel
DATA_ROOT = data_dir("assets").parent
