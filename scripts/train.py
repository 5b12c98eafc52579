"""Train a lunar pronking policy:  python scripts/train.py task=lunar_pronk [key=value ...]

Sweeps (one run dir each):  python scripts/train.py -m estimator=dual,short_only,long_only reward=phase,no_phase
Resume a stopped run:        python scripts/train.py resume=runs/<run dir>
See README.md for the config groups and keys.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from dhim.config import CONFIG_DIR  # noqa: E402


@hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from dhim.train import train

    hc = HydraConfig.get()
    train(cfg, hc.runtime.output_dir, list(hc.overrides.task))


if __name__ == "__main__":
    main()
