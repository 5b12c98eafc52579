"""The student replayed on the plane with the teacher labelling alongside (v_x^cmd 0.5 and h_cmd
mid-range as play.py; sim2real: the checkpoint's unless given, where play.py's default is none): per phase of the teacher's clock, the projection of the
student's action on the teacher's, a.l/|l|^2, the mean squared error, and the apexes of the jumps.

    python docs/results/2026-12-20_cpu_dagger_labels/closed_loop.py CHECKPOINT [NUM_WORLDS] [STEPS] [SIM2REAL] [SPEED]
"""
import sys

import torch

from dhim.envs.scripted import ScriptedController
from dhim.inference import eval_h_cmd, load_policy

ckpt = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 16
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 500
sim2real = sys.argv[4] if len(sys.argv) > 4 else None  # None: the checkpoint's (dr_pd); play.py replays under "none"
speed = float(sys.argv[5]) if len(sys.argv) > 5 else 0.5
pol = load_policy(ckpt, device="cpu", num_envs=n, terrain="plane", sim2real=sim2real)
env = pol.env
h_cmd = eval_h_cmd(env.cfg.commands.h_cmd_range_m)
env.fixed_vx_cmd = torch.full((n,), speed)
env.fixed_h_cmd = torch.full((n,), h_cmd)
env.reset()
obs = env.get_observations()
teacher = ScriptedController(env, ["pronk_fwd"] * n, adapt=False)
teacher.reset(torch.ones(n, dtype=torch.bool))
acts, labs, ks, alive = [], [], [], torch.ones(n, dtype=torch.bool)
apexes = []
for t in range(steps):
    a = pol.act(obs)
    lab = teacher()
    acts.append(a.clone()); labs.append(lab.clone()); ks.append(teacher.since_touchdown.clone())
    obs, rew, dones, extras = env.step(a)
    jumped = env.last_jump_ended
    if jumped.any():
        apexes += env.apex_h[jumped].tolist()
    teacher.reset(dones.bool())
A, L, K = torch.stack(acts).flatten(0, 1), torch.stack(labs).flatten(0, 1), torch.stack(ks).flatten()
print(f"{ckpt}: {n} worlds x {steps} steps, h_cmd {h_cmd:.3f}, sim2real {env.cfg.sim2real.name}, v_x^cmd {speed}")
for name, m in (("crouch", (K >= 0) & (K < 10)), ("push", (K >= 10) & (K < 15))):
    l, a = L[m], A[m]
    print(f"  {name}: a.l/|l|^2 {float((a * l).sum() / (l * l).sum()):.2f}, mse {float((a - l).square().mean()):.3f}")
for k in range(0, 16):
    m = K == k
    l, a = L[m], A[m]
    if (l * l).sum() > 1e-6:
        print(f"    k={k:2d}: ratio {float((a * l).sum() / (l * l).sum()):.2f}  mse {float((a - l).square().mean()):.3f}  n {int(m.sum())}")
ap = torch.tensor(apexes)
print(f"  jumps {len(apexes)}: apex mean {float(ap.mean()):.3f} m, std {float(ap.std()):.3f}, "
      f"quartiles {[round(float(x), 3) for x in ap.quantile(torch.tensor([0.25, 0.5, 0.75]))]}")
