"""Where the falls come from: the teacher alone (the shipped checkpoint's imitation keys: push until the
lift-off, held 6 steps, 0.07 m higher, not adapting) and the shipped student, each N worlds x 20 s on the
plane under sim2real none, v_x^cmd 0.5, h_cmd the middle of the range (play's setting; env VX_CMD, H_CMD
change them). Per fall: its
cause (trunk/thigh contact, tilt), the teacher's clock k (steps since the last touchdown; the student is
clocked by a teacher run alongside, whose actions are not executed), the steps airborne, and the roll and
pitch at the last touchdown and at the fall.

    [CKPT=<checkpoint>] python docs/results/2026-12-21_cpu_falls/falls.py [teacher|student|mix:BETA] [N] [teacher kwargs as k=v]

mix:BETA executes the teacher's action with probability BETA per world and step, the student's otherwise
(DAgger's beta-mix): how well the teacher recovers from the student's states.
"""
import os
import sys
import torch
from dhim.inference import load_policy
from dhim.envs.scripted import ScriptedController

who = sys.argv[1] if len(sys.argv) > 1 else "teacher"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 32
kw = dict(adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
for a in sys.argv[3:]:
    k, v = a.split("="); kw[k] = type(kw[k])(eval(v))
pol = load_policy(os.environ.get("CKPT", "checkpoints/lunar_pronk_dual.pt"), device="cpu", num_envs=n, terrain="plane", sim2real="none")
env = pol.env
h = float(os.environ.get("H_CMD", 0.5 * sum(env.cfg.commands.h_cmd_range_m)))
vx = float(os.environ.get("VX_CMD", 0.5))
env.fixed_vx_cmd = torch.full((n,), vx); env.fixed_h_cmd = torch.full((n,), h)
causes_seen = {}
orig = env._termination_causes
def spy(bad):
    c = orig(bad); causes_seen.update({k: v.clone() for k, v in c.items()}); return c
env._termination_causes = spy
obs, _ = env.reset()
T = ScriptedController(env, ["pronk_fwd"] * n, **kw); T.reset(torch.ones(n, dtype=torch.bool))
td_roll = torch.zeros(n); td_pitch = torch.zeros(n); prev_contact = torch.ones(n, dtype=torch.bool)
falls = []
jumps = 0; apex_err = 0.0; td_pitch2 = 0.0
steps = 1000
with torch.inference_mode():
    for t in range(steps):
        a = T()
        if who == "student":
            a = pol.act(obs)
        elif who.startswith("mix"):  # DAgger's beta-mix: the teacher's action with probability beta
            beta = float(who.split(":")[1])
            a = torch.where((torch.rand(n) < beta).unsqueeze(-1), a, pol.act(obs))
        k, air = T.since_touchdown.clone(), T.airborne.clone()
        roll, pitch = env.roll.clone(), env.pitch.clone()
        obs, rew, dones, extras = env.step(a)
        contact = env.foot_contact.any(-1)
        td = contact & ~prev_contact
        td_roll = torch.where(td, env.roll, td_roll); td_pitch = torch.where(td, env.pitch, td_pitch)
        prev_contact = contact
        jumps += int(env.last_jump_ended.sum()); apex_err += float((env.apex_h - env.h_cmd).abs()[env.last_jump_ended].sum())
        td_pitch2 += float((env.pitch ** 2)[env.last_jump_ended].sum())
        term = dones & ~extras["time_outs"]
        for i in term.nonzero().flatten().tolist():
            cs = [c for c, v in causes_seen.items() if bool(v[i])]
            falls.append((t, i, "+".join(cs), int(k[i]), int(air[i]), float(roll[i]), float(pitch[i]), float(td_roll[i]), float(td_pitch[i])))
        T.reset(dones)
print(f"{who} {kw}: {n} worlds x {steps * env.dt:.0f} s, v_x^cmd {vx}, h_cmd {h:.3f}, {len(falls)} falls "
      f"({len(falls) * 20.0 / (n * steps * env.dt):.2f} per 20 s); {jumps * 20.0 / (n * steps * env.dt):.1f} jumps per 20 s, "
      f"apex error {apex_err / max(jumps, 1):.3f} m, rms pitch at the landings {(td_pitch2 / max(jumps, 1)) ** 0.5:.3f} rad")
print("t_step world cause k airborne roll pitch | roll pitch at last touchdown")
for f in falls:
    print(f"{f[0]:4d} {f[1]:3d} {f[2]:12s} k={f[3]:3d} air={f[4]:3d} roll {f[5]:+.2f} pitch {f[6]:+.2f} | td {f[7]:+.2f} {f[8]:+.2f}")
