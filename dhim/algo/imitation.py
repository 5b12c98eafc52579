"""DAgger from a scripted teacher into the policy PPO trains (SPEC §5b; ours, not the paper's).

Built on rsl-rl's ``Distillation`` (the student acts, a teacher labels every visited state, a
behaviour loss) as DHPPO is built on PPO, with what a warm start for our PPO needs besides:

- **the student is the project's own actor**: ``DHActorModel`` with the dual-horizon estimator,
  the observation groups and normalizers that ``train.py`` builds (``ImitationRunner`` builds
  them through ``DhimRunner``, i.e. ``DHPPO.construct_algorithm``), and the checkpoint it writes
  is the training format (``model_<k>.pt`` + ``config.yaml``, the task's config): play,
  evaluate, export, sim2sim, MATRIX and ``train.py init=`` read it unchanged;
- **the teacher is a scripted pronk** (``ScriptedTeacher``: ``dhim.envs.scripted``), which
  reads the env's privileged state; it is a parameter-free module, called once per step;
- **a β-mix**: in round r the executed action is the teacher's with probability β_r (per world
  and step), else the student's (its Gaussian, std ``student_std``); β_0 = 1 is behaviour
  cloning on the teacher's own states, later rounds visit the student's;
- **an aggregated dataset** (DAgger): every round's rollout, all states labelled by the
  teacher, kept up to ``max_samples``; the actor's mean is regressed on the whole aggregate;
- **the estimator's own losses** on the same data: ``dhim.algo.ppo.train_estimator``, DHPPO's
  regression + InfoNCE update (rounds are stacked along time, so o_{t+δ} never crosses a
  round's end or an episode's);
- **the critic**, fitted to each round's returns under the env's reward (GAE targets with the
  algo's γ and λ, time-outs bootstrapped as PPO does): once β is 0 they are the student's own,
  so that PPO starts from a critic that knows the policy (arXiv 2602.23804: an actor-only warm
  start is first unlearned by PPO).

Per round the update order is: normalizers (o_t of the actor, the critic's input) on the
round's observations, critic, estimator, actor (which reads z_t of the updated estimator).
"""

from __future__ import annotations

import dataclasses
import time

import torch
import torch.nn as nn
from rsl_rl.algorithms import Distillation
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from dhim.algo.actor import set_action_std
from dhim.algo.imitation_config import ImitationCfg
from dhim.algo.ppo import _to_floats, train_estimator
from dhim.estimator import future_mask
from dhim.utils.config import ConfigError

#: samples per forward pass when the aggregate's actor input is computed (bounds the memory of the
#: estimator's long-history pass)
LATENT_CHUNK = 16384


def free_memory_bytes(device) -> int | None:
    """Bytes a new allocation may take on ``device``: the card's free memory and what torch's caching
    allocator holds unused there, or the host's available memory for the CPU (Linux's MemAvailable);
    None where it cannot be read."""
    device = torch.device(device)
    if device.type == "cuda":
        cached = torch.cuda.memory_reserved(device) - torch.cuda.memory_allocated(device)
        return int(torch.cuda.mem_get_info(device)[0]) + int(cached)
    try:
        with open("/proc/meminfo") as f:
            kb = next(int(line.split()[1]) for line in f if line.startswith("MemAvailable:"))
        return kb * 1024
    except (OSError, StopIteration, ValueError):
        return None


def check_aggregate_fits(sample_bytes: int, samples: int, device, cfg: ImitationCfg, rounds: int) -> None:
    """A ConfigError naming the keys when the aggregate's buffer (``samples`` of ``sample_bytes``) is
    more than ``device`` has free: a run that would otherwise fail out of memory at its first update,
    or later, is refused at once with the sizes."""
    need, free = sample_bytes * samples, free_memory_bytes(device)
    if free is not None and need > free:
        raise ConfigError(
            f"imitation: the aggregate needs {need / 2**30:.1f} GiB ({samples} samples of {sample_bytes / 1024:.1f} KiB, "
            f"{rounds} rounds: the run's imitation.rounds, at most imitation.max_samples={cfg.max_samples} samples) "
            f"but {device} has {free / 2**30:.1f} GiB free: lower imitation.max_samples, imitation.rounds, num_envs "
            f"or imitation.steps_per_round")


class ScriptedTeacher(nn.Module):
    """A scripted behaviour of ``dhim.envs.scripted`` as rsl-rl's teacher model: ``forward(obs)``
    is the controller's action for the env's current state (the observations are not read: the
    controller reads the env's privileged state), ``reset(dones)`` restarts its clocks for the
    worlds that were reset. Call it exactly once per env step (the controller keeps state)."""

    is_recurrent = False

    def __init__(self, env, behaviour: str = "pronk_fwd", adapt: bool = True, **options) -> None:
        """``options``: ScriptedController's label keywords (push_until_liftoff, push_hold_steps, h_offset,
        roll_gain: ImitationCfg.teacher_options() or teacher_options_of(a checkpoint's imitation keys))."""
        super().__init__()
        from dhim.envs.scripted import ScriptedController

        self.behaviour = behaviour
        self.controller = ScriptedController(env, [behaviour] * env.num_envs, adapt=adapt, **options)
        self.controller.reset(torch.ones(env.num_envs, dtype=torch.bool, device=env.device))

    def forward(self, obs: TensorDict | None = None) -> torch.Tensor:
        return self.controller()

    def reset(self, dones: torch.Tensor | None = None, hidden_state=None) -> None:
        if dones is not None:
            self.controller.reset(dones.bool())

    def loss_weights(self, push_weight: float) -> torch.Tensor:
        """(N,) each world's weight of the last action in a behaviour loss: ``push_weight`` on the
        teacher's push-off steps (rare, and they set a pronk's height), 1 elsewhere."""
        return 1.0 + (float(push_weight) - 1.0) * self.controller.pushing_now.float()


def gae_returns(rewards: torch.Tensor, dones: torch.Tensor, time_outs: torch.Tensor, values: torch.Tensor,
                last_values: torch.Tensor, gamma: float, lam: float) -> torch.Tensor:
    """[T, N] return targets (advantages + values) of a rollout, by rsl-rl PPO's rule: a time-out
    adds γ·V(s) to its reward (the episode did not end, it was cut), GAE(γ, λ) over the rest."""
    rewards = rewards + gamma * values * time_outs.float()
    not_done = 1.0 - dones.float()
    adv = torch.zeros_like(last_values)
    returns = torch.empty_like(values)
    for t in reversed(range(rewards.shape[0])):
        next_v = last_values if t == rewards.shape[0] - 1 else values[t + 1]
        delta = rewards[t] + not_done[t] * gamma * next_v - values[t]
        adv = delta + not_done[t] * gamma * lam * adv
        returns[t] = adv + values[t]
    return returns


class DHDAgger(Distillation):
    """rsl-rl's Distillation with a β-mix, an aggregated dataset, the estimator's own update and a
    critic fit (module doc). ``student``: a DHActorModel (or rsl-rl MLPModel for estimator=none);
    ``critic``: the MLPModel PPO will use; ``estimator_optimizer``: DHPPO's."""

    def __init__(self, student, teacher: ScriptedTeacher, storage: RolloutStorage, critic, cfg: ImitationCfg,
                 estimator_optimizer=None, gamma: float = 0.99, lam: float = 0.95, device: str = "cpu") -> None:
        super().__init__(student, teacher, storage, num_learning_epochs=1, gradient_length=1,
                         learning_rate=cfg.learning_rate, loss_type=cfg.loss, device=device)
        self.teacher_loaded = True  # a scripted teacher has no weights to load
        self.cfg = cfg
        # the behaviour loss trains the MLP that maps [o_t, z_t] to the mean; the estimator has its
        # own optimizer and losses, the std is set, not learned
        self.optimizer = torch.optim.Adam(self._raw_student.mlp.parameters(), lr=cfg.learning_rate)
        self.estimator = getattr(self._raw_student, "estimator", None)
        if cfg.estimator_behavior_lr > 0:
            if self.estimator is None:
                raise ConfigError("imitation.estimator_behavior_lr: the student has no estimator (estimator=none)")
            # the behaviour loss's gradient reaches the estimator's latents too (an Adam state of its own,
            # beside the one of the estimator's own losses)
            self.optimizer.add_param_group({"params": list(self.estimator.parameters()), "lr": cfg.estimator_behavior_lr})
        self.critic = critic.to(device)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_learning_rate)
        self.estimator_optimizer = estimator_optimizer
        self.gamma, self.lam = float(gamma), float(lam)
        self.beta = 1.0
        self.generator = torch.Generator(device=device)
        self.generator.manual_seed(0xDA66)
        n, t = storage.num_envs, storage.num_transitions_per_env
        self.time_outs = torch.zeros(t, n, dtype=torch.bool, device=device)
        self.teacher_acted = torch.zeros(t, n, dtype=torch.bool, device=device)
        #: per sample, its weight in the behaviour loss: push_weight on the teacher's push-off steps
        self.weights = torch.ones(t, n, device=device)
        #: the round's closed-loop label error: sums of the squared error (action units, mean over the 12
        #: joints) of the student's mean against the teacher's label where the student acted, all steps and
        #: the push-off's, with their counts. At beta 0.1 the aggregate's loss hides this error (4-30 times
        #: larger on the student's own trajectories, docs/imitation.md)
        self.own_err = torch.zeros(4, device=device)
        self.last_obs: TensorDict | None = None
        #: the aggregate's buffer (obs, labels, dones, loss weights): room for ``_slots`` rounds stacked
        #: along time, [_slots * T, N], written in place; ``data`` is its filled part
        self._buf: dict | None = None
        self._slots = self._filled = self._next = 0
        set_action_std(self._raw_student, cfg.student_std)

    # ------------------------------------------------------------------ collection
    def act(self, obs: TensorDict) -> torch.Tensor:
        """The executed action: the teacher's with probability β, else the student's sample; the
        teacher labels every state."""
        student = self.student(obs, stochastic_output=True).detach()
        teacher = self.teacher(obs).detach()
        use_teacher = torch.rand(student.shape[0], device=self.device, generator=self.generator) < self.beta
        actions = torch.where(use_teacher.unsqueeze(-1), teacher, student)
        self.teacher_acted[self.storage.step] = use_teacher
        pushing = self._raw_teacher.controller.pushing_now
        own = (~use_teacher).float()
        err = (self._raw_student.output_mean - teacher).square().mean(-1) * own
        self.own_err += torch.stack([err.sum(), own.sum(), (err * pushing).sum(), (own * pushing).sum()])
        self.weights[self.storage.step] = self._raw_teacher.loss_weights(self.cfg.push_weight)
        self.transition.actions = actions
        self.transition.privileged_actions = teacher
        self.transition.observations = obs
        return actions

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
        self.time_outs[self.storage.step] = extras.get("time_outs", torch.zeros_like(dones)).bool()
        super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs: TensorDict) -> None:
        """Keep the observation after the rollout: the critic's bootstrap value."""
        self.last_obs = obs.clone()

    # ------------------------------------------------------------------ update
    @property
    def data(self) -> dict | None:
        """The aggregate: its rounds stacked along time, [rounds * T, N] (each round's T steps contiguous;
        once the buffer is full, a new round takes the oldest one's place, so not in age order)."""
        if self._buf is None:
            return None
        rows = self._filled * self.storage.num_transitions_per_env
        return {k: v[:rows] for k, v in self._buf.items()}

    @property
    def rounds_kept(self) -> list[int]:
        """The steps of each round in the aggregate, in its order."""
        return [self.storage.num_transitions_per_env] * self._filled

    def _aggregate(self) -> int:
        """Copy this round's rollout into the aggregate, in the place of the oldest round once it holds
        the newest ``max_samples // (T·N)`` rounds (at least one); returns its size in samples. The
        buffer is allocated once, for the run's rounds (``cfg.rounds``, at most that many): appending
        by concatenation held the aggregate twice at every round (12.3 GB per run on a GPU at 1 M
        samples, docs/results/2026-12-21_h100_dagger_draws)."""
        st = self.storage
        t, n = st.num_transitions_per_env, st.num_envs
        keep = max(1, int(self.cfg.max_samples) // (t * n))
        block = {"obs": st.observations, "labels": st.privileged_actions, "dones": st.dones.squeeze(-1),
                 "weights": self.weights}
        if self._filled == self._slots and self._slots < keep:  # no room yet: the first round, or more than planned
            slots = min(keep, max(int(self.cfg.rounds), 2 * self._slots, 1))
            leaves = [*block["obs"].values(), block["labels"], block["dones"], block["weights"]]
            sample_bytes = sum(x.element_size() * x[0, 0].numel() for x in leaves)
            check_aggregate_fits(sample_bytes, slots * t * n, self.device, self.cfg, slots)
            buf = {k: v.unsqueeze(0).expand(slots, *v.shape).clone().flatten(0, 1) for k, v in block.items()}
            if self._buf is not None:
                rows = self._filled * t
                for k, v in buf.items():
                    v[:rows] = self._buf[k][:rows]
            self._buf, self._slots = buf, slots
        if self._filled < self._slots:
            slot = self._filled
            self._filled += 1
        else:  # full: the oldest round's slot
            slot = self._next
            self._next = (self._next + 1) % self._slots
        for k, v in block.items():
            self._buf[k][slot * t:(slot + 1) * t] = v
        return self._filled * t * n

    def _future_masks(self) -> dict[str, torch.Tensor]:
        """Per branch, [T_total·N] whether o_{t+δ} lies in the same episode and the same round."""
        cfg = self._raw_student.estimator_cfg
        out = {}
        for branch in cfg.branches:
            parts, t0 = [], 0
            for length in self.rounds_kept:
                parts.append(future_mask(self.data["dones"][t0:t0 + length], cfg.delta(branch)))
                t0 += length
            out[branch] = torch.cat(parts, 0).flatten()
        return out

    def update(self, final: bool = False) -> dict[str, float]:
        """One DAgger update after a round: aggregate, normalizers, critic, estimator, actor
        (``final``: the run's last round, whose actor fit adds ``final_actor_steps``)."""
        self.num_updates += 1
        st = self.storage
        obs_round = st.observations.flatten(0, 1)
        # the normalizers first: the networks are trained on the statistics they will act with
        self._raw_student.update_normalization(obs_round)
        self.critic.update_normalization(obs_round)
        stats = {"samples": float(self._aggregate())}
        stats.update(self._fit_critic())
        if self.estimator is not None and self.estimator_optimizer is not None and self.cfg.estimator_steps > 0:
            stats.update(_to_floats(self._fit_estimator()))  # one host read
        stats.update(self._fit_actor(final))
        stats["teacher_share"] = float(self.teacher_acted.float().mean())
        e = self.own_err.tolist()
        stats["own_err"] = e[0] / e[1] if e[1] else float("nan")
        stats["own_err_push"] = e[2] / e[3] if e[3] else float("nan")
        self.own_err.zero_()
        st.clear()
        return stats

    def _fit_critic(self) -> dict[str, float]:
        st, cfg = self.storage, self.cfg
        obs = st.observations
        with torch.no_grad():
            values = self.critic(obs.flatten(0, 1)).view(st.num_transitions_per_env, st.num_envs)
            last = self.critic(self.last_obs).view(-1) if self.last_obs is not None else values[-1]
            returns = gae_returns(st.rewards.squeeze(-1), st.dones.squeeze(-1), self.time_outs, values, last,
                                  self.gamma, self.lam).flatten()
        flat = obs.flatten(0, 1)
        total = flat.batch_size[0]
        mb = min(cfg.mini_batch_size, total)
        losses = []
        for _ in range(cfg.critic_epochs):
            perm = torch.randperm(total, device=self.device, generator=self.generator)
            for i in range(0, total - mb + 1, mb):
                idx = perm[i:i + mb]
                loss = (self.critic(flat[idx]).squeeze(-1) - returns[idx]).square().mean()
                self.critic_optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.critic.parameters(), 1.0)
                self.critic_optimizer.step()
                losses.append(loss.detach())
        return {"value": float(torch.stack(losses).mean()), "return_mean": float(returns.mean())}

    def _fit_estimator(self) -> dict[str, torch.Tensor]:
        student, cfg = self._raw_student, self._raw_student.estimator_cfg
        obs = self.data["obs"]
        data = {
            "short": obs[student.short_hist_group].flatten(0, 1),
            "long": obs[student.long_hist_group].flatten(0, 1),
            "target": obs[cfg.target_group].flatten(0, 1),
            "frames": obs[cfg.future_obs_group].flatten(0, 1),
        }
        for branch, valid in self._future_masks().items():
            data[f"valid_{branch}"] = valid
        total = data["target"].shape[0]
        num_mb = max(1, total // min(self.cfg.mini_batch_size, total))
        self.estimator.train()
        epochs = -(-self.cfg.estimator_steps // num_mb)  # enough passes for estimator_steps minibatches
        return train_estimator(self.estimator, self.estimator_optimizer, cfg, data, self.storage.num_envs, total,
                               epochs, num_mb, max_updates=self.cfg.estimator_steps)

    def _fit_actor(self, final: bool = False) -> dict[str, float]:
        """The behaviour loss over the aggregate: ``actor_steps`` minibatch steps (+ ``final_actor_steps``
        after the run's last round) on the MLP. Its input [normalize(o_t), z_t] is
        computed once per round: the normalizer and the estimator do not change during the fit, and
        the estimator's forward pass over the long history was half the cost of every step."""
        student = self._raw_student
        flat = self.data["obs"].flatten(0, 1)
        labels = self.data["labels"].flatten(0, 1)
        weights = self.data["weights"].flatten()
        total = labels.shape[0]
        joint = self.cfg.estimator_behavior_lr > 0
        with torch.no_grad():
            if joint:  # o_t normalized once; z_t per minibatch, with its latents' gradient
                latent = torch.cat([student.observed(flat[i:i + LATENT_CHUNK]) for i in range(0, total, LATENT_CHUNK)])
                short = self.data["obs"][student.short_hist_group].flatten(0, 1)
                long = self.data["obs"][student.long_hist_group].flatten(0, 1)
                self.estimator.train()
            else:
                latent = torch.cat([student.get_latent(flat[i:i + LATENT_CHUNK]) for i in range(0, total, LATENT_CHUNK)])
        dist = student.distribution
        mb = min(self.cfg.mini_batch_size, total)
        steps = self.cfg.actor_steps + (self.cfg.final_actor_steps if final else 0)
        params = [p for group in self.optimizer.param_groups for p in group["params"]]
        losses = []
        for _ in range(steps):
            idx = torch.randint(total, (mb,), device=self.device, generator=self.generator)
            x = torch.cat([latent[idx], student.z_with_latent_grad(short[idx], long[idx])], -1) if joint else latent[idx]
            out = student.mlp(x)
            mean = dist.deterministic_output(out) if dist is not None else out  # the Gaussian's mean
            w = weights[idx]
            per_sample = self.loss_fn(mean, labels[idx], reduction="none").mean(-1)
            loss = (per_sample * w).sum() / w.sum()
            self.optimizer.zero_grad()
            loss.backward()
            if self.max_grad_norm:
                nn.utils.clip_grad_norm_(params, self.max_grad_norm)
            self.optimizer.step()
            losses.append(loss.detach())
        # the loss of the round's last steps (the mean over all of them hides how far the fit got)
        tail = torch.stack(losses[-50:]).mean()
        return {"behavior": float(torch.stack(losses).mean()), "behavior_end": float(tail), "actor_steps": float(steps)}

    def train_mode(self) -> None:
        super().train_mode()
        self.critic.train()

    def eval_mode(self) -> None:
        super().eval_mode()
        self.critic.eval()


@dataclasses.dataclass
class RoundStats:
    """What the executed policy did during a round, from the env's own jump bookkeeping, per 20 s
    of world time (the task's episode): jumps, falls (terminations that are not time-outs), the
    apex error per jump, its sign (the mean apex - h_cmd per jump: a student that copies its teacher's
    push short flies low) and the share of landings within the roll/pitch tolerance."""

    jumps_per_20s: float
    falls_per_20s: float
    apex_err_m: float
    landing_success: float
    #: the share of the landings beyond the tolerance nose up (dhim.envs.jumps.LANDING_FAILS)
    nose_up: float = 0.0
    apex_bias_m: float = 0.0


class _Tally:
    """Running totals of jumps, apex error and good landings over ended and running episodes."""

    def __init__(self, env) -> None:
        self.env = env
        z = lambda: torch.zeros((), device=env.device)  # noqa: E731
        self.ended = {"jumps": z(), "apex_err_sum": z(), "landing_successes": z(), "landings_nose_up": z()}
        self.falls = z()
        self.apex_bias_sum, self.landed = z(), z()  # over the jumps that landed: sum of apex - h_cmd, count

    def total(self) -> dict[str, torch.Tensor]:
        env = self.env
        running = {"jumps": env.jump_count, "apex_err_sum": env.apex_err_sum, "landing_successes": env.landing_successes,
                   "landings_nose_up": env.landings_nose_up}
        return {k: self.ended[k] + running[k].sum() for k in self.ended}

    def add(self, dones: torch.Tensor, time_outs: torch.Tensor) -> None:
        last = self.env.last_episode
        d = dones.float()
        for k in self.ended:
            self.ended[k] = self.ended[k] + (last[k] * d).sum()
        self.falls = self.falls + (dones & ~time_outs.bool()).float().sum()

    def add_landings(self) -> None:
        """After a step: the signed apex error of the jumps that landed at it."""
        env = self.env
        self.apex_bias_sum = self.apex_bias_sum + ((env.apex_h - env.h_cmd) * env.last_jump_ended.float()).sum()
        self.landed = self.landed + env.last_jump_ended.float().sum()


class ImitationRunner:
    """Build the task's env and PPO's models (through DhimRunner), then run DAgger rounds;
    checkpoints in the training format (``DhimRunner.save``), with ``provenance`` saying how the
    policy was made."""

    def __init__(self, env, train_cfg: dict, icfg: ImitationCfg, log_dir: str | None = None, device: str = "cpu",
                 config: dict | None = None, machine: str | None = None) -> None:
        from dhim.train import DhimRunner

        icfg.validate()
        self.env, self.icfg, self.log_dir, self.device = env, icfg, log_dir, device
        self.runner = DhimRunner(env, train_cfg, log_dir=log_dir, device=device, config=config)
        ppo = self.runner.alg
        obs = env.get_observations()
        storage = RolloutStorage("distillation", env.num_envs, icfg.steps_per_round, obs, [env.num_actions], device)
        self.teacher = ScriptedTeacher(env, icfg.teacher, adapt=icfg.teacher_adapts, **icfg.teacher_options())
        self.alg = DHDAgger(ppo.actor, self.teacher, storage, ppo.critic, icfg,
                            estimator_optimizer=getattr(ppo, "estimator_optimizer", None),
                            gamma=ppo.gamma, lam=ppo.lam, device=device)
        self.machine = machine
        self.rounds_done = 0
        self.samples_seen = 0
        self.minutes = 0.0
        self.history: list[dict] = []

    def provenance(self) -> dict:
        ic = self.icfg
        return {"method": "imitation", "algorithm": "DAgger (dhim.algo.imitation)", "teacher": ic.teacher,
                "rounds": self.rounds_done, "samples_seen": self.samples_seen,
                "samples_kept": int(self.history[-1]["samples"]) if self.history else 0,
                "minutes": round(self.minutes, 2), "machine": self.machine, "num_envs": self.env.num_envs,
                "imitation": dataclasses.asdict(ic), "last_round": self.history[-1] if self.history else None}

    def save(self, path: str) -> None:
        self.runner.provenance = self.provenance()
        self.runner.save(path)

    def _collect(self, steps: int, teacher_only: bool = False) -> RoundStats:
        """One rollout of ``steps`` policy steps in every world: the DAgger mix (stored for the
        update) or, with ``teacher_only``, the teacher alone (nothing stored); what it did."""
        env, alg = self.env, self.alg
        tally = _Tally(env)
        before = tally.total()
        obs = env.get_observations()
        with torch.inference_mode():
            for _ in range(steps):
                actions = self.teacher(obs) if teacher_only else alg.act(obs)
                obs, rewards, dones, extras = env.step(actions)
                tally.add_landings()
                if teacher_only:
                    self.teacher.reset(dones)
                else:
                    alg.process_env_step(obs, rewards, dones, extras)
                tally.add(dones, extras["time_outs"])
            if not teacher_only:
                alg.compute_returns(obs)
        after = tally.total()
        world_s = env.num_envs * steps * env.dt
        jumps = float(after["jumps"] - before["jumps"])
        return RoundStats(jumps_per_20s=20.0 * jumps / world_s, falls_per_20s=20.0 * float(tally.falls) / world_s,
                          apex_err_m=float(after["apex_err_sum"] - before["apex_err_sum"]) / max(jumps, 1.0),
                          landing_success=float(after["landing_successes"] - before["landing_successes"]) / max(jumps, 1.0),
                          nose_up=float(after["landings_nose_up"] - before["landings_nose_up"]) / max(jumps, 1.0),
                          apex_bias_m=float(tally.apex_bias_sum) / max(float(tally.landed), 1.0))

    def measure_teacher(self, steps: int, print_fn=print) -> RoundStats:
        """The teacher alone in the collection env for ``steps`` policy steps (one line)."""
        t0 = time.perf_counter()
        st = self._collect(steps, teacher_only=True)
        print_fn(f"teacher {self.icfg.teacher}: {self.env.num_envs} worlds x {steps * self.env.dt:.0f} s | jumps/20s "
                 f"{st.jumps_per_20s:.1f} | falls/20s {st.falls_per_20s:.2f} | apex err {st.apex_err_m:.3f} m "
                 f"(apex - h_cmd {st.apex_bias_m:+.3f}) | landing {100 * st.landing_success:.0f}% "
                 f"(nose up {100 * st.nose_up:.0f}%) | {time.perf_counter() - t0:.0f} s", flush=True)
        return st

    def learn(self, rounds: int | None = None, print_fn=print) -> list[dict]:
        """``rounds`` DAgger rounds (default ``imitation.rounds``): collect, update, a progress line;
        a checkpoint every ``save_interval`` rounds and at the end."""
        import os

        alg, ic = self.alg, self.icfg
        rounds = ic.rounds if rounds is None else rounds
        alg.train_mode()
        end = self.rounds_done + rounds
        for r in range(self.rounds_done, end):
            alg.beta = ic.beta_at(r)
            t0 = time.perf_counter()
            st = self._collect(ic.steps_per_round)
            t1 = time.perf_counter()
            losses = alg.update(final=r + 1 == end)
            t2 = time.perf_counter()
            self.rounds_done = r + 1
            self.samples_seen += self.env.num_envs * ic.steps_per_round
            self.minutes += (t2 - t0) / 60.0
            row = {"round": r + 1, "beta": alg.beta, **losses, **dataclasses.asdict(st),
                   "collect_s": t1 - t0, "learn_s": t2 - t1}
            self.history.append(row)
            est = f" | est {losses['est_total']:.3f} (mse h {losses['mse_h']:.4f})" if "est_total" in losses else ""
            print_fn(f"round {r + 1}/{end} | beta {alg.beta:.2f} | samples {int(losses['samples'])} | behavior "
                     f"{losses['behavior']:.4f} (end {losses['behavior_end']:.4f}) | own {losses['own_err']:.3f} (push "
                     f"{losses['own_err_push']:.3f}) | value {losses['value']:.3f}{est} | "
                     f"jumps/20s {st.jumps_per_20s:.1f} | falls/20s {st.falls_per_20s:.2f} | apex err {st.apex_err_m:.3f} m "
                     f"({st.apex_bias_m:+.3f}) | landing {100 * st.landing_success:.0f}% "
                     f"(nose up {100 * st.nose_up:.0f}%) | {t1 - t0:.0f}+{t2 - t1:.0f} s", flush=True)
            if self.log_dir is not None and ((r + 1) % ic.save_interval == 0 or r + 1 == end):
                self.save(os.path.join(self.log_dir, f"model_{r + 1}.pt"))
        return self.history
