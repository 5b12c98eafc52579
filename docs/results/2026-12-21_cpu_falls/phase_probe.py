"""Can the student tell the teacher's push step from what its actor reads? The teacher (the shipped
checkpoint's imitation keys) drives 32 worlds x 14 s on the plane (sim2real none, v_x^cmd 0.5, h_cmd 0.575,
the task's observation noise); at the steps k 8-11 of its clock (the crouch's last two, the push's first
two) a small MLP, fit on 70 % of the jumps, predicts k from (a) the actor's input [normalized o_t, z_t] of
the shipped student (z_t: its estimator's output), (b) o_t alone, (c) o_t with the raw short and long
histories. Held-out accuracy; chance is ~25 %.

    python docs/results/2026-12-21_cpu_falls/phase_probe.py
"""
import torch
from dhim.inference import load_policy
from dhim.envs.scripted import ScriptedController

torch.manual_seed(0)
n, steps = 32, 700
pol = load_policy("checkpoints/lunar_pronk_dual.pt", device="cpu", num_envs=n, terrain="plane", sim2real="none")
env, actor = pol.env, pol.actor
env.fixed_vx_cmd = torch.full((n,), 0.5); env.fixed_h_cmd = torch.full((n,), 0.575)
feats = {"actor input": [], "o_t": [], "o_t + histories": []}
ks, jump_id = [], []
with torch.inference_mode():
    obs, _ = env.reset()
    T = ScriptedController(env, ["pronk_fwd"] * n, adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
    T.reset(torch.ones(n, dtype=torch.bool))
    jumps = torch.zeros(n, dtype=torch.long)
    for t in range(steps):
        a = T()
        k = T.since_touchdown
        m = (k >= 8) & (k <= 11) & (t > 60)
        if m.any():
            x = actor.get_latent(obs)
            o = x[:, :actor.obs_dim]
            feats["actor input"].append(x[m]); feats["o_t"].append(o[m])
            feats["o_t + histories"].append(torch.cat([o, obs[actor.short_hist_group].flatten(1), obs[actor.long_hist_group].flatten(1)], -1)[m])
            ks.append(k[m] - 8); jump_id.append((jumps * n + torch.arange(n))[m])
        obs, rew, dones, extras = env.step(a)
        jumps = jumps + env.last_jump_ended.long()
        T.reset(dones)
y, jid = torch.cat(ks), torch.cat(jump_id)
ids = jid.unique(); perm = ids[torch.randperm(len(ids))]
train_ids = perm[: int(0.7 * len(ids))]
tr = torch.isin(jid, train_ids)
print(f"{len(y)} samples of {len(ids)} jumps (k 8-11)")
for name, f in feats.items():
    X = torch.cat(f); mu, sd = X[tr].mean(0), X[tr].std(0) + 1e-6; X = (X - mu) / sd
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[1], 128), torch.nn.ELU(), torch.nn.Linear(128, 4))
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
    for it in range(1500):
        loss = torch.nn.functional.cross_entropy(net(X[tr]), y[tr]); opt.zero_grad(); loss.backward(); opt.step()
    with torch.no_grad():
        pred = net(X[~tr]).argmax(-1)
    acc = (pred == y[~tr]).float().mean()
    push_acc = ((pred >= 2) == (y[~tr] >= 2)).float().mean()
    print(f"{name:18s} ({X.shape[1]} features): k held-out accuracy {100 * acc:.0f} %, crouch-or-push {100 * push_acc:.0f} %")
