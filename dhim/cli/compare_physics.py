"""Side by side: the same open-loop motion under two physics settings.

  dhim-compare-physics [--a ""] [--b "cone=pyramidal impratio=1.0 foot_condim=3 iterations=15 ls_iterations=10"]
         [--terrain plane|rough] [--device cpu] [--out compare.png]

The motion: stand 1 s, crouch, extend all legs at once (a pronk take-off), hold the nominal pose
through flight and landing, under 1.62 m/s^2, in 8 worlds whose initial joint angles differ by
up to 0.02 rad. Both settings get identical initial states and joint targets. Printed (JSON):
the difference of the mean CoM height trajectories, and per setting (mean +- std over worlds)
apex height, take-off speed, flight time, deepest foot penetration after landing, drift, and how
many worlds stand upright at the end — what a faster contact model changes about a jump.
"""

from __future__ import annotations

import argparse
import json
import shlex

import numpy as np
import torch


def run(overrides: dict, terrain: str, device: str, steps: int, nworld: int = 8):
    """One pronk (crouch, extend, hold the nominal pose through flight and landing) in
    ``nworld`` worlds whose initial joint angles differ by up to 0.02 rad."""
    from dhim.sim.config import SimCfg
    from dhim.sim.model import HeightField
    from dhim.sim.simulator import Simulator
    from dhim.utils.config import from_dict

    hf = None
    if terrain == "rough":
        rng = np.random.default_rng(1)
        n = 81
        x = np.linspace(0, 2 * np.pi, n)
        h = sum(np.outer(np.sin(k * x + rng.uniform(0, 6)), np.sin(k * x + rng.uniform(0, 6))) for k in (2, 3, 5))
        hf = HeightField((0.03 * h / np.abs(h).max()).astype(np.float32), 0.1, x0=-4.0, y0=-4.0)
    cfg = from_dict(SimCfg, overrides, "sim")
    sim = Simulator(cfg, nworld, hf, device)
    g = torch.Generator().manual_seed(0)
    q = sim.stance_qpos_t.expand(nworld, -1).clone()
    q[:, 7:] += (torch.rand(nworld, 12, generator=g) * 0.04 - 0.02).to(q.device)
    sim.reset_worlds(torch.ones(nworld, dtype=torch.bool, device=sim.device), q, torch.zeros_like(sim.qvel))
    stance = sim.stance_ctrl_t.clone()
    crouch = stance.clone()
    crouch[1::3] += 0.4  # thighs forward
    crouch[2::3] -= 0.5  # calves folded
    extend = stance.clone()
    extend[1::3] -= 0.2
    extend[2::3] += 0.35
    plan = [stance] * 50 + [crouch] * 25 + [extend] * 5 + [stance] * 10_000
    com, pen, vz, feet, xy, up = [], [], [], [], [], []
    for target in plan[:steps]:
        sim.step(target.view(1, -1).expand(nworld, -1))
        c = sim.subtree_com[:, sim.trunk_body]
        f = sim.geom_xpos[:, sim.foot_geoms]
        com.append((c[:, 2] - sim.heights.height_at(c[:, :2])).cpu().numpy())
        pen.append((sim.heights.height_at(f[..., :2]) + 0.02 - f[..., 2]).amax(-1).cpu().numpy())
        vz.append(sim.qvel[:, 2].cpu().numpy().copy())  # .cpu() of a CPU view aliases the live buffer
        xy.append(c[:, :2].cpu().numpy().copy())
        feet.append(sim.geom_in_contact(sim.foot_geoms).any(-1).cpu().numpy())
        w, x_, y_, z_ = sim.qpos[:, 3:7].unbind(-1)
        up.append((1 - 2 * (x_ * x_ + y_ * y_)).cpu().numpy())
    com, pen, vz, feet, xy, up = map(np.array, (com, pen, vz, feet, xy, up))  # (T, nworld)
    flight = np.array([(~feet[:, w]).sum() for w in range(nworld)]) * sim.dt
    land = np.argmax(com.argmax(0)[None, :] < np.arange(len(com))[:, None], axis=0)
    return {"com_h": com.mean(1), "apex_m": com.max(0), "takeoff_vz_mps": vz.max(0), "flight_s": flight,
            "max_penetration_m": pen[land.min():].max(0), "upright_after_landing": up[-1] > 0.9,
            "final_drift_m": np.linalg.norm(xy[-1] - xy[0], axis=-1), "dt": sim.dt}


def _stats(a: np.ndarray) -> str:
    return f"{a.mean():.4f} +- {a.std():.4f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--a", default="", help="SimCfg overrides of setting A (default: the SimCfg defaults)")
    p.add_argument("--b", default="cone=pyramidal impratio=1.0 foot_condim=3 iterations=15 ls_iterations=10")
    p.add_argument("--terrain", default="plane", choices=["plane", "rough"])
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--out", default=None, help="PNG of both CoM height trajectories")
    args = p.parse_args(argv)

    from dhim.utils.config import parse_overrides

    def parse(s: str) -> dict:
        return parse_overrides(shlex.split(s))

    ra = run(parse(args.a), args.terrain, args.device, args.steps)
    rb = run(parse(args.b), args.terrain, args.device, args.steps)
    d = ra["com_h"] - rb["com_h"]
    res = {"a": args.a or "defaults", "b": args.b, "terrain": args.terrain, "worlds": int(len(ra["apex_m"])),
           "mean_com_height_max_abs_diff_m": float(np.abs(d).max()),
           "mean_com_height_rms_diff_m": float(np.sqrt((d ** 2).mean()))}
    for k in ("apex_m", "takeoff_vz_mps", "flight_s", "max_penetration_m", "final_drift_m"):
        res[k] = {"a": _stats(ra[k]), "b": _stats(rb[k])}
    res["upright_after_landing"] = {"a": int(ra["upright_after_landing"].sum()), "b": int(rb["upright_after_landing"].sum())}
    print(json.dumps(res, indent=1))
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = np.arange(len(ra["com_h"])) * ra["dt"]
        fig, ax = plt.subplots(figsize=(8, 3.2))
        ax.plot(t, ra["com_h"], label=f"A: {args.a or 'defaults'}")
        ax.plot(t, rb["com_h"], "--", label=f"B: {args.b}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("mean CoM height above ground [m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.out, dpi=120)


if __name__ == "__main__":
    main()
