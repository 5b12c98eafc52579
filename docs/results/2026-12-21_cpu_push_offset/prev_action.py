"""Does the student copy its own previous action? The student replayed on the plane (v_x^cmd 0.5,
h_cmd mid-range, sim2real none as play.py) with the teacher labelling alongside; at every step its
action is also computed with o_t's previous-action slots replaced by the teacher's label of the step
before (the histories, and so z_t, unchanged). Per phase of the teacher's clock: the projection of
the action on the label, a.l/|l|^2, and the MSE, both ways.

    python docs/results/2026-12-21_cpu_push_offset/prev_action.py CHECKPOINT [NUM_WORLDS] [STEPS]
"""
import sys

import torch

from dhim.envs.scripted import ScriptedController
from dhim.inference import eval_h_cmd, load_policy

ckpt = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 16
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 300
pol = load_policy(ckpt, device="cpu", num_envs=n, terrain="plane", sim2real="none")
env = pol.env
env.fixed_vx_cmd = torch.full((n,), 0.5)
env.fixed_h_cmd = torch.full((n,), eval_h_cmd(env.cfg.commands.h_cmd_range_m))
env.reset()
obs = env.get_observations()
teacher = ScriptedController(env, ["pronk_fwd"] * n, adapt=False)
teacher.reset(torch.ones(n, dtype=torch.bool))
scale = env.obs_scale_vec[33:45]
clip = env.cfg.clip_actions
prev_label = torch.zeros(n, 12)
rows = []
for t in range(steps):
    a = pol.act(obs)
    swapped = obs.clone()
    swapped["policy"][:, 33:45] = prev_label.clamp(-clip, clip) * scale
    a_sub = pol.act(swapped)
    lab = teacher()
    rows.append((a.clone(), a_sub.clone(), lab.clone(), teacher.since_touchdown.clone()))
    prev_label = lab.clone()
    obs, _, dones, _ = env.step(a)
    teacher.reset(dones.bool())
    prev_label = torch.where(dones.bool().unsqueeze(-1), torch.zeros_like(prev_label), prev_label)
A, S, L = (torch.stack([r[i] for r in rows]).flatten(0, 1) for i in range(3))
K = torch.stack([r[3] for r in rows]).flatten()
print(f"{ckpt}: {n} worlds x {steps} steps, sim2real none, v_x^cmd 0.5")
for name, m in (("crouch k 0-9", (K >= 0) & (K < 10)), ("push k 10-14", (K >= 10) & (K < 15)),
                ("touchdown k 0", K == 0), ("push start k 10", K == 10)):
    l = L[m]
    for tag, x in (("own prev action", A[m]), ("teacher's prev label", S[m])):
        print(f"  {name:16s} {tag:21s}: a.l/|l|^2 {float((x * l).sum() / (l * l).sum()):.2f}, "
              f"mse {float((x - l).square().mean()):.3f}")
