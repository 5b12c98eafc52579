"""Train a lunar pronking policy:  dhim-train task=lunar_pronk [key=value ...]
(or python scripts/train.py ..., the same command line)

Sweeps (one run dir each):  dhim-train -m estimator=dual,short_only,long_only reward=phase,no_phase
Resume a stopped run:        dhim-train resume=runs/<run dir>
The config groups and keys: docs/configuration.md.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dhim.config import CONFIG_DIR


@hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from dhim.train import train

    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    try:
        train(cfg, str(out), list(hc.overrides.task))
    except BaseException:
        if not (cfg.resume and Path(str(cfg.resume)).resolve() == out.resolve()):  # never the continued run's
            _remove_if_stray(out, hc.output_subdir)
        raise


def _remove_if_stray(run_dir: Path, hydra_subdir: str | None) -> None:
    """A command refused before it trained (a bad value, a resume that conflicts with its
    checkpoint, a missing checkpoint) leaves no run dir behind: Hydra made ``run_dir`` (and wrote
    its ``.hydra/``) before the job ran; if that is all there is, it goes."""
    if not run_dir.is_dir() or any(p.name != hydra_subdir for p in run_dir.iterdir()):
        return
    if hydra_subdir is not None:
        shutil.rmtree(run_dir / hydra_subdir, ignore_errors=True)
    try:
        run_dir.rmdir()
    except OSError:  # something appeared meanwhile: keep it
        pass


if __name__ == "__main__":
    main()
