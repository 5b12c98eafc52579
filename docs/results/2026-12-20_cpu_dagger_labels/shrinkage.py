"""Why the student's push is weaker than the teacher's: run DAgger on the plane (as the shipped
run), record the teacher's phase clock k (steps since touchdown) with every sample, then fit the
aggregate twice with the same MLP size: on the actor's own input [o_t, z_t] and on [o_t, z_t,
one-hot(k)]. The ratio a.l / |l|^2 per phase (crouch, push) measures the shrinkage on the data the
student was trained on: if it stays well below 1 with the student's input and rises to ~1 with k,
the teacher's timing is what the student cannot see.

    python docs/results/2026-12-20_cpu_dagger_labels/shrinkage.py [overrides for dhim-imitate]
"""
import sys
import time

import torch
import torch.nn as nn

from dhim.config import compose
from dhim.imitate import imitate

over = ["device=cpu", "terrain=plane", "imitation.rounds=4", "log_dir=/tmp/diag_shrink", *sys.argv[1:]]
cfg = compose(over, config_name="imitate")
import dhim.algo.imitation as im

clock = []
orig_act = im.DHDAgger.act


def act(self, obs):
    out = orig_act(self, obs)
    c = self._raw_teacher.controller
    clock.append(c.since_touchdown.clone())
    return out


im.DHDAgger.act = act
torch.manual_seed(0)
runner = imitate(cfg, "/tmp/diag_shrink")
alg = runner.alg
data = alg.data
T, N = data["labels"].shape[:2]
k = torch.stack(clock[-T:], 0)  # [T, N] the kept rounds' clocks
student = alg._raw_student
flat = data["obs"].flatten(0, 1)
labels = data["labels"].flatten(0, 1)
kk = k.flatten()
cs, es = runner.teacher.controller.crouch_steps, runner.teacher.controller.extend_steps
phase = torch.where(kk < 0, 0, torch.where(kk < cs, 1, torch.where(kk < cs + es, 2, 3)))  # stand, crouch, push, hold
names = ["stand", "crouch", "push", "hold"]


def ratios(pred):
    out = {}
    for i, nm in enumerate(names):
        m = phase == i
        l, a = labels[m], pred[m]
        if m.sum() == 0:
            continue
        nrm = (l * l).sum()
        out[nm] = (float((a * l).sum() / nrm) if nrm > 1e-6 else float("nan"), float((a - l).square().mean()), int(m.sum()))
    return out


with torch.no_grad():
    pred = torch.cat([student(flat[i:i + 8192]) for i in range(0, flat.batch_size[0], 8192)])
    lat = torch.cat([student.get_latent(flat[i:i + 8192]) for i in range(0, flat.batch_size[0], 8192)])
print("the student on its aggregate (ratio a.l/|l|^2, mse, samples):", ratios(pred))
w = data["weights"].flatten()


def fit(x, steps=4000, lr=1e-3):
    torch.manual_seed(1)
    net = nn.Sequential(nn.Linear(x.shape[1], 512), nn.ELU(), nn.Linear(512, 256), nn.ELU(), nn.Linear(256, 128), nn.ELU(),
                        nn.Linear(128, 12))
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    t0 = time.time()
    for s in range(steps):
        idx = torch.randint(x.shape[0], (4096,))
        loss = (((net(x[idx]) - labels[idx]).square().mean(-1)) * w[idx]).sum() / w[idx].sum()
        opt.zero_grad(); loss.backward(); opt.step()
    with torch.no_grad():
        return torch.cat([net(x[i:i + 8192]) for i in range(0, x.shape[0], 8192)]), time.time() - t0


onehot = torch.nn.functional.one_hot((kk.clamp(-1, 29) + 1), 31).float()
p1, t1 = fit(lat)
print(f"refit on [o_t, z_t] ({t1:.0f} s):", ratios(p1))
p2, t2 = fit(torch.cat([lat, onehot], -1))
print(f"refit on [o_t, z_t, k] ({t2:.0f} s):", ratios(p2))
