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
- PPO's own part is rsl-rl's minibatch loop (same generator, losses, clipping, normalizer
  update, ``storage.clear()``) without its host reads: rsl-rl reads three losses with
  ``.item()`` and compares its KL on the host (``if kl_mean > ...``) in every minibatch, 80
  syncs per iteration at 5 epochs x 4 minibatches, each one stalling the launch queue on a GPU.
  Here the loss sums stay on the device, and the adaptive learning rate is a device tensor that
  the optimizer reads (``param_group["lr"]`` is a tensor during the loop; torch's fused Adam
  takes one), updated per minibatch by rsl-rl's rule (``adapted_lr``): kl > 2·desired_kl →
  lr / 1.5, else 0 < kl < desired_kl / 2 → lr · 1.5, clamped to [1e-5, 1e-2], with the KL of
  that minibatch before its step — the same values at the same points as rsl-rl, so learning is
  unchanged. ``self.learning_rate`` (a float, what the runner logs) is written back once per
  update, with the loss values in the one host read. Multi-GPU: the KL is all-reduced and the
  lr broadcast from rank 0 as in rsl-rl, on the device. RND, symmetry, recurrent models or a
  non-fused optimizer fall back to rsl-rl's own ``update()``. ``estimator: none`` keeps rsl-rl's
  optimizer (not fused) and so its update, bit for bit plain PPO (the ablation's baseline;
  tests/test_algo.py holds it to that).
- Logged KLs (``Loss/kl_*``): ``kl_before_ppo`` is the KL the adaptive schedule computes on
  PPO's first minibatch, right before PPO's first step (a free by-product of the loop; 0 by
  construction, and the guard of the ordering above: estimator-first made it 0.057);
  ``kl_ppo`` (stored vs after PPO: the change PPO's update made, normalizer included) and
  ``kl_estimator`` (the change the estimator's update made to the actions) are means over a
  random subsample of ``kl_log_samples`` rollout samples (algorithm key, default 4096; the
  whole rollout when it is no larger), drawn by the algorithm's own generator so that PPO's and
  the estimator's random draws are those of an unsampled run. Before, these were three actor
  passes over the whole rollout per iteration (98 k samples at 4096 worlds).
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
from dhim.estimator import ESTIMATE_NAMES, DualHorizonEstimator, EstimatorCfg, future_index, future_mask
from dhim.utils.config import ConfigError, to_dict
from dhim.utils.profile import NULL_TIMER


class DHPPO(PPO):
    """rsl-rl PPO + the dual-horizon estimator's own optimization on each rollout."""

    def __init__(
        self,
        actor: MLPModel,
        critic: MLPModel,
        storage: RolloutStorage,
        optimizer: str = "adam",
        learning_rate: float = 0.001,
        kl_log_samples: int = 4096,
        **kwargs,
    ) -> None:
        if "estimator" in kwargs:  # the layout before the estimator config had one place
            raise ConfigError(ALGORITHM_ESTIMATOR_GONE)
        if int(kl_log_samples) < 1:
            raise ConfigError(f"algorithm.kl_log_samples: must be >= 1, got {kl_log_samples}")
        super().__init__(actor, critic, storage, optimizer=optimizer, learning_rate=learning_rate, **kwargs)
        self.kl_log_samples = int(kl_log_samples)
        """Rollout samples the logged ``kl_ppo`` / ``kl_estimator`` are averaged over."""
        self.timer = NULL_TIMER
        """Section timer of the update's parts (``dhim.utils.profile.SectionTimer``; bench sets it)."""
        # the adaptive lr on the device: float64 state (rsl-rl's Python float), float32 for the optimizer
        self._lr_state = torch.tensor(float(learning_rate), dtype=torch.float64, device=self.device)
        self._lr_opt = torch.tensor(float(learning_rate), dtype=torch.float32, device=self.device)
        self._kl_generator = torch.Generator(device=self.device)
        self._kl_generator.manual_seed(0x6B6C)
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
    actor_frozen: bool = False
    """While True (``freeze_actor``), an update trains the critic alone: the policy stays as it is."""

    def freeze_actor(self, frozen: bool) -> None:
        """Hold the policy fixed (``train.py init=... init_freeze_actor=K``: the first K iterations of a
        fine-tune, while the critic settles) or release it: the actor's MLP and std get no gradient,
        its o_t normalizer does not update (eval mode) and the estimator is not trained, so the
        actions for a given history stay exactly as they were; the critic learns as usual."""
        self.actor_frozen = bool(frozen)
        est_ids = {id(p) for p in self.estimator.parameters()} if self.estimator is not None else set()
        for p in self._raw_actor.parameters():
            if id(p) not in est_ids:
                p.requires_grad_(not frozen)
        normalizer = getattr(self._raw_actor, "obs_normalizer", None)
        if isinstance(normalizer, nn.Module):
            normalizer.train(not (frozen or self.inputs_held) and self._raw_actor.training)

    inputs_held: bool = False
    """While True (``hold_inputs``), the actor's inputs stay as they are: no estimator update, no o_t
    normalizer statistics; PPO trains the MLP (and std) on them."""

    def hold_inputs(self, held: bool) -> None:
        """Keep what the actor's MLP reads exactly as it is — the estimator's latent (no estimator
        update) and the o_t normalizer (eval mode) — while PPO trains the MLP (``train.py
        init_hold_inputs=true``). The estimator's own update moves the latent the MLP was fit on: in
        a CPU fine-tune of the imitation at lr 1e-5 the MLP could not follow it, the MSE to the
        teacher's labels stayed at 0.56-0.83 (0.25-0.38 with the estimator held) and the pronk decayed
        to standing within 60 free iterations (docs/imitation.md). Call ``freeze_actor`` after it (the
        runner does, every iteration) to apply it to the normalizer."""
        self.inputs_held = bool(held)
        self.freeze_actor(self.actor_frozen)

    # --- a teacher's behaviour-cloning term in PPO's loss (train.py bc_coef=...) ---------------------
    bc_teacher: nn.Module | None = None
    """A scripted teacher (dhim.algo.imitation.ScriptedTeacher) labelling every rollout state, or None."""
    bc_coef: float = 0.0
    """The weight of the behaviour-cloning term this update (the runner sets it per iteration)."""

    def set_bc_teacher(self, teacher: nn.Module, push_weight: float = 1.0) -> None:
        """Have ``teacher`` label every state of the rollouts (called once per env step in ``act``; it
        reads the env's privileged state and keeps its own clocks, reset with the worlds) and add
        ``bc_coef`` x its behaviour-cloning loss to PPO's: in every PPO minibatch, the weighted MSE of
        the actor's mean against the labels on as many samples drawn at random from the rollout (the
        teacher's push-off steps weigh ``push_weight``, as in dhim.algo.imitation). A warm start for a
        fine-tune of an imitation (DAPG-style augmented loss): PPO improves the policy while the term
        holds it near the teacher, and its weight decays to 0 over the run (the runner's schedule)."""
        if not self._sync_free_ppo():
            raise ConfigError("bc_coef: the behaviour-cloning term needs dhim's own PPO loop (a feed-forward actor, "
                              "no RND or symmetry, a fused Adam/AdamW optimizer)")
        st = self.storage
        self.bc_teacher = teacher
        self.bc_push_weight = float(push_weight)
        self._bc_labels = torch.zeros(st.num_transitions_per_env, st.num_envs, st.actions.shape[-1], device=self.device)
        self._bc_weights = torch.ones(st.num_transitions_per_env, st.num_envs, device=self.device)
        self._bc_generator = torch.Generator(device=self.device)
        self._bc_generator.manual_seed(0xBC)

    def act(self, obs: TensorDict) -> torch.Tensor:
        actions = super().act(obs)
        if self.bc_teacher is not None:
            step = self.storage.step
            self._bc_labels[step] = self.bc_teacher(obs)
            self._bc_weights[step] = self.bc_teacher.loss_weights(self.bc_push_weight)
        return actions

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor,
                         extras: dict[str, torch.Tensor]) -> None:
        super().process_env_step(obs, rewards, dones, extras)
        if self.bc_teacher is not None:
            self.bc_teacher.reset(dones)

    def _bc_loss(self, obs: TensorDict, labels: torch.Tensor, weights: torch.Tensor, n: int) -> torch.Tensor:
        """The behaviour-cloning loss on ``n`` rollout samples drawn at random (flat ``obs`` / ``labels``
        / ``weights``): the weighted mean over samples of the MSE over the joints of the actor's mean."""
        idx = torch.randint(labels.shape[0], (n,), device=self.device, generator=self._bc_generator)
        actor = self._raw_actor
        mean = actor.distribution.deterministic_output(actor.mlp(actor.get_latent(obs[idx])))
        w = weights[idx]
        return ((mean - labels[idx]).square().mean(-1) * w).sum() / w.sum()

    def update(self) -> dict[str, float]:
        """PPO on the policy that collected the rollout, then the estimator (see the module doc)."""
        if not self._sync_free_ppo():
            return self._update_with_rsl_rl_loop()
        data = self._rollout_tensors() if self.estimator is not None else None
        stats = self._ppo_update()
        if self.estimator is not None:
            with self.timer("kl_logged"):
                obs_sub, old_sub = self._kl_subsample(data)
                after_ppo = self._distribution_params(obs_sub)
                stats["kl_ppo"] = self._kl(old_sub, after_ppo)
            if not (self.actor_frozen or self.inputs_held):
                with self.timer("estimator_update"):
                    stats.update(self._update_estimator(data))
            with self.timer("kl_logged"):
                stats["kl_estimator"] = self._kl(after_ppo, self._distribution_params(obs_sub))
        with self.timer("host_read"):
            loss_dict = _to_floats(stats)  # one host read for all of them
        self.learning_rate = loss_dict.pop("learning_rate")
        # between updates the optimizer holds the float, as with rsl-rl (checkpoints unchanged)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
        return loss_dict

    def _sync_free_ppo(self) -> bool:
        """Whether our loop covers this setup: no RND/symmetry/recurrence, and a fused optimizer
        (torch's fused Adam/AdamW read a tensor lr on the device; the others, or a group loaded
        from a checkpoint written without ``fused``, would read it on the host)."""
        fused = all(g.get("fused") for g in self.optimizer.param_groups)
        return fused and not (self.rnd or self.symmetry or self.actor.is_recurrent or self.critic.is_recurrent)

    def _update_with_rsl_rl_loop(self) -> dict[str, float]:
        """rsl-rl's own update (its host reads included), for what our loop does not cover."""
        if self.estimator is None:
            return super().update()
        data = self._rollout_tensors()
        obs_sub, old_sub = self._kl_subsample(data)
        stats = {"kl_before_ppo": self._kl(old_sub, self._distribution_params(obs_sub))}
        loss_dict = super().update()
        after_ppo = self._distribution_params(obs_sub)
        stats["kl_ppo"] = self._kl(old_sub, after_ppo)
        if not (self.actor_frozen or self.inputs_held):
            stats.update(self._update_estimator(data))
        stats["kl_estimator"] = self._kl(after_ppo, self._distribution_params(obs_sub))
        loss_dict.update(_to_floats(stats))
        return loss_dict

    def _ppo_update(self) -> dict[str, torch.Tensor]:
        """rsl-rl 5.5's ``PPO.update`` for feed-forward models without RND/symmetry, with its
        statistics and learning rate left on the device (module doc). Returns 0-d tensors:
        value, surrogate, entropy (means over minibatches), learning_rate (after the update),
        and kl_before_ppo (the schedule's KL on the first minibatch) when the schedule is adaptive."""
        adaptive = self.desired_kl is not None and self.schedule == "adaptive"
        lr, lr_opt = self._lr_state, self._lr_opt
        lr.fill_(self.learning_rate)  # the float is authoritative between updates (load, a caller)
        lr_opt.copy_(lr)
        for group in self.optimizer.param_groups:
            group["lr"] = lr_opt
        sums = torch.zeros(3, device=self.device)
        first_kl = None
        bc = self.bc_teacher is not None and self.bc_coef > 0.0 and not self.actor_frozen
        if bc:
            bc_data = (self.storage.observations.flatten(0, 1), self._bc_labels.flatten(0, 1), self._bc_weights.flatten())
            bc_sum = torch.zeros((), device=self.device)
        with self.timer("ppo_update"):
            for batch in self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs):
                if self.normalize_advantage_per_mini_batch and batch.advantages.numel() > 1:
                    with torch.no_grad():
                        batch.advantages = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
                with torch.amp.autocast(  # type: ignore
                    device_type=torch.device(self.device).type, enabled=self.use_mixed_precision, dtype=torch.bfloat16
                ):
                    self.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0],
                               stochastic_output=True)
                    actions_log_prob = self.actor.get_output_log_prob(batch.actions)  # type: ignore
                    values = self.critic(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[1])
                    distribution_params = self.actor.output_distribution_params
                    entropy = self.actor.output_entropy
                    if adaptive:
                        with torch.no_grad():
                            kl_mean = self.actor.get_kl_divergence(batch.old_distribution_params, distribution_params).mean()  # type: ignore
                            if self.is_multi_gpu:
                                torch.distributed.all_reduce(kl_mean, op=torch.distributed.ReduceOp.SUM)
                                kl_mean /= self.gpu_world_size
                            lr.copy_(adapted_lr(lr, kl_mean, self.desired_kl))
                            if self.is_multi_gpu:  # rank 0's value, as rsl-rl
                                torch.distributed.broadcast(lr, src=0)
                            lr_opt.copy_(lr)
                            first_kl = kl_mean if first_kl is None else first_kl
                    ratio = torch.exp(actions_log_prob - batch.old_actions_log_prob.squeeze(-1))  # type: ignore
                    surrogate = -batch.advantages.squeeze(-1) * ratio  # type: ignore
                    surrogate_clipped = -batch.advantages.squeeze(-1) * torch.clamp(  # type: ignore
                        ratio, 1.0 - self.clip_param, 1.0 + self.clip_param
                    )
                    surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()
                    if self.use_clipped_value_loss:
                        value_clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                        value_losses = (values - batch.returns).pow(2)
                        value_losses_clipped = (value_clipped - batch.returns).pow(2)
                        value_loss = torch.max(value_losses, value_losses_clipped).mean()
                    else:
                        value_loss = (batch.returns - values).pow(2).mean()
                    loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy.mean()
                    if bc:
                        bc_loss = self._bc_loss(*bc_data, batch.actions.shape[0])
                        loss = loss + self.bc_coef * bc_loss
                        bc_sum += bc_loss.detach().float()
                self.optimizer.zero_grad()
                loss.backward()
                if self.is_multi_gpu:
                    self.reduce_parameters()
                nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
                nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
                self.optimizer.step()
                sums += torch.stack([value_loss, surrogate_loss, entropy.mean()]).detach().float()
            obs = self.storage.observations.flatten(0, 1)
            self.actor.update_normalization(obs)  # type: ignore
            self.critic.update_normalization(obs)  # type: ignore
        num_updates = self.num_learning_epochs * self.num_mini_batches
        stats = dict(zip(("value", "surrogate", "entropy"), sums / num_updates))
        if bc:
            stats["bc_loss"] = bc_sum / num_updates
        if first_kl is not None and self.estimator is not None:
            stats["kl_before_ppo"] = first_kl
        stats["learning_rate"] = lr
        self.storage.clear()
        return stats

    def _kl_subsample(self, data: dict) -> tuple[TensorDict, tuple[torch.Tensor, ...]]:
        """Observations and stored distribution parameters of ``kl_log_samples`` random rollout
        samples (without replacement; all of them, in order, when the rollout is no larger)."""
        obs, old = data["obs"], data["old_dist"]
        batch = obs.batch_size[0]
        if self.kl_log_samples >= batch:
            return obs, old
        idx = torch.randperm(batch, device=self.device, generator=self._kl_generator)[: self.kl_log_samples]
        return obs[idx], tuple(p[idx] for p in old)

    def _distribution_params(self, obs: TensorDict) -> tuple[torch.Tensor, ...]:
        """The current policy's action distribution parameters on observations ``obs``."""
        actor = self._raw_actor
        with torch.no_grad():
            actor.distribution.update(actor.mlp(actor.get_latent(obs)))  # no sampling
            return tuple(p.detach().clone() for p in actor.output_distribution_params)

    def _kl(self, old: tuple[torch.Tensor, ...], new: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """Mean KL(old || new) over the samples given (0-d tensor)."""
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
            out[f"valid_{branch}"] = future_mask(st.dones, cfg.delta(branch)).flatten()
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
        cfg, st = self.estimator_cfg, self.storage
        data = self._rollout_tensors() if data is None else data
        return train_estimator(self.estimator, self.estimator_optimizer, cfg, data, st.num_envs,
                               st.num_transitions_per_env * st.num_envs, cfg.num_epochs, cfg.num_mini_batches,
                               self.reduce_estimator_gradients if self.is_multi_gpu else None)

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



def train_estimator(est: DualHorizonEstimator, optimizer: torch.optim.Optimizer, cfg: EstimatorCfg, data: dict,
                    num_envs: int, batch_size: int, num_epochs: int, num_mini_batches: int,
                    reduce_gradients=None, max_updates: int | None = None) -> dict[str, torch.Tensor]:
    """L_DH minimization (the estimator's own losses) on ``data``, a flat [T·N] rollout as
    ``DHPPO._rollout_tensors`` makes it (``short``, ``long``, ``target``, ``frames`` and per branch
    ``valid_<branch>``: whether o_{t+δ} lies in the same episode and rollout), with the estimator's
    own optimizer: ``num_epochs`` passes of ``num_mini_batches`` random minibatches over the first
    ``batch_size`` samples. DHPPO runs it on each rollout; imitation (dhim.algo.imitation) on its
    aggregated dataset (rounds of the same N worlds stacked along T, so the future of a flat index
    stays ``future_index``). Returns 0-d tensors, no host read: the pre-update MSE of each
    estimate, ``est_valid_<branch>``, and the mean ``est_reg`` / ``est_nce_<branch>`` /
    ``est_total`` over the minibatches. ``reduce_gradients``: called after each backward (several GPUs);
    ``max_updates``: stop after that many minibatches (random ones of the whole data: imitation's
    fixed cost per round)."""
    device = data["target"].device
    mini_batch_size = batch_size // num_mini_batches
    stats: dict[str, torch.Tensor] = {}

    # Out-of-sample error: the estimator as the policy used it while collecting this rollout.
    with torch.no_grad():
        sq_err = torch.zeros(len(ESTIMATE_NAMES), device=device)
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
    sums = {k: torch.zeros((), device=device) for k in terms}  # summed on device
    num_updates = 0
    for _ in range(num_epochs):
        perm = torch.randperm(num_mini_batches * mini_batch_size, device=device)
        for i in range(num_mini_batches):
            if max_updates is not None and num_updates >= max_updates:
                break
            idx = perm[i * mini_batch_size : (i + 1) * mini_batch_size]
            futures = {}
            for branch in cfg.branches:
                fut = future_index(idx, cfg.delta(branch), num_envs).clamp_(max=batch_size - 1)
                futures[branch] = (data["frames"][fut], data[f"valid_{branch}"][idx])
            out = est.losses(data["short"][idx], data["long"][idx], data["target"][idx], futures)
            optimizer.zero_grad(set_to_none=True)
            out["total"].backward()
            if reduce_gradients is not None:
                reduce_gradients()
            nn.utils.clip_grad_norm_(est.parameters(), cfg.max_grad_norm)
            optimizer.step()
            for key, term in terms.items():
                sums[key] += out[term].detach()
            num_updates += 1
    # PPO clips and reduces over all actor parameters: estimator grads must not linger.
    optimizer.zero_grad(set_to_none=True)
    # Frame statistics: once per update over the whole rollout, as rsl-rl's normalizers.
    if est.training:
        est.update_normalization(data["frames"][:batch_size])
    stats.update({k: v / num_updates for k, v in sums.items()})
    return stats

def adapted_lr(lr: torch.Tensor, kl: torch.Tensor, desired_kl: float) -> torch.Tensor:
    """rsl-rl 5.5's adaptive learning-rate rule on device tensors (no host read): kl > 2·desired
    → max(1e-5, lr / 1.5); else 0 < kl < desired / 2 → min(1e-2, lr · 1.5); else lr."""
    down = torch.clamp(lr / 1.5, min=1e-5)
    up = torch.clamp(lr * 1.5, max=1e-2)
    # the comparisons in the KL's own dtype, as rsl-rl's ``kl_mean > desired_kl * 2.0``
    return torch.where(kl > desired_kl * 2.0, down, torch.where((kl < desired_kl / 2.0) & (kl > 0.0), up, lr))


def _fused(opt_cls: type) -> dict:
    """``fused=True`` for torch's Adam/AdamW (one kernel for all parameters instead of a few per
    tensor; the same update rule), nothing for optimizers without a fused implementation."""
    return {"fused": True} if opt_cls in (torch.optim.Adam, torch.optim.AdamW) else {}


def _to_floats(stats: dict[str, torch.Tensor]) -> dict[str, float]:
    """0-d tensors -> floats with one host read (one stack, one ``tolist``; float64, so that a
    float64 value such as the learning rate comes back exactly)."""
    if not stats:
        return {}
    values = torch.stack([v.detach().double().reshape(()) for v in stats.values()]).tolist()
    return dict(zip(stats.keys(), values))
