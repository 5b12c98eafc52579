"""Throughput benchmarks. One JSON line per configuration, on stdout; nothing else goes there
(rsl-rl's model printout, the runner's progress lines, warp's messages: stderr), so
``dhim-bench ... > rows.jsonl`` is JSON lines.

  dhim-bench --num-envs 1024 4096 8192 --terrain plane rough curriculum --mode physics env policy ppo
  (or python scripts/bench.py ...)   [--sim cone=pyramidal impratio=1 ...: SimCfg keys, key=value]

Modes:
  physics  raw simulator: one graph launch = decimation physics steps, PD holding the stance
  env      LunarPronkEnv.step with random actions (physics + state + reward + resets + obs + histories)
  policy   env + the actor (with estimators) choosing the actions, under inference_mode
  ppo      PPO iterations (collection + learning, estimator update included) via our runner
Terrains: plane; rough (80 x 160 m hfield of 5 cm uniform noise at 0.1 m, the reference's
raw-physics case; physics mode only); curriculum (our 10 x 20 lunar grid). The env, policy and
ppo modes run on the task's terrains only: there ``rough`` runs the curriculum terrain, and the
row says ``curriculum`` (asked for both, it runs once). Speed numbers are only meaningful on a
GPU; say which card produced them (the JSON carries it).

``--profile`` (mode ppo): per timed iteration, where the time goes, one JSON line per part
(``"mode": "ppo_profile"``, ``part``, ``s_per_iteration``, ``calls_per_iteration``, ``clock``):
collection = ``act`` (actor with estimators + critic) + ``env_step`` + ``process_env_step`` +
``collection_other`` (the runner's return bookkeeping, the loop); learning = ``compute_returns``
+ ``update`` (= ``ppo_update`` + ``estimator_update`` + ``kl_logged`` + ``host_read``, the
logged-KL passes and the one host read of the loss values); ``logging`` (the runner's
per-iteration logging, outside its timed collection/learning). On CUDA the parts are CUDA events
on the current stream (``clock: cuda_events``: no extra host sync); on the CPU, wall clock
(``cpu_wall_clock``: a smoke test of the hooks, not a measurement). The ppo row then also
carries ``update_host_syncs``: the synchronizing calls of one more (untimed) ``update()``.

The env and policy rows carry ``sync_check``: on CUDA, three steps under torch's sync debug
mode ("error"); on the CPU, the torch calls of three steps that would synchronise on CUDA
(dhim.utils.sync_check.HostSyncRecorder).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
import warnings

import numpy as np
import torch

from dhim.utils import jsonio


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _card(device: str) -> str:
    return torch.cuda.get_device_name(0) if device.startswith("cuda") else "cpu"


def _gpu_mem(device: str) -> dict:
    if not device.startswith("cuda"):
        return {}
    free, total = torch.cuda.mem_get_info()
    return {"gpu_mem_used_gib": round((total - free) / 2**30, 3),
            "torch_peak_alloc_gib": round(torch.cuda.max_memory_allocated() / 2**30, 3)}


def bench_physics(args, n: int, terrain: str) -> dict:
    from dhim.sim.config import SimCfg
    from dhim.sim.model import HeightField
    from dhim.sim.simulator import Simulator
    from dhim.utils.config import from_dict, parse_overrides

    hf = None
    if terrain == "rough":
        rng = np.random.default_rng(0)
        hf = HeightField(rng.uniform(0, 0.05, (801, 1601)).astype(np.float32), 0.1, x0=-40.0, y0=-80.0)
    elif terrain == "curriculum":
        from dhim.terrain import TerrainCfg, generate_terrain

        tm = generate_terrain(TerrainCfg())
        hf = HeightField(tm.heights_m, tm.cell_size_m)
    cfg = from_dict(SimCfg, parse_overrides(args.sim), "sim")
    t0 = time.time()
    sim = Simulator(cfg, n, hf, args.device)
    if hf is not None:  # spread the robots over the terrain
        g = torch.Generator(device=sim.device).manual_seed(0)
        sx, sy = hf.size_m
        q = sim.qpos.clone()
        q[:, 0] = hf.x0 + 2 + (sx - 4) * torch.rand(n, device=sim.device, generator=g)
        q[:, 1] = hf.y0 + 2 + (sy - 4) * torch.rand(n, device=sim.device, generator=g)
        q[:, 2] = sim.stance_qpos_t[2] + 0.02 + sim.heights.height_at(q[:, :2])
        sim.reset_worlds(torch.ones(n, dtype=torch.bool, device=sim.device), q, torch.zeros_like(sim.qvel))
    ctrl = sim.stance_ctrl_t.expand(n, -1).contiguous()
    for _ in range(args.warmup):
        sim.step(ctrl)
    _sync(sim.device)
    setup = time.time() - t0
    t0 = time.time()
    for _ in range(args.steps):
        sim.step()
    _sync(sim.device)
    el = time.time() - t0
    nacon, nefc = sim.contact_counts()
    return {"physics_steps_per_s": n * args.steps * sim.decimation / el, "policy_steps_per_s": n * args.steps / el,
            "contacts_per_world": nacon / n, "max_nefc": nefc, "overflow": sim.overflow_report(),
            "setup_s": round(setup, 1), "device": sim.device}


def task_terrain(mode: str, terrain: str) -> str:
    """The terrain a (mode, terrain) row really runs on: the env-based modes know only the
    task's terrain groups, so ``rough`` means the curriculum there."""
    return terrain if mode == "physics" or terrain == "plane" else "curriculum"


def _make_env(args, n: int, terrain: str):
    from dhim.config import build_env_cfg, compose

    overrides = [f"num_envs={n}", f"terrain={task_terrain('env', terrain)}", f"device={args.device}"]
    overrides += [f"task.sim.{kv}" for kv in (args.sim or [])]
    cfg = compose(overrides)
    from dhim.envs.lunar_pronk import LunarPronkEnv

    env = LunarPronkEnv(build_env_cfg(cfg), device=args.device, episode_extras="accumulate")
    return cfg, env


def bench_env(args, n: int, terrain: str, with_policy: bool) -> dict:
    t0 = time.time()
    cfg, env = _make_env(args, n, terrain)
    dev = env.device
    actor = None
    if with_policy:
        from dhim.train import make_runner

        runner = make_runner(cfg, env, log_dir=None)
        actor = runner.alg.get_policy()
        actor.eval()
    g = torch.Generator(device=dev).manual_seed(0)

    def actions(obs):
        if actor is not None:
            return actor(obs)
        return torch.randn(n, 12, device=dev, generator=g) * 0.5

    obs = env.get_observations()
    sync_check = None
    with torch.inference_mode():
        for _ in range(args.warmup):
            obs, *_ = env.step(actions(obs))
        _sync(dev)
        if dev.startswith("cuda"):  # prove the step path never waits for the host
            torch.cuda.set_sync_debug_mode("error")
            try:
                for _ in range(3):
                    obs, *_ = env.step(actions(obs))
                sync_check = "no host sync in env.step" + (" + policy" if actor is not None else "")
            except RuntimeError as e:
                sync_check = f"host sync: {str(e).splitlines()[0][:160]}"
            finally:
                torch.cuda.set_sync_debug_mode("default")
        else:  # the CPU never waits: record the calls that would on CUDA
            from dhim.utils.sync_check import HostSyncRecorder

            with HostSyncRecorder() as rec:
                for _ in range(3):
                    obs, *_ = env.step(actions(obs))
            what = "env.step" + (" + policy" if actor is not None else "")
            sync_check = (f"no host-sync call in {what} (CPU torch-call check)" if not rec.events
                          else f"host sync: {rec.events[0][0]} at {rec.events[0][1]} ({len(rec.events)} calls)")
        setup = time.time() - t0
        t0 = time.time()
        for _ in range(args.steps):
            obs, *_ = env.step(actions(obs))
        _sync(dev)
        el = time.time() - t0
    stats = env.pop_episode_stats()
    return {"env_steps_per_s": n * args.steps / el, "setup_s": round(setup, 1), "device": dev, "sync_check": sync_check,
            "reset_nonfinite_worlds": stats.get("reset_nonfinite_worlds"), "reset_overflow_worlds": stats.get("reset_overflow_worlds")}


def bench_ppo(args, n: int, terrain: str) -> dict:
    from dhim.train import make_runner
    from dhim.utils.profile import NULL_TIMER, SectionTimer

    t0 = time.time()
    cfg, env = _make_env(args, n, terrain)
    runner = make_runner(cfg, env, log_dir=None)
    runner.learn(1)  # warm-up iteration (graph capture, allocator)
    _sync(env.device)
    setup = time.time() - t0
    timer = None
    if args.profile:
        timer = SectionTimer(env.device)
        alg = runner.alg
        for obj, method in ((alg, "act"), (env, "step"), (alg, "process_env_step"), (alg, "compute_returns"),
                            (alg, "update"), (runner, "_log")):
            timer.wrap(obj, method, {"step": "env_step", "_log": "logging"}.get(method))
        if hasattr(alg, "timer"):
            alg.timer = timer  # DHPPO's own sections inside update()
    times = []
    for _ in range(args.iterations):
        runner.learn(1)
        times.append((runner.last_collect_time, runner.last_learn_time))
    c, l = np.median(np.array(times), axis=0)
    steps = n * runner.cfg["num_steps_per_env"]
    res = {"collect_s": float(c), "learn_s": float(l), "iteration_s": float(c + l),
           "steps_per_iteration": steps, "total_steps_per_s": steps / float(c + l), "setup_s": round(setup, 1),
           "device": env.device}
    if timer is not None:
        parts = timer.summary(per=args.iterations)
        timer.unwrap_all()
        if hasattr(runner.alg, "timer"):
            runner.alg.timer = NULL_TIMER
        res.update(_update_sync_count(runner))
        mean_c = float(np.mean([t[0] for t in times]))
        known = sum(parts.get(k, {"s": 0.0})["s"] for k in ("act", "env_step", "process_env_step"))
        parts["collection_other"] = {"s": mean_c - known, "calls": 1.0}
        res["profile"] = [{"part": k, "s_per_iteration": round(v["s"], 6), "calls_per_iteration": v["calls"],
                           "clock": timer.clock} for k, v in parts.items()]
    return res


def _update_sync_count(runner) -> dict:
    """One more iteration with the algorithm's update() under a sync check: on CUDA torch's sync
    debug mode ("warn", one warning per synchronizing call, counted); on the CPU the torch calls
    that would synchronise on CUDA (HostSyncRecorder). Not timed."""
    alg, dev = runner.alg, str(runner.device)
    inner, count = alg.update, {}

    def checked():
        if dev.startswith("cuda"):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                torch.cuda.set_sync_debug_mode("warn")
                try:
                    out = inner()
                finally:
                    torch.cuda.set_sync_debug_mode("default")
            count["n"] = sum("synchroniz" in str(w.message) for w in caught)
            count["how"] = "cuda sync debug mode (warn), one update"
        else:
            from dhim.utils.sync_check import HostSyncRecorder

            with HostSyncRecorder() as rec:
                out = inner()
            count["n"] = len(rec.events)
            count["how"] = "cpu torch-call check (calls that sync on CUDA), one update"
        return out

    alg.update = checked
    try:
        runner.learn(1)
    finally:
        del alg.update
    return {"update_host_syncs": count.get("n"), "update_sync_check": count.get("how")}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, nargs="+", default=[1024, 4096, 8192])
    p.add_argument("--terrain", nargs="+", default=["plane", "rough"], choices=["plane", "rough", "curriculum"])
    p.add_argument("--mode", nargs="+", default=["physics"], choices=["physics", "env", "policy", "ppo"])
    p.add_argument("--device", default="auto")
    p.add_argument("--steps", type=int, default=200, help="timed policy steps")
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--iterations", type=int, default=3, help="timed PPO iterations (mode ppo)")
    p.add_argument("--profile", action="store_true",
                   help="mode ppo: also one JSON line per part of the iteration (CUDA events on a GPU)")
    p.add_argument("--sim", nargs="*", help="SimCfg overrides, e.g. cone=pyramidal impratio=1 iterations=10")
    args = p.parse_args(argv)
    from dhim.utils.config import ConfigError, parse_overrides

    try:
        parse_overrides(args.sim)  # refuse a malformed key=value before anything is built
    except ConfigError as e:
        p.error(f"--sim: {e}")
    from dhim.sim.simulator import resolve_device

    out = sys.stdout  # the JSON lines; everything else printed while benchmarking goes to stderr

    def emit(row: dict) -> None:
        print(jsonio.dumps(row), file=out, flush=True)

    with contextlib.redirect_stdout(sys.stderr):
        args.device = resolve_device(args.device)
        _run(args, emit)
    return 0


def _run(args, emit) -> None:
    """Every (mode, terrain, num_envs) row, passed to ``emit``; an error becomes its row."""
    for mode in args.mode:
        for terrain in dict.fromkeys(task_terrain(mode, t) for t in args.terrain):  # in order, once each
            for n in args.num_envs:
                if args.device.startswith("cuda"):
                    torch.cuda.reset_peak_memory_stats()
                try:
                    if mode == "physics":
                        res = bench_physics(args, n, terrain)
                    elif mode in ("env", "policy"):
                        res = bench_env(args, n, terrain, with_policy=mode == "policy")
                    else:
                        res = bench_ppo(args, n, terrain)
                except Exception as e:  # report and go on with the next configuration
                    res = {"error": f"{type(e).__name__}: {e}"}
                profile = res.pop("profile", [])
                where = {"terrain": terrain, "num_envs": n, "card": _card(args.device), "sim": args.sim or []}
                res.update({"mode": mode, **where}, **_gpu_mem(args.device))
                emit(res)
                for part in profile:
                    emit({"mode": "ppo_profile", **part, **where})


if __name__ == "__main__":
    raise SystemExit(main())
