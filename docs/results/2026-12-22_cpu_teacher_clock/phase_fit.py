"""Can the student's inputs tell the teacher's phase? Collect teacher-labelled states in the beta mix
of a checkpoint's student and the teacher (plane, the imitation's collection config, 64 worlds), then
fit fresh MLPs (the actor's shape, 512-256-128) offline on different inputs and compare their label
error on the training worlds and on held-out ones (the last quarter of the worlds):
  A  [normalize(o_t), z_t]                (the student's input)
  B  A + the short history (6 frames)     (what the short encoder reads, given to the MLP directly)
  D  A + the long history (15 frames)     (what the long encoder reads)
  C  A + the teacher's phase clocks        (oracle: steps since the touchdown, steps airborne, one-hot)

  python docs/results/2026-12-22_cpu_teacher_clock/phase_fit.py CHECKPOINT BETA STEPS FIT_STEPS [overrides]
  e.g. checkpoints/lunar_pronk_dual.pt 0.5 4000 6000 (CPU: 2 min collecting, ~3 min a fit); overrides are
  dhim-imitate's (imitation.teacher_ramps=true); FITS=A,C fits those inputs only"""
import os, sys, time
import torch
from torch import nn
from dhim.config import compose
from dhim.imitate import split_config, imitation_num_envs, collection_env_cfg, place_worlds
from dhim.config import build_env_cfg, build_runner_cfg
from dhim.algo.imitation import ImitationRunner
from dhim.envs.lunar_pronk import LunarPronkEnv

ckpt = sys.argv[1]; beta = float(sys.argv[2]); steps = int(sys.argv[3]); fit_steps = int(sys.argv[4])
torch.manual_seed(0)
cfg = compose(["device=cpu", "num_envs=64", *sys.argv[5:]], config_name="imitate")
train_cfg, icfg = split_config(cfg)
train_cfg.device = "cpu"
env_cfg = collection_env_cfg(build_env_cfg(train_cfg, num_envs=64), icfg)
env = LunarPronkEnv(env_cfg, device="cpu", episode_extras="accumulate")
place_worlds(env, icfg)
runner = ImitationRunner(env, build_runner_cfg(train_cfg), icfg, log_dir=None, device="cpu",
                         config=None, machine="cpu")
runner.runner.load(ckpt)
alg, teacher, student = runner.alg, runner.teacher, runner.alg._raw_student
ctl = teacher.controller
rec = {k: [] for k in ("x", "short", "long", "label", "k", "air", "push", "fell")}
obs = env.get_observations()
gen = torch.Generator().manual_seed(1)
t0 = time.time()
with torch.inference_mode():
    student.eval()
    for s in range(steps):
        x = student.get_latent(obs)
        mean = student.mlp(x)
        mean = student.distribution.deterministic_output(mean) if student.distribution is not None else mean
        label = teacher(obs)
        use_t = torch.rand(64, generator=gen) < beta
        act = torch.where(use_t.unsqueeze(-1), label, mean)
        rec["x"].append(x.clone()); rec["short"].append(obs[student.short_hist_group].clone()); rec["long"].append(obs[student.long_hist_group].clone())
        rec["label"].append(label.clone()); rec["k"].append(ctl.since_touchdown.clone())
        rec["air"].append(ctl.airborne.clone()); rec["push"].append(ctl.pushing_now.clone())
        obs, rew, dones, extras = env.step(act)
        teacher.reset(dones)
        rec["fell"].append((dones & ~extras["time_outs"].bool()).clone())
print(f"collected {steps} x 64 in {time.time()-t0:.0f} s; falls {int(torch.stack(rec['fell']).sum())}", flush=True)
R = {k: torch.stack(v) for k, v in rec.items()}  # [T, N, ...]
T, N = R["label"].shape[:2]
short = R["short"]; short = (short - short.mean((0, 1))) / (short.std((0, 1)) + 1e-3)
long_ = R["long"]; long_ = (long_ - long_.mean((0, 1))) / (long_.std((0, 1)) + 1e-3)
k = R["k"].clamp(-1, 30) + 1; air = R["air"].clamp(0, 30)
oracle = torch.cat([nn.functional.one_hot(k, 32).float(), nn.functional.one_hot(air, 31).float()], -1)
inputs = {"A [o,z]": R["x"], "B [o,z,short]": torch.cat([R["x"], short], -1), "D [o,z,long]": torch.cat([R["x"], long_], -1), "C [o,z,phase]": torch.cat([R["x"], oracle], -1)}
train_w = torch.arange(N) < (3 * N) // 4
label = R["label"]
kk = R["k"]
masks = {"all": torch.ones(T, N, dtype=torch.bool), "push": R["push"], "crouch k0-9": (kk >= 0) & (kk < 10),
         "flight/hold": (kk >= 15) | (kk < 0)}
fits = os.environ.get("FITS")
for name, X in inputs.items():
    if fits and name[0] not in fits.split(","):
        continue
    torch.manual_seed(2)
    mlp = nn.Sequential(nn.Linear(X.shape[-1], 512), nn.ELU(), nn.Linear(512, 256), nn.ELU(), nn.Linear(256, 128), nn.ELU(), nn.Linear(128, 12))
    opt = torch.optim.Adam(mlp.parameters(), lr=1e-3)
    Xtr, Ytr = X[:, train_w].reshape(-1, X.shape[-1]), label[:, train_w].reshape(-1, 12)
    t1 = time.time()
    for i in range(fit_steps):
        idx = torch.randint(Xtr.shape[0], (2048,))
        loss = (mlp(Xtr[idx]) - Ytr[idx]).square().mean()
        opt.zero_grad(); loss.backward(); opt.step()
    with torch.no_grad():
        err = (mlp(X) - label).square().mean(-1)  # [T, N]
    parts = []
    for mname, m in masks.items():
        tr = err[m & train_w].mean(); te = err[m & ~train_w].mean()
        parts.append(f"{mname} {tr:.4f}/{te:.4f}")
    print(f"{name:16s} train/held-out MSE: " + " | ".join(parts) + f" ({time.time()-t1:.0f} s)", flush=True)
