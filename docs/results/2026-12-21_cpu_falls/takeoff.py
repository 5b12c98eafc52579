"""The take-off: the shipped student against its teacher (the imitation's keys), 32 worlds x 12 s on the
plane, sim2real none, v_x^cmd 0.5, h_cmd 0.575. Per driver: the trunk's pitch rate [rad/s] at the first
airborne step of each jump (mean, std) and the pitch at the touchdown that follows; for the student also
its push-off against the teacher's label, front and rear legs apart (a.l / |l|^2 over the teacher's push
steps k 10-14, clocked by the teacher run alongside).

    [CKPT=<checkpoint>] python docs/results/2026-12-21_cpu_falls/takeoff.py
"""
import os
import torch
from dhim.inference import load_policy
from dhim.envs.scripted import ScriptedController

n, steps = 32, 600
pol = load_policy(os.environ.get("CKPT", "checkpoints/lunar_pronk_dual.pt"), device="cpu", num_envs=n, terrain="plane", sim2real="none")
env = pol.env


@torch.inference_mode()
def measure(who):
    torch.manual_seed(0)
    env.fixed_vx_cmd = torch.full((n,), 0.5); env.fixed_h_cmd = torch.full((n,), 0.575)
    obs, _ = env.reset()
    T = ScriptedController(env, ["pronk_fwd"] * n, adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
    T.reset(torch.ones(n, dtype=torch.bool))
    prev_contact = torch.ones(n, dtype=torch.bool)
    rates, td_pitch, ratio = [], [], {"front": [], "rear": []}
    for t in range(steps):
        lab = T()
        a = lab if who == "teacher" else pol.act(obs)
        k = T.since_touchdown.clone()
        if who == "student" and t > 60:
            m = (k >= 10) & (k < 15)
            for name, sl in (("front", slice(0, 6)), ("rear", slice(6, 12))):
                l, s = lab[m][:, sl], a[m][:, sl]
                ratio[name].append(((s * l).sum(-1) / (l * l).sum(-1).clamp(min=1e-6)))
        obs, rew, dones, extras = env.step(a)
        contact = env.foot_contact.any(-1)
        lift = prev_contact & ~contact & ~dones
        if t > 60:
            rates.append(env.base_ang_vel_b[lift, 1])
            td_pitch.append(env.pitch[env.last_jump_ended])
        prev_contact = contact
        T.reset(dones)
    r, p = torch.cat(rates), torch.cat(td_pitch)
    line = (f"{who}: {len(r)} lift-offs, pitch rate at the lift-off {r.mean():+.3f} +- {r.std():.3f} rad/s; "
            f"{len(p)} landings, pitch at the touchdown {p.mean():+.3f} +- {p.std():.3f} rad")
    if who == "student":
        line += "; push-off a.l/|l|^2: " + ", ".join(f"{k} {torch.cat(v).mean():.2f}" for k, v in ratio.items())
    print(line, flush=True)


for who in ("teacher", "student"):
    measure(who)
