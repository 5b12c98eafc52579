"""The teacher alone on the plane (16 worlds x 6 s, v_x^cmd 0.5, h_cmd 0.575, sim2real none): per step k of its
clock since the touchdown, the mean (and std over jumps) of the calves' offset from the nominal pose [rad], their
velocity [rad/s], the trunk's v_z [m/s] and the CoM height [m]. Steps of the first 1.2 s are left out.

    python docs/results/2026-12-21_cpu_push_offset/teacher_phase.py
"""
import torch
from dhim.inference import load_policy
from dhim.envs.scripted import ScriptedController
n = 16  # the env is the checkpoint's task (the policy is not used)
pol = load_policy("checkpoints/lunar_pronk_dual_imitation_2026-12-20.pt", device="cpu", num_envs=n, terrain="plane", sim2real="none")
env = pol.env
env.fixed_vx_cmd = torch.full((n,), 0.5); env.fixed_h_cmd = torch.full((n,), 0.575)
env.reset()
T = ScriptedController(env, ["pronk_fwd"]*n, adapt=False); T.reset(torch.ones(n, dtype=torch.bool))
stats = {k: [] for k in range(0, 16)}
for t in range(300):
    a = T()
    k = T.since_touchdown.clone()
    calf = env.joint_pos[:, 2::3] - env.default_q[2::3]
    calfv = env.joint_vel[:, 2::3]
    vz = env.base_lin_vel_b[:, 2] if hasattr(env, "base_lin_vel_b") else None
    for kk in range(16):
        m = k == kk
        if m.any() and t > 60:
            stats[kk].append(torch.stack([calf[m].mean(-1), calfv[m].mean(-1), vz[m], env.com_height[m]], -1))
    env.step(a)
print("k: calf offset (rad), calf vel (rad/s), v_z (m/s), com h")
for kk in range(16):
    if stats[kk]:
        s = torch.cat(stats[kk]); print(kk, [round(float(x),3) for x in s.mean(0)], [round(float(x),3) for x in s.std(0)])
