"""Training: our rsl-rl runner (sync-light logging, honest timing, checkpoints that carry the
config, resume) and the function behind ``scripts/train.py``."""

from __future__ import annotations

import copy
import datetime
import os
import statistics
import time
import warnings
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from rsl_rl.runners import OnPolicyRunner

from dhim.checkpoint import (  # noqa: F401  (re-exported: dhim.train.load_checkpoint etc. keep working)
    CHECKPOINT_VERSION,
    RESUME_MUTABLE,
    config_for_resume,
    find_checkpoint,
    load_checkpoint,
)
from dhim.algo.actor import action_std, set_action_std
from dhim.config import BC_KEYS, build_env_cfg, build_runner_cfg, resolve_device_and_envs, reward_preset
from dhim.utils.config import ConfigError, to_dict
from dhim.utils.profile import machine_name


def _sync(device: str) -> None:
    if str(device).startswith("cuda"):
        torch.cuda.synchronize()


class DhimRunner(OnPolicyRunner):
    """rsl-rl's OnPolicyRunner with our loop around its algorithm API.

    Differences that matter: the rollout never waits for the host (episode statistics are
    accumulated on the device by the env and read once per iteration); collection and
    learning times are measured with a device sync at their boundaries, so they are true;
    checkpoints hold the resolved config and the number of completed iterations, and
    ``load`` continues from the next iteration; one progress line per iteration; TensorBoard
    gets every reward term, estimator loss/MSE, terrain level distribution, survival/landing
    metrics, throughput and the simulator's overflow/NaN counters.
    """

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu",
                 config: dict | None = None, print_every: int = 1, time_limit_s: float | None = None):
        super().__init__(env, train_cfg, log_dir=None, device=device)  # no rsl-rl log writer
        self.log_dir = log_dir
        self.config = config or {}
        self.print_every = print_every
        self.writer = None
        self.last_collect_time = 0.0
        self.last_learn_time = 0.0
        self._iter_times: list[float] = []
        n = env.num_envs
        self._ret = torch.zeros(n, device=device)
        self._ret_acc = torch.zeros(2, device=device)
        self.total_steps = 0
        self.total_time = 0.0
        self.time_limit_s = time_limit_s  #: stop (with a checkpoint) once a learn() call ran this long
        self.stop_requested = False  #: set by SIGTERM/SIGINT: finish the iteration, save, return
        self._overflow_warned = False
        #: how the policy was made (saved in every checkpoint): PPO from scratch, a fine-tune of an
        #: ``init=`` checkpoint, or imitation (dhim.algo.imitation); a resume keeps its checkpoint's
        self.provenance: dict = {"method": "ppo"}
        #: with ``init_freeze_actor=K``: the policy is held fixed (DHPPO.freeze_actor) until this iteration
        self.freeze_actor_until = 0
        #: with ``bc_coef=c``: (c, first iteration, iterations): the behaviour-cloning term's weight is c
        #: from the actor's release, decaying linearly to 0 over ``iterations`` (0: constant)
        self.bc_schedule: tuple[float, int, int] | None = None
        from dhim.sim import mjw_fixes, simulator  # noqa: F401  (importing simulator applies the fix)

        #: whether mujoco-warp's heightfield fix was on in this process (checkpoint, TensorBoard)
        self.mjw_hfield_fix = (mjw_fixes.STATUS or mjw_fixes.ensure()).as_dict()

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's multi-GPU setup (NCCL, one ``cuda:<local rank>`` per process); with
        ``device=cpu`` the same multi-process run on the CPU over gloo (tests, CPU smoke runs).
        The rank layout comes from torchrun's environment (WORLD_SIZE, RANK, LOCAL_RANK,
        MASTER_ADDR/PORT) either way."""
        world = int(os.getenv("WORLD_SIZE", "1"))
        if world <= 1 or str(self.device).startswith("cuda"):
            super()._configure_multi_gpu()
            return
        import torch.distributed as dist

        self.gpu_world_size = world
        self.is_distributed = True
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.gpu_global_rank = int(os.getenv("RANK", "0"))
        self.cfg["multi_gpu"] = {"global_rank": self.gpu_global_rank, "local_rank": self.gpu_local_rank,
                                 "world_size": world}
        if not dist.is_initialized():
            dist.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world)

    def _agree_stop(self, local: bool) -> bool:
        """Whether to stop after this iteration, decided by all ranks together: a SIGTERM or a
        time limit on any one rank stops every rank at the same iteration (a rank that left
        the loop alone would leave the others waiting in the next gradient all-reduce). One
        tiny all-reduce per iteration, only when distributed."""
        if not self.is_distributed:
            return local
        import torch.distributed as dist

        flag = torch.tensor([1.0 if local else 0.0], device=self.device)
        dist.all_reduce(flag, op=dist.ReduceOp.MAX)
        return bool(flag.item() > 0.0)

    @property
    def is_main(self) -> bool:
        return getattr(self, "gpu_global_rank", 0) == 0

    # ------------------------------------------------------------------ loop
    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
        env, alg, dev = self.env, self.alg, self.device
        if init_at_random_ep_len:
            env.episode_length_buf = torch.randint_like(env.episode_length_buf, high=int(env.max_episode_length))
        if self.log_dir is not None and self.is_main and self.writer is None:
            from torch.utils.tensorboard import SummaryWriter

            os.makedirs(self.log_dir, exist_ok=True)
            self.writer = SummaryWriter(log_dir=self.log_dir, flush_secs=10)
        if self.writer is not None:  # was the heightfield fix on (1) or not (0), and why
            fix = self.mjw_hfield_fix
            self.writer.add_scalar("Sim/mjw_hfield_fix", 1.0 if fix["applied"] else 0.0, self.current_learning_iteration)
            self.writer.add_text("Sim/mjw_hfield_fix", f"{fix['state']} (mujoco-warp {fix['mujoco_warp_version']}): "
                                 f"{fix['reason']}", self.current_learning_iteration)
        obs = env.get_observations().to(dev)
        alg.train_mode()
        if self.is_distributed:
            alg.broadcast_parameters()
        start = self.current_learning_iteration
        end = start + num_learning_iterations
        steps_per_it = self.cfg["num_steps_per_env"] * env.num_envs * self.gpu_world_size
        t_start = time.perf_counter()
        for it in range(start, end):
            if (self.freeze_actor_until or getattr(alg, "inputs_held", False)) and hasattr(alg, "freeze_actor"):
                alg.freeze_actor(it < self.freeze_actor_until)  # (re)applies inputs_held to the normalizer
            if self.bc_schedule is not None:
                alg.bc_coef = self.bc_coef_at(it)
            _sync(dev)
            t0 = time.perf_counter()
            with torch.inference_mode():
                for _ in range(self.cfg["num_steps_per_env"]):
                    actions = alg.act(obs)
                    obs, rewards, dones, extras = env.step(actions.to(env.device))
                    obs, rewards, dones = obs.to(dev), rewards.to(dev), dones.to(dev)
                    alg.process_env_step(obs, rewards, dones, extras)
                    d = dones.float()
                    ret = self._ret + rewards
                    self._ret_acc = self._ret_acc + torch.stack([(ret * d).sum(), d.sum()])
                    self._ret = ret * (1.0 - d)
                _sync(dev)
                t1 = time.perf_counter()
                alg.compute_returns(obs)
            loss_dict = alg.update()
            _sync(dev)
            t2 = time.perf_counter()
            if self.cfg.get("check_for_nan", True):
                bad = [k for k, v in obs.items() if not torch.isfinite(v).all()]
                if bad:
                    raise RuntimeError(f"non-finite observations in groups {bad} at iteration {it}")
            self.current_learning_iteration = it + 1
            self.last_collect_time, self.last_learn_time = t1 - t0, t2 - t1
            self.total_steps += steps_per_it
            self.total_time += t2 - t0
            self._iter_times.append(t2 - t0)
            self._log(it, end, steps_per_it, loss_dict)
            out_of_time = self.time_limit_s is not None and time.perf_counter() - t_start > self.time_limit_s
            why = "stop requested" if self.stop_requested else f"time limit {self.time_limit_s:.0f} s" if out_of_time else None
            stop = self._agree_stop(why is not None)
            if self.log_dir is not None and self.is_main:
                if (it + 1) % self.cfg["save_interval"] == 0 or it + 1 == end or stop:
                    self.save(os.path.join(self.log_dir, f"model_{it + 1}.pt"))
            if stop:
                who = f"rank {self.gpu_global_rank}: " if self.is_distributed else ""
                print(f"[dhim] {who}{why or 'another rank stopped'}: stopped after iteration {it + 1} "
                      "(checkpoint saved; resume= continues)", flush=True)
                break
        if self.writer is not None:
            self.writer.flush()

    # ------------------------------------------------------------------ logging
    def _warn_overflow_once(self, ep: dict, it: int) -> None:
        """One warning per run, with the counts, when worlds were reset for a buffer overflow
        (every iteration's count is in TensorBoard under Sim/reset_overflow_*)."""
        n = ep.get("reset_overflow_worlds", 0.0)
        if n <= 0 or self._overflow_warned or not hasattr(self.env, "sim"):
            return
        self._overflow_warned = True
        sim = self.env.sim
        rows, pool = ep.get("reset_overflow_rows_worlds", 0.0), ep.get("reset_overflow_pool_worlds", 0.0)
        warnings.warn(
            f"iteration {it + 1}: {n:.0f} world(s) overflowed mujoco-warp's buffers and were reset as failures "
            f"with zero reward ({rows:.0f} past njmax={sim.njmax} constraint rows per world, {pool:.0f} with the "
            f"contact pool full: nconmax={sim.nconmax} per world, naconmax={sim.d.naconmax} in all; the rest: "
            f"height-field/CCD limits). Raise them with task.sim.njmax=<rows> / task.sim.nconmax=<contacts> "
            "(dhim-contact-budget measures the need). Counted every iteration under "
            "Sim/reset_overflow_worlds; this warning is shown once per run.", RuntimeWarning, stacklevel=2)

    def _log(self, it: int, end: int, steps_per_it: int, loss_dict: dict) -> None:
        env = self.env
        ep = env.pop_episode_stats() if hasattr(env, "pop_episode_stats") else {}
        self._warn_overflow_once(ep, it)
        s, c = self._ret_acc.tolist()
        self._ret_acc = torch.zeros(2, device=self.device)
        if c > 0:
            ep["return"] = s / c
        it_time = self.last_collect_time + self.last_learn_time
        fps = steps_per_it / max(it_time, 1e-9)
        recent = self._iter_times[-20:]
        eta = statistics.mean(recent) * (end - it - 1)
        self.last_episode_stats = ep
        self.last_loss = loss_dict
        if self.writer is not None:
            w = self.writer
            for k, v in ep.items():
                if k.startswith("reset_"):
                    w.add_scalar(f"Sim/{k}", v, it)
                elif k == "return":
                    w.add_scalar("Train/mean_reward", v, it)
                else:
                    w.add_scalar(f"Episode/{k}", v, it)
            if "episode_s" in ep:
                w.add_scalar("Train/mean_episode_length", ep["episode_s"] / env.dt, it)
                w.add_scalar("Train/mean_reward/time", ep.get("return", 0.0), int(self.total_time))
            for k, v in loss_dict.items():
                w.add_scalar(f"Loss/{k}", v, it)
            if self.bc_schedule is not None:
                w.add_scalar("Loss/bc_coef", self.alg.bc_coef, it)
            w.add_scalar("Loss/learning_rate", self.alg.learning_rate, it)
            w.add_scalar("Policy/mean_std", float(self.alg.get_policy().output_std.detach().mean()), it)
            w.add_scalar("Perf/total_fps", fps, it)
            w.add_scalar("Perf/collection_time", self.last_collect_time, it)
            w.add_scalar("Perf/learning_time", self.last_learn_time, it)
            w.add_scalar("Perf/wall_time_s", self.total_time, it)
            cur = getattr(env, "curriculum", None)
            if cur is not None:
                w.add_scalar("Terrain/mean_level", float(cur.mean_level()), it)
                w.add_histogram("Terrain/level", cur.levels.float().cpu(), it)
            rep = env.sim.overflow_report() if hasattr(env, "sim") else {}
            for k, v in rep.items():
                w.add_scalar(f"Sim/overflow_{k}", v, it)
        if self.is_main and (it % self.print_every == 0 or it + 1 == end):
            parts = [f"it {it + 1}/{end}", f"{fps / 1000:.1f}k steps/s",
                     f"reward {ep['return']:.2f}" if "return" in ep else "reward -",
                     f"ep len {ep['episode_s'] / env.dt:.0f}" if "episode_s" in ep else "ep len -"]
            if "survival_s" in ep:
                parts.append(f"survival {ep['survival_s']:.1f}s")
            if "landing_success" in ep:
                parts.append(f"landing {100 * ep['landing_success']:.0f}%")
            if "terrain_level" in ep:
                parts.append(f"level {ep['terrain_level']:.2f}")
            if "est_total" in loss_dict:
                parts.append(f"est {loss_dict['est_total']:.3f}")
            if "jumps" in ep:
                parts.append(f"jumps {ep['jumps']:.1f}")
            if "bc_loss" in loss_dict:
                parts.append(f"bc {loss_dict['bc_loss']:.3f} x {self.alg.bc_coef:.2g}")
            parts.append(f"lr {self.alg.learning_rate:.1e}")
            parts.append(f"ETA {datetime.timedelta(seconds=int(eta))}")
            print(" | ".join(parts), flush=True)

    # ------------------------------------------------------------------ checkpoints
    def save(self, path: str, infos: dict | None = None) -> None:
        d = self.alg.save()
        d.update({
            "iter": self.current_learning_iteration,  # completed iterations
            "infos": infos,
            "config": self.config,
            "runner_cfg": copy.deepcopy(self.cfg),
            "env_cfg": to_dict(self.env.cfg) if hasattr(self.env.cfg, "__dataclass_fields__") else None,
            "dhim_checkpoint_version": CHECKPOINT_VERSION,
            "total_steps": self.total_steps,
            "total_time_s": self.total_time,
            "mjw_hfield_fix": self.mjw_hfield_fix,  # the fix's state in the process that wrote this
            "provenance": copy.deepcopy(self.provenance),
        })
        cur = getattr(self.env, "curriculum", None)
        if cur is not None and cur.enabled:  # a resume goes on from these levels (TerrainCurriculum.load_state_dict)
            d["terrain_curriculum"] = cur.state_dict()
        tmp = path + ".tmp"
        torch.save(d, tmp)
        os.replace(tmp, path)  # never leave a half-written checkpoint behind

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None) -> dict:
        ck = load_checkpoint(path, map_location=map_location or self.device)
        self.alg.load(ck, load_cfg, strict)
        self.current_learning_iteration = int(ck["iter"])
        self.total_steps = int(ck.get("total_steps", 0))
        self.total_time = float(ck.get("total_time_s", 0.0))
        self.provenance = ck.get("provenance") or {"method": "ppo"}
        cur = getattr(self.env, "curriculum", None)
        if cur is not None and cur.enabled and ck.get("terrain_curriculum") is not None:
            print(f"[dhim] {cur.load_state_dict(ck['terrain_curriculum'])}", flush=True)
        return ck

    def init_from(self, path: str, std: float | None = None, freeze_actor: int = 0) -> dict:
        """Start this (new) run from another checkpoint's actor (MLP, estimator, o_t normalizer, std)
        and critic (MLP, normalizer): ``train.py init=<run dir or .pt>``. Not a resume: the
        optimizers, the learning-rate schedule and the iteration count start afresh. ``std``: the
        Gaussian's starting std (None: the checkpoint's); ``freeze_actor``: hold the policy fixed
        for that many iterations while the critic settles. A checkpoint whose observation layout,
        action size or estimator differs is refused, naming the first tensor that does not fit."""
        ck = load_checkpoint(path, map_location=self.device)
        alg = self.alg
        for part, model in (("actor", alg.actor), ("critic", alg.critic)):
            key = f"{part}_state_dict"
            if key not in ck:
                raise ConfigError(f"init={path}: the checkpoint has no {key}")
            check_state_dict_fits(model.state_dict(), ck[key], f"init={path}: its {part}")
            model.load_state_dict(ck[key], strict=True)
        if std is not None:
            set_action_std(alg.actor, float(std))
        self.freeze_actor_until = int(freeze_actor)
        self.provenance = {"method": "ppo", "init": str(path), "init_iteration": int(ck["iter"]),
                           "init_provenance": ck.get("provenance") or {"method": "ppo"},
                           "init_std": std, "init_freeze_actor": int(freeze_actor)}
        return ck


    def bc_labels(self) -> dict:
        """The scripted teacher's label options for a behaviour-cloning term: those of the imitation this
        run started from (``init=``, directly or through fine-tunes of it; kept in the provenance, so a
        resume gets them too), so that PPO is
        held to the labels its actor was fit on; for a run not started from an imitation, the push-off
        labelled until the lift-off, no hold, no height offset, no roll gain. Never the per-landing corrections."""
        from dhim.algo.imitation_config import imitation_keys_of, teacher_options_of

        # the imitation down the init= chain: a fine-tune of a fine-tune (the shipped checkpoint is one) too
        return teacher_options_of(imitation_keys_of(self.provenance.get("init_provenance")))

    def use_bc_teacher(self, teacher: str, coef: float, iterations: int = 0, push_weight: float = 4.0,
                       start: int = 0) -> None:
        """Add a scripted teacher's behaviour-cloning term to PPO's loss (``train.py bc_coef=c``,
        DHPPO.set_bc_teacher): the teacher labels every rollout state (with ``bc_labels()``'s options,
        without its per-landing corrections), and the term weighs c from iteration ``start`` (the actor's
        release), decaying linearly to 0 over ``iterations`` (0: c throughout). Keeps a fine-tuned
        imitation from being unlearned while PPO improves it (docs/imitation.md)."""
        from dhim.algo.imitation import ScriptedTeacher

        self.alg.set_bc_teacher(ScriptedTeacher(self.env, teacher, adapt=False, **self.bc_labels()),
                                push_weight=push_weight)
        self.bc_schedule = (float(coef), int(start), int(iterations))

    def bc_coef_at(self, it: int) -> float:
        """The behaviour-cloning weight at iteration ``it`` (0-based) of ``bc_schedule``."""
        coef, start, iterations = self.bc_schedule
        if iterations <= 0:
            return coef
        return coef * min(1.0, max(0.0, 1.0 - (it - start) / iterations))


def check_state_dict_fits(model_sd: dict, saved_sd: dict, where: str) -> None:
    """A ConfigError naming what differs when ``saved_sd`` cannot be loaded into a model whose state
    dict is ``model_sd``: missing/unexpected tensors (another estimator variant or architecture), or
    a shape that differs (the observation layout: an input layer or a normalizer; the action size:
    the last layer or the std)."""
    missing = [k for k in model_sd if k not in saved_sd]
    extra = [k for k in saved_sd if k not in model_sd]
    if missing or extra:
        raise ConfigError(f"{where} is another model: {len(missing)} tensors missing (e.g. {missing[:2]}), "
                          f"{len(extra)} unexpected (e.g. {extra[:2]}): a different estimator variant or network")
    output_layer = _output_layer(model_sd)
    for k, v in model_sd.items():
        if tuple(saved_sd[k].shape) != tuple(v.shape):
            what = ("the action size" if k.startswith("distribution") or k.startswith(output_layer)
                    else "the observation layout or the network")
            raise ConfigError(f"{where} does not fit this run: {k} is {tuple(saved_sd[k].shape)} in the checkpoint, "
                              f"{tuple(v.shape)} here ({what} differs)")


def _output_layer(sd: dict) -> str:
    """The key prefix of an rsl-rl model's output layer (``mlp.<last index>.``: its size is the output's)."""
    layers = {int(k.split(".")[1]) for k in sd if k.startswith("mlp.") and k.split(".")[1].isdigit()}
    return f"mlp.{max(layers)}." if layers else "mlp.?."


def make_runner(cfg: DictConfig, env, log_dir: str | None, device: str | None = None) -> DhimRunner:
    runner_cfg = build_runner_cfg(cfg)
    limit = cfg.get("time_limit_min")
    return DhimRunner(env, runner_cfg, log_dir=log_dir, device=device or env.device,
                      config=OmegaConf.to_container(cfg, resolve=True),
                      time_limit_s=None if limit is None else 60.0 * float(limit))


#: the header line of a run's config.yaml that records the heightfield fix (a YAML comment, so the
#: file stays a plain config; ``fix_from_config_yaml`` reads it back)
FIX_HEADER = "# mjw_hfield_fix: "


def config_yaml(cfg: DictConfig, fix) -> str:
    """A run's config.yaml: the resolved config, headed by whether mujoco-warp's heightfield fix was on."""
    import json

    return (f"{FIX_HEADER}{json.dumps(fix.as_dict(), sort_keys=True)}\n"
            f"# ({fix.describe()})\n" + OmegaConf.to_yaml(cfg, resolve=True))


def fix_from_config_yaml(text: str) -> dict | None:
    """The heightfield fix's record in a run's config.yaml (None for runs written before it)."""
    import json

    for line in text.splitlines():
        if line.startswith(FIX_HEADER):
            return json.loads(line[len(FIX_HEADER):])
    return None


def _require_hfield_fix(cfg: DictConfig, env_cfg, ckpt: str | None):
    """Refuse to train on a heightfield when mujoco-warp's fix is not in place (unless the user
    opted out: allow_unfixed_hfield=true or DHIM_MJW_HFIELD_FIX=0); say so when a resumed run's
    checkpoint was trained in another state."""
    from dhim.sim import mjw_fixes, simulator  # noqa: F401  (importing simulator applies the fix)

    fix = mjw_fixes.require(bool(cfg.get("allow_unfixed_hfield", False)),
                            has_heightfield=env_cfg.terrain.kind != "plane")
    if ckpt is not None:
        then = load_checkpoint(ckpt).get("mjw_hfield_fix")
        if then is not None and then.get("state") != fix.state:
            print(f"[dhim] note: {ckpt} was trained with the heightfield fix {then.get('state')} (mujoco-warp "
                  f"{then.get('mujoco_warp_version')}); this run has it {fix.state}", flush=True)
    return fix


def train(cfg: DictConfig, run_dir: str, overrides: list[str] | None = None) -> DhimRunner:
    """The main job: build env and runner, resume if asked, learn, checkpoint. ``overrides``
    are the command-line ones (a resumed run checks them against its checkpoint)."""
    from dhim.envs.lunar_pronk import LunarPronkEnv

    ckpt = None
    given = {ov.lstrip("+~").split("=", 1)[0] for ov in overrides or []}
    if cfg.get("resume") and "init" in given:
        raise ConfigError("init= starts a new run from a checkpoint's networks, resume= continues a run: pass one")
    init = find_checkpoint(str(cfg.init)) if cfg.get("init") and not cfg.get("resume") else None
    if cfg.get("resume"):
        ckpt = find_checkpoint(str(cfg.resume))
        cfg = config_for_resume(cfg, ckpt, overrides)
        if Path(str(cfg.resume)).is_dir():
            run_dir = str(cfg.resume)  # keep writing into the run being continued
    rank = int(os.getenv("RANK", "0"))
    world = int(os.getenv("WORLD_SIZE", "1"))
    if world > 1 and str(cfg.device) != "cpu":  # one GPU per rank (device=cpu: gloo, see DhimRunner)
        local = int(os.getenv("LOCAL_RANK", "0"))
        cfg.device = f"cuda:{local}"
        torch.cuda.set_device(local)
    device, num_envs = resolve_device_and_envs(cfg)
    env_cfg = build_env_cfg(cfg, num_envs=num_envs)
    fix = _require_hfield_fix(cfg, env_cfg, ckpt)
    if world > 1:  # different seeds per rank, one simulator per rank on its own GPU
        import dataclasses

        env_cfg = dataclasses.replace(env_cfg, seed=env_cfg.seed + 1000 * rank)
    torch.manual_seed(env_cfg.seed)
    log_dir = str(cfg.log_dir) if cfg.get("log_dir") else run_dir
    if rank == 0:
        os.makedirs(log_dir, exist_ok=True)
        (Path(log_dir) / "config.yaml").write_text(config_yaml(cfg, fix))
    print(f"[dhim] device {device}, {num_envs} envs, terrain {env_cfg.terrain.kind}, "
          f"estimator {cfg.estimator.variant}, reward {reward_preset(env_cfg.reward)}, "
          f"sim2real {env_cfg.sim2real.name}; run dir {log_dir}", flush=True)
    print(f"[dhim] {fix.describe()}", flush=True)
    env = LunarPronkEnv(env_cfg, device=device, episode_extras="accumulate")
    runner = make_runner(cfg, env, log_dir=log_dir if rank == 0 else None, device=device)

    def _request_stop(signum, frame):  # SIGTERM/SIGINT: save at the end of this iteration
        runner.stop_requested = True

    import signal

    previous = {sig: signal.signal(sig, _request_stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        if ckpt is not None:
            runner.load(ckpt)
            print(f"[dhim] resumed {ckpt}: {runner.current_learning_iteration} iterations done", flush=True)
        elif init is not None:
            std = cfg.get("init_std")
            runner.init_from(init, std=None if std is None else float(std),
                             freeze_actor=int(cfg.get("init_freeze_actor") or 0))
            how = runner.provenance["init_provenance"].get("method", "ppo")
            print(f"[dhim] init from {init} ({how}): actor, estimator, normalizers and critic loaded; fresh "
                  f"optimizers and lr schedule; action std {action_std(runner.alg.actor):.3f}; the policy held "
                  f"fixed for {runner.freeze_actor_until} iterations", flush=True)
        if cfg.get("init_hold_inputs"):
            runner.alg.hold_inputs(True)
            print("[dhim] the actor's inputs held as loaded: no estimator update, no o_t normalizer statistics",
                  flush=True)
            if ckpt is None:
                runner.provenance["init_hold_inputs"] = True
        if float(cfg.get("bc_coef") or 0.0) > 0.0:
            runner.use_bc_teacher(str(cfg.bc_teacher), float(cfg.bc_coef), int(cfg.bc_iterations),
                                  float(cfg.bc_push_weight), start=int(cfg.get("init_freeze_actor") or 0))
            labels = ", ".join(f"{k} {v}" for k, v in runner.bc_labels().items())
            print(f"[dhim] behaviour-cloning term of the scripted {cfg.bc_teacher} in PPO's loss: weight "
                  f"{float(cfg.bc_coef):g}" + (f", to 0 over {int(cfg.bc_iterations)} iterations" if int(cfg.bc_iterations)
                                               else " throughout") + f"; its labels: {labels}", flush=True)
            if ckpt is None:
                runner.provenance["bc"] = {k: cfg.get(k) for k in BC_KEYS}
        # the machines it ran on, in order (a resume elsewhere appends): its numbers are the card's
        here, runs_on = machine_name(runner.device), runner.provenance.setdefault("machines", [])
        if not runs_on or runs_on[-1] != here:
            runs_on.append(here)
        todo = int(cfg.max_iterations) - runner.current_learning_iteration
        if todo > 0:
            runner.learn(todo, init_at_random_ep_len=ckpt is None)
        else:
            print(f"[dhim] nothing to do: {runner.current_learning_iteration} >= max_iterations={cfg.max_iterations}")
    finally:  # the caller's handlers back (train() may run inside a longer-lived process)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if runner.is_distributed and torch.distributed.is_initialized():
            torch.distributed.destroy_process_group()
    return runner
