"""Where do the huge per-step rewards come from? Runs a checkpoint's policy as training does
(its own env config, sampled actions) and reports, per reward term, the distribution of the
weighted per-step values, the worst steps' state, and what the bad-world flags caught.

  python dev/reward_outliers.py --checkpoint checkpoints/lunar_pronk_dual.pt [--num-envs 64] [--steps 400]

Written for the first GPU run (2026-12-15), whose Loss/value reached 1.4e5 and whose logged
Episode/rew_land reached -3e9 per second: is it the paper's R_land = -v_z^2 - w_h max h_foot on
worlds that are blowing up, and does the training reward (bad worlds zeroed) carry it too?
"""

from __future__ import annotations

import argparse

import torch
from omegaconf import OmegaConf


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], help="config overrides on the checkpoint's config, e.g. "
                   "task.sim.cone=elliptic task.sim.impratio=100 (the Menagerie contact settings)")
    args = p.parse_args()

    from dhim.eval.policy import load_policy

    # the policy under its training conditions (air spawns included), with the --set overrides
    pol = load_policy(args.checkpoint, device=args.device, num_envs=args.num_envs, as_trained=True,
                      overrides=[f"seed={args.seed}", *args.set])
    path, ck, cfg, env, alg = pol.path, pol.ckpt, pol.config, pol.env, pol.runner.alg
    alg.actor.eval()

    names = list(env.reward_names)
    vals = {k: [] for k in names}
    total, masked, vz, bad_l, speed, jv, av = [], [], [], [], [], [], []
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(args.steps):
            a = alg.actor(obs, stochastic_output=True)
            obs, rew, dones, extras = env.step(a)
            nonfinite, overflow = env.sim.bad_worlds(env.cfg.termination.max_speed_mps)
            for k in names:
                vals[k].append(env.reward_terms[k].clone())
            total.append(sum(env.reward_terms[k] for k in names))
            masked.append(rew.clone())
            vz.append(torch.nan_to_num(env.v_z.clone(), 1e9, 1e9, -1e9))
            speed.append(torch.nan_to_num(env.sim.qvel[:, :3].abs().amax(-1), 1e9, 1e9, 1e9))
            bad_l.append(nonfinite | overflow)
            jv.append(torch.nan_to_num(env.sim.qvel[:, 6:].abs().amax(-1), 1e9, 1e9, 1e9))
            av.append(torch.nan_to_num(env.sim.qvel[:, 3:6].abs().amax(-1), 1e9, 1e9, 1e9))
    stack = lambda xs: torch.stack(xs)  # noqa: E731  (T, N)
    bad = stack(bad_l)
    print(f"{path}: iter {ck['iter']}, {args.num_envs} worlds x {args.steps} steps, std "
          f"{float(alg.actor.output_std.mean()) if hasattr(alg.actor, 'output_std') else float('nan'):.3f}")
    print(f"bad world-steps (nonfinite/exploded/overflow): {int(bad.sum())}")
    qs = torch.tensor([0.0, 0.001, 0.01, 0.5, 0.99, 0.999, 1.0])
    print(f"{'term':>16} " + " ".join(f"q{q:.3f}".rjust(10) for q in qs.tolist()))
    for k in names + ["TOTAL(unmasked)", "REWARD(trained)"]:
        v = stack(vals[k]) if k in vals else stack(total) if k.startswith("TOTAL") else stack(masked)
        print(f"{k:>16} " + " ".join(f"{x:10.3g}" for x in torch.quantile(v.flatten().double(), qs.double()).tolist()))
    v = stack(vz).abs()
    s = stack(speed)
    print("|v_z| quantiles  " + " ".join(f"{x:10.3g}" for x in torch.quantile(v.flatten().double(), qs.double()).tolist()))
    print("max |v| (lin)    " + " ".join(f"{x:10.3g}" for x in torch.quantile(s.flatten().double(), qs.double()).tolist()))
    print("max |qd| joints  " + " ".join(f"{x:10.3g}" for x in torch.quantile(stack(jv).flatten().double(), qs.double()).tolist()))
    print("max |w| trunk    " + " ".join(f"{x:10.3g}" for x in torch.quantile(stack(av).flatten().double(), qs.double()).tolist()))
    print(f"sim settings: {OmegaConf.to_container(cfg.task.sim, resolve=True)}")
    m = stack(masked)
    worst = torch.topk(-m.flatten(), 10).indices
    print("10 most negative trained per-step rewards: (t, world, reward, v_z, max|v|, bad)")
    for i in worst.tolist():
        t, w = divmod(i, args.num_envs)
        print(f"  t={t:4d} w={w:3d} r={float(m[t, w]):11.4g} v_z={float(stack(vz)[t, w]):9.3g} "
              f"|v|={float(s[t, w]):9.3g} bad={bool(bad[t, w])}")
    for thr in (3.0, 5.0, 10.0, 20.0, 50.0):
        print(f"world-steps with max|v| > {thr:4.0f} m/s: {int((s > thr).sum())}  (of them bad: {int(((s > thr) & bad).sum())})")


if __name__ == "__main__":
    main()
