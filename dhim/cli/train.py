"""Train a lunar pronking policy:  dhim-train task=lunar_pronk [key=value ...]
(or python scripts/train.py ..., the same command line)

Sweeps (one run dir each):  dhim-train -m estimator=dual,short_only,long_only reward=phase,no_phase
Resume a stopped run:        dhim-train resume=runs/<run dir>
The config groups and keys: docs/configuration.md.
"""

from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dhim.config import CONFIG_DIR


@hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from dhim.train import train

    hc = HydraConfig.get()
    train(cfg, hc.runtime.output_dir, list(hc.overrides.task))


if __name__ == "__main__":
    main()
