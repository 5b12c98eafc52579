"""Four open-loop pronks (stand 0.5 s, then 4 x: crouch 10 steps, push 5 at the scripted pronk's
strength 0.6, hold the nominal pose 50 steps), the same joint targets everywhere: C MuJoCo vs
mujoco-warp, plane vs a flat 120 m x 120 m heightfield (0.1 m cells; at its centre and 55 m off).
Printed per setting: each pronk's apex CoM height and the trunk's pitch there. Run from the
repository root: python docs/results/2026-12-20_cpu_heightfield/cycles_plane_vs_heightfield.py
(CPU, ~1 min; this journal's README has its output)."""
import math, sys, numpy as np, torch, mujoco
from dhim.sim.config import SimCfg
from dhim.sim.model import HeightField, build_model
from dhim.sim.simulator import Simulator
from dhim.envs.scripted import _pose, _CROUCH, _EXTEND
cfg = SimCfg()
scale = 1 / 0.25
crouch = (_pose(_CROUCH) * scale).numpy()
ext = ((_pose(_EXTEND, (0, 1)) + _pose(tuple(1.6 * x for x in _EXTEND), (2, 3))) * scale).numpy() * 0.6
seq = [np.zeros(12)] * 25
for _ in range(4):
    seq += [crouch] * 10 + [ext] * 5 + [np.zeros(12)] * 50
h = np.zeros((1201, 1201), np.float32); h[0, 0] = -0.5
hf = HeightField(h, 0.1)
XY = [(60.03, 60.01), (110.0, 20.0)]
def summarize(name, zs, pitches):
    zs, p = np.array(zs), np.array(pitches)
    # per cycle: apex height and pitch at apex
    out = []
    for c in range(4):
        a, b = 25 + 65 * c, 25 + 65 * (c + 1)
        i = a + int(np.argmax(zs[a:b])); out.append(f"apex {zs[i]:.3f} pitch {p[i]:+.3f}")
    print(f"{name:22s}", " | ".join(out))
def pitch_of(q):
    w, x, y, z = q
    return math.asin(max(-1, min(1, 2 * (w * y - z * x))))
# C MuJoCo
for label, terr, xy in [("C plane", None, (0, 0)), ("C hfield centre", hf, XY[0]), ("C hfield far", hf, XY[1])]:
    m = build_model(cfg, terr); d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qpos[0:2] = xy
    d.qpos[2] += 0.01 + (0.0 if terr is None else 0.0)
    qbar = d.qpos[7:19].copy()
    zs, ps = [], []
    for a in seq:
        d.ctrl[:] = qbar + 0.25 * a
        for _ in range(cfg.decimation): mujoco.mj_step(m, d)
        zs.append(d.subtree_com[1, 2]); ps.append(pitch_of(d.qpos[3:7]))
    summarize(label, zs, ps)
# warp
for label, terr, xys in [("warp plane", None, [(0, 0)]), ("warp hfield", hf, XY)]:
    sim = Simulator(cfg, len(xys), terr, "cpu")
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone(); q[:, :2] = torch.tensor(xys, dtype=q.dtype); q[:, 2] += 0.01
    sim.reset_worlds(torch.ones(n, dtype=torch.bool), q, torch.zeros_like(sim.qvel), ctrl=sim.stance_ctrl_t.expand(n, -1))
    qbar = sim.stance_ctrl_t
    zs = [[] for _ in range(n)]; ps = [[] for _ in range(n)]
    for a in seq:
        sim.step((qbar + 0.25 * torch.tensor(a, dtype=qbar.dtype)).expand(n, -1).contiguous())
        for w in range(n):
            zs[w].append(float(sim.subtree_com[w, sim.trunk_body, 2])); ps[w].append(pitch_of(sim.qpos[w, 3:7].tolist()))
    for w in range(n):
        summarize(f"{label} {xys[w]}", zs[w], ps[w])
