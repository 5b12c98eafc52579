"""Measure the worst-case contacts and constraint rows per world on the hardest terrain: the
numbers the simulator's default buffer sizes (``task.sim.nconmax`` / ``task.sim.njmax`` left
null: dhim.sim.simulator.Simulator.default_buffer_sizes) are sized from, and what to check
before raising them when training warns about overflowing worlds.

  dhim-contact-budget [--scenario pronk drop ...] [--worlds-per-col 2] [--seconds 8] [--seed 1 2 3]
                      [--sim cone=pyramidal foot_condim=3 ...]

Every world lives on a d = 1 patch (the curriculum's top row; every column, so every terrain
type), with buffers far larger than needed (``nconmax``/``njmax`` overridden) so that nothing
is truncated and the counts are the worlds' true needs. Scenarios, each one env run:

- ``pronk``: ScriptedController ``pronk`` from the ground (real hops, landings on the patch);
- ``pronk_high``: the same with a stronger push-off (higher, harder landings);
- ``drop``: every episode starts in the air at the apex of a jump to h_cmd (``air_fraction=1``)
  and the robot holds its pose (a = 0); short episodes, so it drops again and again;
- ``drop_pronk``: air spawns, then pronking;
- ``flail``: random actions N(0, 1.5), the early-training case: falls, robots lying on the ground.

Spawns are spread over the whole patch (``spawn.xy_noise_m=3.5``), not only the flat centre.
Gravity DR and the phase-triggered disturbances are on (``sim2real=dr_pd``), as in training.
Counted after every physics substep (Simulator.observe_substeps). Prints one JSON line per
scenario and seed: the max over all worlds and steps of contacts and rows (also among
world-steps without trunk/thigh contact, i.e. not falls), the 99.9th percentile of world-steps,
per terrain type, and the sizes the default rule picks for these contact settings. CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

SCENARIOS = ("pronk", "pronk_high", "drop", "drop_pronk", "flail")


def run(scenario: str, worlds_per_col: int, seconds: float, seed: int, sim_overrides: list[str] | None = None) -> dict:
    """One scenario's measurement (the JSON line)."""
    import torch

    from dhim.config import build_env_cfg, compose
    from dhim.envs.lunar_pronk import LunarPronkEnv
    from dhim.envs.scripted import ScriptedController
    from dhim.terrain.config import TERRAIN_TYPES

    air = scenario.startswith("drop")
    episode_s = 3.0 if scenario == "drop" else seconds
    ov = ["terrain=curriculum", "sim2real=dr_pd", "device=cpu", f"seed={seed}",
          "task.sim.nconmax=200", "task.sim.njmax=1000", "task.sim.use_graph=false", "task.spawn.xy_noise_m=3.5",
          f"task.spawn.air_fraction={1.0 if air else 0.0}", f"task.episode_length_s={episode_s}"]
    ov += [f"task.sim.{kv}" for kv in (sim_overrides or [])]
    cfg = compose(ov)
    ncols = int(cfg.terrain.num_cols)
    env = LunarPronkEnv(build_env_cfg(cfg, num_envs=ncols * worlds_per_col), device="cpu", episode_extras="accumulate")
    n = env.num_envs
    env.curriculum.levels[:] = env.curriculum.num_rows - 1
    env.reset()
    ctrl = None
    if scenario not in ("flail", "drop"):
        ctrl = ScriptedController(env, ["pronk"] * n, push=1.0 if scenario == "pronk_high" else 0.6)
        ctrl.reset(torch.ones(n, dtype=torch.bool))
    sim = env.sim
    # the env's fall contacts (trunk/thigh on the ground): termination.contact_classes
    fall_lut = sim.contact_lookup([g for c in env.cfg.termination.contact_classes for g in sim.geoms_by_class[c]
                                   if g in sim.colliding_geoms])
    step_max: dict = {}

    def count(s):  # after every physics substep: the most of this policy step, per world
        c, r = s.per_world_counts()
        fall = s.in_contact(fall_lut).any(-1)
        now = (c, r, torch.where(fall, 0, c), torch.where(fall, 0, r))
        prev = step_max.get("counts")
        step_max["counts"] = now if prev is None else tuple(torch.maximum(a, b) for a, b in zip(prev, now))

    sim.observe_substeps(count)
    legs = torch.zeros(2, dtype=torch.long)  # worst with only feet/calves on the ground
    g = torch.Generator().manual_seed(seed)
    steps = int(round(seconds / env.dt))
    per_step_con, per_step_rows = [], []
    max_con = torch.zeros(n, dtype=torch.long)
    max_rows = torch.zeros(n, dtype=torch.long)
    t0 = time.time()
    with torch.inference_mode():
        for _ in range(steps):
            if scenario == "flail":
                a = 1.5 * torch.randn(n, 12, generator=g)
            elif ctrl is None:
                a = torch.zeros(n, 12)
            else:
                a = ctrl()
            step_max.clear()
            _, _, dones, _ = env.step(a)
            con, rows, lc, lr = step_max["counts"]
            legs = torch.maximum(legs, torch.stack([lc.max(), lr.max()]))
            per_step_con.append(con.clone())
            per_step_rows.append(rows.clone())
            max_con = torch.maximum(max_con, con)
            max_rows = torch.maximum(max_rows, rows)
            if ctrl is not None:
                ctrl.reset(dones)
    sim.observe_substeps(None)
    con = torch.stack(per_step_con).float()
    rows = torch.stack(per_step_rows).float()
    stats = env.pop_episode_stats()
    col_type = torch.as_tensor(env.terrain_map.col_types)[env.curriculum.cols]
    by_type = {TERRAIN_TYPES[t]: [int(max_con[col_type == t].max()), int(max_rows[col_type == t].max())]
               for t in range(len(TERRAIN_TYPES)) if bool((col_type == t).any())}
    return {
        "scenario": scenario, "sim": sim_overrides or [], "seed": seed, "worlds": n, "steps": steps,
        "wall_s": round(time.time() - t0, 1),
        "max_contacts": int(con.max()), "p999_contacts": float(con.flatten().quantile(0.999)),
        "mean_contacts": round(float(con.mean()), 2),
        "max_rows": int(rows.max()), "p999_rows": float(rows.flatten().quantile(0.999)),
        "mean_rows": round(float(rows.mean()), 1),
        "max_contacts_rows_no_trunk_thigh_contact": legs.tolist(),
        "max_pool_total": int(con.sum(-1).max()),
        "by_type_max_contacts_rows": by_type,
        "jumps": stats.get("jumps"), "landing_success": stats.get("landing_success"),
        "survival_s": stats.get("survival_s"),
        "overflow": sim.overflow_report(),
        "sized_nconmax_njmax": list(sim.default_buffer_sizes()),
    }


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dhim-contact-budget", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    p.add_argument("--worlds-per-col", type=int, default=2, help="worlds per terrain column (20 columns)")
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--seed", type=int, nargs="+", default=[1])
    p.add_argument("--sim", nargs="*", metavar="KEY=VALUE", help="SimCfg overrides, e.g. cone=pyramidal foot_condim=3")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for seed in args.seed:
        for s in args.scenario:
            print(json.dumps(run(s, args.worlds_per_col, args.seconds, seed, args.sim)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
