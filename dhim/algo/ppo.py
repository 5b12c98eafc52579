"""PPO that also trains the dual-horizon estimator (SPEC §5).

Selected in the runner dict by ``algorithm.class_name: "dhim.algo.ppo:DHPPO"``; rsl-rl passes
the other ``algorithm`` keys to the constructor. The estimator config is the actor's
(``actor.estimator``, ``DHActorModel.estimator_cfg``): its one place.

What it changes relative to rsl-rl's PPO:

- ``self.optimizer`` (PPO's) is rebuilt without the estimator's parameters, which get their
  own Adam (``self.estimator_optimizer``, lr ``estimator.learning_rate``, not KL-adapted).
- ``update()`` runs PPO's update first, on the policy that collected the rollout (estimator +
  MLP exactly as they acted), then trains the estimator on the same rollout (PPO's
  ``storage.clear()`` only rewinds the write cursor; the tensors stay until the next rollout).
  Why this order: the actor reads z_t, so an estimator step changes the policy. Trained first,
  it moved the policy by KL 0.057 (measured) before PPO's first minibatch, so the adaptive
  schedule saw KL > 2 × desired_kl in every minibatch, read the estimator's change as its own
  and pinned the learning rate at rsl-rl's floor (1e-5). Trained after, the stored action
  distribution is exactly the current policy's at PPO's first minibatch (KL 0), and the KL the
  schedule sees is PPO's own change. The estimator's step then moves the next rollout's
  policy, as rsl-rl's observation normalizer update (at the end of PPO's update) already
  does; the next rollout records its distribution afresh, so PPO's ratio stays exact.
  Estimator ``.grad`` are set to None after its update, so PPO's gradient clipping over
  ``actor.parameters()`` and its multi-GPU reduction never see them.
- Logged KLs (``Loss/kl_*``, mean over the rollout): ``kl_before_ppo`` (stored vs current
  policy right before PPO's first minibatch: 0 by construction), ``kl_ppo`` (the change PPO's
  update made) and ``kl_estimator`` (the change the estimator's update made to the actions).
- The returned loss dict adds ``est_reg``, ``est_nce_short`` / ``est_nce_long`` (the branches
  present), ``est_total``, ``est_valid_short`` / ``est_valid_long`` (fraction of samples whose
  future frame lies in the rollout and the episode), and ``mse_vx``, ``mse_vy``, ``mse_vz``,
  ``mse_h``: the MSE of the estimates on this rollout *before* the estimator trains on it,
  i.e. of the estimator the policy acted with — an out-of-sample number.
- ``save()``/``load()`` add the estimator optimizer, the estimator config and the resolved run
  config (``self.run_config``: the runner dict by default; a train script may replace it with
  its full resolved config before training). The estimator's weights and frame statistics are
  part of the actor's state_dict, the normalizers of actor and critic of theirs.
- The estimator's frame statistics are updated at the end of ``update_estimator`` (once per
  iteration over the whole rollout, like rsl-rl's normalizers), not by PPO: PPO's part of the
  update leaves the estimator exactly as it was.

With ``estimator.variant: none`` the actor is a plain ``MLPModel`` (no estimator config) and
DHPPO is plain PPO (plus the config in checkpoints).
"""

from __future__ import annotations

import copy
from itertools import chain

import torch
import torch.nn as nn
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import reduce_gradients_in_buckets, resolve_optimizer
from tensordict import TensorDict

from dhim.algo import ALGORITHM_ESTIMATOR_GONE
from dhim.estimator import ESTIMATE_NAMES, DualHorizonEstimator, EstimatorCfg
from dhim.estimator import losses as L
from dhim.utils.config import ConfigError, to_dict


class DHPPO(PPO):
    """rsl-rl PPO + the dual-horizon estimator's own optimization on each rollout."""

    def __init__(
        self,
        actor: MLPModel,
        critic: MLPModel,
        storage: RolloutStorage,
        optimizer: str = "adam",
        learning_rate: float = 0.001,
        **kwargs,
    ) -> None:
        if "estimator" in kwargs:  # the layout before the estimator config had one place
            raise ConfigError(ALGORITHM_ESTIMATOR_GONE)
        super().__init__(actor, critic, storage, optimizer=optimizer, learning_rate=learning_rate, **kwargs)
        est_module: DualHorizonEstimator | None = getattr(self._raw_actor, "estimator", None)
        # the actor's estimator config, the one copy; a plain actor is plain PPO (variant none)
        cfg = self._raw_actor.estimator_cfg if est_module is not None else EstimatorCfg(variant="none")
        self.estimator_cfg = cfg
        self.estimator = est_module
        self.estimator_optimizer: torch.optim.Optimizer | None = None
        self.run_config: dict | None = None
        """Saved as ``config`` in checkpoints (set by ``construct_algorithm`` / the train script)."""
        self.loaded_config: dict | None = None
        """The ``config`` of the last checkpoint loaded."""

        if est_module is not None:
            est_ids = {id(p) for p in est_module.parameters()}
            ppo_params = [p for p in chain(self.actor.parameters(), self.critic.parameters()) if id(p) not in est_ids]
            opt_cls = resolve_optimizer(optimizer)
            self.optimizer = opt_cls(ppo_params, lr=learning_rate, **_fused(opt_cls))  # type: ignore
            self.estimator_optimizer = torch.optim.Adam(
                [p for p in est_module.parameters() if p.requires_grad], lr=cfg.learning_rate,
                **_fused(torch.optim.Adam),
            )
            self._check_storage()

    def _check_storage(self) -> None:
        cfg, actor, st = self.estimator_cfg, self._raw_actor, self.storage
        needed = [actor.short_hist_group, actor.long_hist_group, cfg.future_obs_group, cfg.target_group]
        missing = [g for g in needed if g not in st.observations.keys()]
        if missing:
            raise ConfigError(
                f"actor.estimator: observation groups {missing} are not in the rollout storage "
                f"(env groups: {list(st.observations.keys())})"
            )
        if st.observations[cfg.target_group].shape[-1] != len(ESTIMATE_NAMES):
            raise ConfigError(
                f"actor.estimator.target_group: {cfg.target_group!r} must hold {len(ESTIMATE_NAMES)} values "
                f"{list(ESTIMATE_NAMES)}, has {st.observations[cfg.target_group].shape[-1]}"
            )
        for branch in cfg.branches:
            if cfg.delta(branch) >= st.num_transitions_per_env:
                raise ConfigError(
                    f"actor.estimator.delta_{branch}: {cfg.delta(branch)} must be < num_steps_per_env "
                    f"({st.num_transitions_per_env}), or no sample has a future target"
                )
        batch = st.num_transitions_per_env * st.num_envs
        if batch < cfg.num_mini_batches:
            raise ConfigError(f"actor.estimator.num_mini_batches: {cfg.num_mini_batches} > rollout size {batch}")

    @staticmethod
    def construct_algorithm(obs: TensorDict, env, cfg: dict, device: str) -> "DHPPO":
        """rsl-rl's construction, then remember the (resolved) runner dict for checkpoints."""
        alg = PPO.construct_algorithm(obs, env, cfg, device)
        alg.run_config = copy.deepcopy(cfg)
        return alg  # type: ignore[return-value]

    # --- training -------------------------------------------------------------------------------
    def update(self) -> dict[str, float]:
        """PPO on the policy that collected the rollout, then the estimator (see the module doc)."""
        if self.estimator is None:
            return super().update()
        data = self._rollout_tensors()  # views: PPO's clear() leaves the rollout's tensors in place
        stats = {"kl_before_ppo": self._kl(data["old_dist"], self._distribution_params(data))}
        loss_dict = super().update()
        after_ppo = self._distribution_params(data)
        stats["kl_ppo"] = self._kl(data["old_dist"], after_ppo)
        stats.update(self._update_estimator(data))
        stats["kl_estimator"] = self._kl(after_ppo, self._distribution_params(data))
        loss_dict.update(_to_floats(stats))  # one host read for all of them
        return loss_dict

    def _distribution_params(self, data: dict) -> tuple[torch.Tensor, ...]:
        """The current policy's action distribution parameters on the rollout's observations."""
        actor = self._raw_actor
        with torch.no_grad():
            actor.distribution.update(actor.mlp(actor.get_latent(data["obs"])))  # no sampling
            return tuple(p.detach().clone() for p in actor.output_distribution_params)

    def _kl(self, old: tuple[torch.Tensor, ...], new: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """Mean KL(old || new) over the rollout (0-d tensor)."""
        actor = self._raw_actor  # through the class: the instance attribute may be a test recorder
        with torch.no_grad():
            return type(actor).get_kl_divergence(actor, old, new).mean()

    def _rollout_tensors(self) -> dict[str, torch.Tensor]:
        """Flat [T·N, ·] views of what the estimator needs, plus per-branch future masks."""
        st, cfg, actor = self.storage, self.estimator_cfg, self._raw_actor
        obs = st.observations
        out = {
            "obs": obs.flatten(0, 1),
            "old_dist": tuple(p.flatten(0, 1) for p in st.distribution_params),
            "short": obs[actor.short_hist_group].flatten(0, 1),
            "long": obs[actor.long_hist_group].flatten(0, 1),
            "target": obs[cfg.target_group].flatten(0, 1),
            "frames": obs[cfg.future_obs_group].flatten(0, 1),
        }
        for branch in cfg.branches:
            out[f"valid_{branch}"] = L.future_mask(st.dones, cfg.delta(branch)).flatten()
        return out

    def update_estimator(self, data: dict | None = None) -> dict[str, float]:
        """L_DH minimization on the rollout (``data``: ``_rollout_tensors()``, taken before
        PPO's update; default: the storage now) with the estimator's own optimizer.

        Returns the mean losses over its minibatches and the pre-update estimate MSEs.
        """
        return _to_floats(self._update_estimator(data))

    def _update_estimator(self, data: dict | None = None) -> dict[str, torch.Tensor]:
        """``update_estimator`` with its statistics left on the device (0-d tensors): the whole
        update queues without a host read (no ``.item()``, no data-dependent shapes)."""
        assert self.estimator is not None and self.estimator_optimizer is not None
        cfg, st, est = self.estimator_cfg, self.storage, self.estimator
        data = self._rollout_tensors() if data is None else data
        num_envs = st.num_envs
        batch_size = st.num_transitions_per_env * num_envs
        mini_batch_size = batch_size // cfg.num_mini_batches
        stats: dict[str, torch.Tensor] = {}

        # Out-of-sample error: the estimator as the policy used it while collecting this rollout.
        with torch.no_grad():
            sq_err = torch.zeros(len(ESTIMATE_NAMES), device=self.device)
            for start in range(0, batch_size, mini_batch_size):
                sl = slice(start, start + mini_batch_size)
                estimates, _ = est(data["short"][sl], data["long"][sl])
                sq_err += (estimates - data["target"][sl]).square().sum(dim=0)
            mse = sq_err / batch_size
        for i, name in enumerate(ESTIMATE_NAMES):
            stats[f"mse_{name}"] = mse[i]
        for branch in cfg.branches:
            stats[f"est_valid_{branch}"] = data[f"valid_{branch}"].float().mean()

        terms = {"est_reg": "reg", "est_total": "total", **{f"est_nce_{b}": f"nce_{b}" for b in cfg.branches}}
        sums = {k: torch.zeros((), device=self.device) for k in terms}  # summed on device
        num_updates = 0
        for _ in range(cfg.num_epochs):
            perm = torch.randperm(cfg.num_mini_batches * mini_batch_size, device=self.device)
            for i in range(cfg.num_mini_batches):
                idx = perm[i * mini_batch_size : (i + 1) * mini_batch_size]
                futures = {}
                for branch in cfg.branches:
                    fut = L.future_index(idx, cfg.delta(branch), num_envs).clamp_(max=batch_size - 1)
                    futures[branch] = (data["frames"][fut], data[f"valid_{branch}"][idx])
                out = est.losses(data["short"][idx], data["long"][idx], data["target"][idx], futures)
                self.estimator_optimizer.zero_grad(set_to_none=True)
                out["total"].backward()
                if self.is_multi_gpu:
                    self.reduce_estimator_gradients()
                nn.utils.clip_grad_norm_(est.parameters(), cfg.max_grad_norm)
                self.estimator_optimizer.step()
                for key, term in terms.items():
                    sums[key] += out[term].detach()
                num_updates += 1
        # PPO clips and reduces over all actor parameters: estimator grads must not linger.
        self.estimator_optimizer.zero_grad(set_to_none=True)
        # Frame statistics: once per update over the whole rollout, as rsl-rl's normalizers.
        if est.training:
            est.update_normalization(data["frames"])
        stats.update({k: v / num_updates for k, v in sums.items()})
        return stats

    def reduce_estimator_gradients(self) -> None:
        """Average the estimator's gradients over all ranks (PPO's reduction covers only its own
        optimizer's parameters). A missing gradient (e.g. a branch without valid samples on this
        rank) is reduced as zeros so that every rank packs the same buckets."""
        assert self.estimator is not None
        params = [p for p in self.estimator.parameters() if p.requires_grad]
        for p in params:
            if p.grad is None:
                p.grad = torch.zeros_like(p)
        reduce_gradients_in_buckets(params, self.gpu_world_size, self.grad_reduce_bucket_mb)

    # --- checkpoints ----------------------------------------------------------------------------
    def save(self) -> dict:
        """PPO's dict (actor incl. estimator and normalizers, critic, PPO optimizer) + estimator
        optimizer, estimator config and run config. The runner adds ``iter`` and ``infos``."""
        saved = super().save()
        if self.estimator_optimizer is not None:
            saved["estimator_optimizer_state_dict"] = self.estimator_optimizer.state_dict()
        saved["estimator_cfg"] = to_dict(self.estimator_cfg)
        saved["config"] = copy.deepcopy(self.run_config)
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None = None, strict: bool = True) -> bool:
        """Restore what ``save`` wrote. ``load_cfg`` keys as rsl-rl's (``actor``, ``critic``,
        ``optimizer``, ``iteration``); ``optimizer`` covers both optimizers. Returns whether the
        runner should restore the iteration."""
        saved_cfg = loaded_dict.get("estimator_cfg")
        if saved_cfg is not None and saved_cfg.get("variant") != self.estimator_cfg.variant:
            raise ConfigError(
                f"checkpoint has estimator variant {saved_cfg.get('variant')!r}, "
                f"this run is {self.estimator_cfg.variant!r}"
            )
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        load_optimizer = load_cfg is None or bool(load_cfg.get("optimizer"))
        if self.estimator_optimizer is not None and load_optimizer:
            if "estimator_optimizer_state_dict" not in loaded_dict:
                raise KeyError("checkpoint has no estimator_optimizer_state_dict")
            self.estimator_optimizer.load_state_dict(loaded_dict["estimator_optimizer_state_dict"])
        self.loaded_config = loaded_dict.get("config")
        return load_iteration


def _fused(opt_cls: type) -> dict:
    """``fused=True`` for torch's Adam/AdamW (one kernel for all parameters instead of a few per
    tensor; the same update rule), nothing for optimizers without a fused implementation."""
    return {"fused": True} if opt_cls in (torch.optim.Adam, torch.optim.AdamW) else {}


def _to_floats(stats: dict[str, torch.Tensor]) -> dict[str, float]:
    """0-d tensors -> floats with one host read (one stack, one ``tolist``)."""
    if not stats:
        return {}
    values = torch.stack([v.detach().float().reshape(()) for v in stats.values()]).tolist()
    return dict(zip(stats.keys(), values))
