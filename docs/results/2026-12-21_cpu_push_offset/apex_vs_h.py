"""The student's apexes on the plane against its commanded height: 16 worlds x 10 s, v_x^cmd 0.5,
sim2real none (as play.py), one h_cmd after another (the same worlds, reset in between).

    python docs/results/2026-12-21_cpu_push_offset/apex_vs_h.py CHECKPOINT [H_CMDS]   # e.g. 0.5,0.575,0.65
"""
import sys

import torch

from dhim.inference import load_policy

ckpt = sys.argv[1]
h_cmds = [float(x) for x in (sys.argv[2] if len(sys.argv) > 2 else "0.5,0.575,0.65").split(",")]
n, steps = 16, 500
pol = load_policy(ckpt, device="cpu", num_envs=n, terrain="plane", sim2real="none")
env = pol.env
for h in h_cmds:
    env.fixed_vx_cmd = torch.full((n,), 0.5)
    env.fixed_h_cmd = torch.full((n,), h)
    env.reset()
    obs = env.get_observations()
    apexes = []
    for _ in range(steps):
        obs, _, _, _ = env.step(pol.act(obs))
        if env.last_jump_ended.any():
            apexes += env.apex_h[env.last_jump_ended].tolist()
    ap = torch.tensor(apexes)
    print(f"h_cmd {h:.3f}: jumps {len(apexes) / n:.2f} per world, apex {float(ap.mean()):.3f} +- {float(ap.std()):.3f} m, "
          f"mean |apex - h_cmd| {float((ap - h).abs().mean()):.3f} m", flush=True)
