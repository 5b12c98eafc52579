"""Teacher alone on a heightfield, with fall causes and the touchdown attitude; variants via env vars."""
import os, sys, time, math, torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from dhim.config import CONFIG_DIR, build_env_cfg
from dhim.imitate import split_config, collection_env_cfg, place_worlds
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.algo.imitation import ScriptedTeacher

over = sys.argv[1:]
with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
    cfg = compose("imitate", overrides=over)
train_cfg, icfg = split_config(cfg)
n = int(os.environ.get("N", 64)); steps = int(os.environ.get("STEPS", 500))
train_cfg.num_envs = n; train_cfg.device = "cpu"
env_cfg = collection_env_cfg(build_env_cfg(train_cfg, num_envs=n), icfg)
torch.manual_seed(env_cfg.seed)
env = LunarPronkEnv(env_cfg, device="cpu", episode_extras="accumulate")
place_worlds(env, icfg)
teacher = ScriptedTeacher(env, icfg.teacher, adapt=icfg.teacher_adapts, **icfg.teacher_options())
c = teacher.controller
# variants
PG = float(os.environ.get("PITCH_GAIN", 0)); PKD = float(os.environ.get("PITCH_KD", 0))
if PG or PKD:
    orig = c.__class__.__call__
    def call(self):
        a = orig(self)
        k = self.since_touchdown
        ph = os.environ.get("PHASE", "both")
        lo = self.crouch_steps if ph == "push" else 0
        hi = self.crouch_steps if ph == "crouch" else self.crouch_steps + self.extend_steps + self.push_hold_steps
        stance = (k >= lo) & (k < hi) & env.foot_contact.any(-1)
        # nose down (pitch>0 by env convention?) -> lengthen front legs... sign tested by SIGN
        s = float(os.environ.get("SIGN", 1))
        corr = s * (PG * env.pitch + PKD * env.base_ang_vel_b[:, 1])
        unit = self.thigh_unit if os.environ.get("UNIT") == "thigh" else self.lengthen
        a = a + torch.where(stance.unsqueeze(-1), corr.unsqueeze(-1) * self.front_sign * unit, torch.zeros_like(a))
        return a
    import types; c.__call__ = types.MethodType(call, c)
    teacher.forward = lambda obs=None: c.__call__()
LG = float(os.environ.get("LEVEL_GAIN", 0))
if LG:
    orig2 = c.__call__
    def call2():
        a = orig2()
        k = c.since_touchdown
        ph = os.environ.get("LPHASE", "both")
        lo = c.crouch_steps if ph == "push" else 0
        hi = c.crouch_steps if ph == "crouch" else c.crouch_steps + c.extend_steps + c.push_hold_steps
        stance = (k >= lo) & (k < hi) & env.foot_contact.any(-1)
        z = env.sim.geom_xpos[:, env.foot_geoms, 2]
        dz = z - z.mean(-1, keepdim=True)  # (N, 4) legs FR FL RR RL
        u = -LG * dz / 0.12  # lengthen units per leg
        corr = (u.repeat_interleave(3, -1)) * c.lengthen
        return a + torch.where(stance.unsqueeze(-1), corr, torch.zeros_like(a))
    c.__call__ = call2
    teacher.forward = lambda obs=None: c.__call__()
REACH = os.environ.get("REACH")
if REACH is not None:
    reach_r = float(REACH)
    orig3 = c.__call__
    def call3():
        a = orig3()
        k = c.since_touchdown
        crouching = (k >= 0) & (k < c.crouch_steps)
        if os.environ.get("REACH_PUSH"):
            crouching = (k >= 0) & (k < c.crouch_steps + c.extend_steps)
        free = ~env.foot_contact  # (N, 4)
        m = (crouching.unsqueeze(-1) & free).repeat_interleave(3, -1)
        return torch.where(m, reach_r * c.lengthen.expand_as(a), a)
    c.__call__ = call3
    teacher.forward = lambda obs=None: c.__call__()
FKP = float(os.environ.get("FKP", 0)); FKD = float(os.environ.get("FKD", 0))
if FKP or FKD or os.environ.get("FLEN") or os.environ.get("FROLL"):
    orig4 = c.__call__
    def call4():
        a = orig4()
        air = ~env.foot_contact.any(-1)
        if os.environ.get("DESC"):
            air = air & (env.v_z < float(os.environ["DESC"]))
        u = FKP * env.pitch + FKD * env.base_ang_vel_b[:, 1]
        FLEN = float(os.environ.get("FLEN", 0)); FROLL = float(os.environ.get("FROLL", 0))
        corr = u.unsqueeze(-1) * c.thigh_unit - FLEN * env.pitch.unsqueeze(-1) * c.front_sign * c.lengthen \
            + FROLL * env.roll.unsqueeze(-1) * c.right_sign * c.lengthen
        return a + torch.where(air.unsqueeze(-1), corr, torch.zeros_like(a))
    c.__call__ = call4
    teacher.forward = lambda obs=None: c.__call__()
RKD = float(os.environ.get("RKD", 0)); RKP = float(os.environ.get("RKP", 0))
if RKD or RKP:  # stance (crouch and push-off, a foot down): legs of the side rolling down lengthen by RKD per rad/s of roll rate
    orig5 = c.__call__
    def call5():
        a = orig5()
        k = c.since_touchdown
        ph = os.environ.get("RPHASE", "both")
        lo = c.crouch_steps if ph == "push" else 0
        hi = c.crouch_steps + c.extend_steps + c.push_hold_steps
        stance = (k >= lo) & (k < hi) & env.foot_contact.any(-1)
        u = RKD * env.base_ang_vel_b[:, 0] + RKP * env.roll
        corr = u.unsqueeze(-1) * c.right_sign * c.lengthen
        return a + torch.where(stance.unsqueeze(-1), corr, torch.zeros_like(a))
    c.__call__ = call5
    teacher.forward = lambda obs=None: c.__call__()
causes = {"contact": 0, "tilt": 0}
td_roll, td_pitch = [], []
orig_tc = env._termination_causes
def tc(bad):
    d = orig_tc(bad)
    for k in causes: causes[k] += int(d[k].sum())
    return d
env._termination_causes = tc
falls = 0; t0 = time.time(); jumps = 0; land = 0; apex_err = 0.0
lv_f = torch.zeros(10); lv_n = torch.zeros(10)
lo_p, lo_w, lo_r = [], [], []
wy_by_k = torch.zeros(42); n_by_k = torch.zeros(42); nc_by_k = torch.zeros(42)
prev_air = torch.zeros(n, dtype=torch.bool)
with torch.inference_mode():
    for i in range(steps):
        obs, r, dones, ex = env.step(teacher())
        air = ~env.foot_contact.any(-1)
        lift = air & ~prev_air
        if lift.any():
            lo_p.append(env.pitch[lift].clone()); lo_w.append(env.base_ang_vel_b[lift, 1].clone()); lo_r.append(env.base_ang_vel_b[lift, 0].clone())
        prev_air = air
        kk = c.since_touchdown.clamp(-1, 40) + 1
        wy_by_k.index_add_(0, kk, env.base_ang_vel_b[:, 1].abs()); n_by_k.index_add_(0, kk, torch.ones(n))
        nc_by_k.index_add_(0, kk, env.foot_contact.float().sum(-1))
        j = env.last_jump_ended
        if j.any():
            td_roll.append(env.touchdown_roll[j].clone()); td_pitch.append(env.touchdown_pitch[j].clone())
        teacher.reset(dones)
        f = dones & ~ex["time_outs"].bool()
        falls += int(f.sum())
        if env.curriculum is not None:
            lv = env.curriculum.levels
            lv_f.index_add_(0, lv[f].cpu(), torch.ones(int(f.sum())))
tr = torch.cat(td_roll); tp = torch.cat(td_pitch)
tot = env.jump_count.sum()
ws = n * steps * env.dt
print(f"{' '.join(over)} PG={PG} PKD={PKD} | falls/20s {20*falls/ws:.2f} (contact {causes['contact']} tilt {causes['tilt']}) "
      f"| jumps/20s {20*len(tr)/ws:.1f} | td |roll| {tr.abs().mean():.3f} |pitch| {tp.abs().mean():.3f} pitch mean {tp.mean():+.3f} "
      f"| landing {(((tr.abs()<=env.cfg.landing.roll_pitch_tol_rad)&(tp.abs()<=env.cfg.landing.roll_pitch_tol_rad)).float().mean()*100):.0f}% "
      f"| liftoff |pitch| {torch.cat(lo_p).abs().mean():.3f} |w_y| {torch.cat(lo_w).abs().mean():.3f} |w_x| {torch.cat(lo_r).abs().mean():.3f} "
      f"| falls by level {lv_f.int().tolist()} | {time.time()-t0:.0f}s", flush=True)

if os.environ.get("BYK"):
    m = n_by_k > 0
    print("k: " + " ".join(f"{k-1}:{w:.2f}/{c_:.1f}" for k, (w, c_) in enumerate(zip((wy_by_k / n_by_k.clamp(min=1)).tolist(), (nc_by_k / n_by_k.clamp(min=1)).tolist())) if m[k]))
