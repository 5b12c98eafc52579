"""A policy's touchdowns: roll and pitch at each landing, which of them fails the 0.25 rad tolerance,
and the pitch's sign, over N worlds x STEPS policy steps at one commanded speed on a terrain preset.
  python diag_landing.py CHECKPOINT [TERRAIN] [SPEED]   (N, STEPS env vars; CPU)"""
import dataclasses, os, sys, torch
from dhim.inference import load_policy

path = sys.argv[1]; terrain = sys.argv[2] if len(sys.argv) > 2 else "plane"; vx = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5
n = int(os.environ.get("N", 32)); steps = int(os.environ.get("STEPS", 500))

def edit(c):  # a fixed command: v_x^cmd = vx, h_cmd the middle of the range (as Table I)
    cmd = c.commands
    h = sum(cmd.h_cmd_range_m) / 2
    return dataclasses.replace(c, commands=dataclasses.replace(cmd, vx_range_mps=[vx, vx], vx_choices_mps=[],
                                                                 h_cmd_range_m=[h, h]))
torch.manual_seed(0)
p = load_policy(path, device="cpu", num_envs=n, terrain=terrain, env_cfg_edit=edit)
env = p.env; obs = env.get_observations(); tol = env.cfg.landing.roll_pitch_tol_rad
rolls, pitches, falls = [], [], 0
with torch.inference_mode():
    for _ in range(steps):
        obs, _, dones, ex = env.step(p.act(obs))
        j = env.last_jump_ended
        if j.any():
            rolls.append(env.touchdown_roll[j].clone()); pitches.append(env.touchdown_pitch[j].clone())
        falls += int((dones & ~ex["time_outs"].bool()).sum())
r = torch.cat(rolls); q = torch.cat(pitches); ok_r = r.abs() <= tol; ok_p = q.abs() <= tol
print(f"{os.path.basename(os.path.dirname(path)) or path}/{os.path.basename(path)} {terrain} v{vx}: {len(r)} landings, "
      f"falls {falls}, level {100 * (ok_r & ok_p).float().mean():.0f}% | fail by roll only {100 * (~ok_r & ok_p).float().mean():.0f}%, "
      f"pitch only {100 * (ok_r & ~ok_p).float().mean():.0f}%, both {100 * (~ok_r & ~ok_p).float().mean():.0f}% | "
      f"pitch mean {q.mean():+.3f} (|pitch| {q.abs().mean():.3f}; > +tol {100 * (q > tol).float().mean():.0f}%, "
      f"< -tol {100 * (q < -tol).float().mean():.0f}%) |roll| {r.abs().mean():.3f}")
