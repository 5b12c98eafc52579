"""(journal 2026-12-21_cpu_seed_spread; run from the project root)
Teacher alone on the plane (sim2real none) at VX_CMD: falls, jumps, mean speed along heading; with
FLIGHT=f: in flight (airborne, not pushing) all thighs get -f*v_x^cmd (feet forward: Raibert-like placement)."""
import os, sys, torch
from dhim.inference import load_policy
from dhim.envs.scripted import ScriptedController, heading
n = int(sys.argv[1]) if len(sys.argv) > 1 else 64
kw = dict(adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
for a in sys.argv[2:]:
    k, v = a.split("="); kw[k] = float(v) if k != "adapt" else bool(int(v))
flight_f = float(os.environ.get("FLIGHT", 0.0))
terrain = os.environ.get("TERRAIN", "plane")
pol = load_policy("checkpoints/lunar_pronk_dual.pt", device="cpu", num_envs=n, terrain=terrain, sim2real="none")
env = pol.env
h = float(os.environ.get("H_CMD", 0.5 * sum(env.cfg.commands.h_cmd_range_m)))
vx = float(os.environ.get("VX_CMD", 0.5))
env.fixed_vx_cmd = torch.full((n,), vx); env.fixed_h_cmd = torch.full((n,), h)
obs, _ = env.reset()
T = ScriptedController(env, ["pronk_fwd"] * n, **kw); T.reset(torch.ones(n, dtype=torch.bool))
thigh = T.thigh_unit
falls = 0; jumps = 0; apex = 0.0; dist = 0.0; tsurv = 0.0; land_ok = 0
start = env.base_pos[:, :2].clone(); alive_t = torch.zeros(n)
steps = 1000
with torch.inference_mode():
    for t in range(steps):
        a = T()
        fl = (T.airborne > 0) & ~T.pushing_now
        a = a - (flight_f * env.vx_cmd * fl.float()).unsqueeze(-1) * thigh
        yaw = heading(env.base_quat); fwd = torch.stack([yaw.cos(), yaw.sin()], -1)
        p0 = env.base_pos[:, :2].clone()
        obs, rew, dones, extras = env.step(a)
        step_d = ((env.base_pos[:, :2] - p0) * fwd).sum(-1)
        dist += float(step_d[~dones].sum())
        jumps += int(env.last_jump_ended.sum()); apex += float((env.apex_h - env.h_cmd).abs()[env.last_jump_ended].sum())
        land_ok += int((env.last_jump_ended & (env.pitch.abs() < 0.25) & (env.roll.abs() < 0.25)).sum())
        falls += int((dones & ~extras["time_outs"]).sum())
        T.reset(dones)
W = n * steps * env.dt
print(f"vx {vx} flight {flight_f} {kw}: falls/20s {falls*20/W:.2f} jumps/20s {jumps*20/W:.1f} apex err {apex/max(jumps,1):.3f} "
      f"level td {land_ok/max(jumps,1):.0%} speed {dist/W:.3f} m/s")
