"""The rsl-rl 5.5 extension: actor on [o_t, z_t], PPO that trains the estimator, export.

How the estimator config reaches rsl-rl: the train script takes the runner dict of
``configs/algo/ppo.yaml`` and the chosen ``configs/estimator/<variant>.yaml`` and calls
``apply_estimator_cfg(runner_cfg, estimator_cfg)``, which puts the (validated, completed)
estimator config in ``actor.estimator`` — its one place: ``DHPPO`` reads it from the actor —
or, for ``none``, makes the actor rsl-rl's plain ``MLPModel``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from dhim.estimator import EstimatorCfg
from dhim.utils.config import ConfigError, from_dict, to_dict

PLAIN_ACTOR_CLASS = "rsl_rl.models:MLPModel"
DH_ACTOR_CLASS = "dhim.algo.actor:DHActorModel"
DH_ALGORITHM_CLASS = "dhim.algo.ppo:DHPPO"
_DH_ACTOR_ONLY_KEYS = ("estimator", "short_hist_group", "long_hist_group")
ALGORITHM_ESTIMATOR_GONE = (
    "algorithm.estimator: the estimator config has one place, actor.estimator (the algorithm reads it "
    "from the actor; dhim.algo.apply_estimator_cfg puts it there): remove algorithm.estimator")


def apply_estimator_cfg(runner_cfg: Mapping[str, Any], estimator: Mapping[str, Any] | EstimatorCfg) -> dict:
    """A copy of the rsl-rl runner dict with the estimator config put where rsl-rl passes it on.

    - ``actor.estimator`` ← the full estimator config (every field); the algorithm (DHPPO) reads
      it from the actor, so there is no second copy to disagree with;
    - variant ``none``: ``actor.class_name`` ← rsl-rl's ``MLPModel`` and the DH-only actor keys
      are dropped; variant ≠ ``none`` with a plain actor class: it becomes ``DHActorModel``.

    A runner dict with ``algorithm.estimator`` (the layout before the estimator config had one
    place; dhim.checkpoint migrates saved configs) is refused, naming the key.
    """
    cfg = copy.deepcopy(dict(runner_cfg))
    est = estimator if isinstance(estimator, EstimatorCfg) else from_dict(EstimatorCfg, estimator, "estimator")
    est_dict = to_dict(est)
    if "actor" not in cfg or "algorithm" not in cfg:
        raise ConfigError("runner config needs 'actor' and 'algorithm' sections")
    if "estimator" in cfg["algorithm"]:
        raise ConfigError(ALGORITHM_ESTIMATOR_GONE)
    actor = dict(cfg["actor"])
    if est.enabled:
        if actor.get("class_name") in ("MLPModel", PLAIN_ACTOR_CLASS, "rsl_rl.models.MLPModel"):
            actor["class_name"] = DH_ACTOR_CLASS
        actor["estimator"] = est_dict
    else:
        actor["class_name"] = PLAIN_ACTOR_CLASS
        for key in _DH_ACTOR_ONLY_KEYS:
            actor.pop(key, None)
    cfg["actor"] = actor
    return cfg


__all__ = ["ALGORITHM_ESTIMATOR_GONE", "DH_ACTOR_CLASS", "DH_ALGORITHM_CLASS", "PLAIN_ACTOR_CLASS",
           "apply_estimator_cfg"]
