"""Imitate the scripted pronk (DAgger):  dhim-imitate [key=value ...]
(or python scripts/imitate.py ..., the same command line)

  dhim-imitate                                   # pronk_fwd -> the default actor; CPU: 64 worlds, 18-33 min
  dhim-imitate device=cuda imitation.rounds=30  # on a GPU: num_envs=auto is 500 worlds, ~7 s a round (the shipped one)
  dhim-imitate imitation.teacher_only=true       # only the teacher's table in the collection env
  dhim-train init=runs/<imitation run dir>       # then PPO fine-tunes it (a new run)
The keys: docs/imitation.md (the imitation group) and docs/configuration.md (the rest, as train).
"""

from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dhim.config import CONFIG_DIR


@hydra.main(config_path=str(CONFIG_DIR), config_name="imitate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from dhim.imitate import imitate

    imitate(cfg, HydraConfig.get().runtime.output_dir)


if __name__ == "__main__":
    main()
