"""The feet's and calves' contacts with the ground while the scripted pronk (the imitation's teacher, the
shipped keys) pronks: 32 worlds x 400 policy steps, every contact at a policy step's last substep, on the
plane or on the curriculum terrain's pure_flat column (levels 0-5), under the imitation's collection
config (sim2real none, v_x^cmd [0, 0.5]). Their count and how far their normals lean.

    python docs/results/2026-12-21_cpu_hfield_surface/normals.py plane|pf [overrides, e.g. task.sim.hfield_surface_contacts=false]
"""
import sys, torch, warp as wp
from dhim.config import compose, build_env_cfg
from dhim.imitate import split_config, collection_env_cfg, place_worlds
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.envs.scripted import ScriptedController
where = sys.argv[1]
n = 32
ov = ["device=cpu", f"num_envs={n}"] + ([] if where == "plane" else ["imitation.terrain=null", "terrain=curriculum", f"imitation.terrain_types=[{__import__('os').environ.get('TYPE', 'pure_flat')}]"]) + sys.argv[2:]
cfg = compose(ov, config_name="imitate")
tcfg, icfg = split_config(cfg)
env = LunarPronkEnv(collection_env_cfg(build_env_cfg(tcfg, num_envs=n), icfg), device="cpu")
place_worlds(env, icfg)
s = env.sim
foot = set(s.geoms_by_class["foot"]); calf = set(s.geoms_by_class["calf"])
T = ScriptedController(env, ["pronk_fwd"] * n, adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
obs, _ = env.reset(); T.reset(torch.ones(n, dtype=torch.bool))
nz = []; cnt = {}; calfn = 0; calfnz = []; lat = []
with torch.inference_mode():
    for t in range(400):
        obs, r, d, ex = env.step(T()); T.reset(d)
        na = int(wp.to_torch(s.d.nacon)[0])
        g = wp.to_torch(s.d.contact.geom)[:na].cpu(); dist = wp.to_torch(s.d.contact.dist)[:na].cpu()
        fr = wp.to_torch(s.d.contact.frame)[:na].cpu(); w = wp.to_torch(s.d.contact.worldid)[:na].cpu()
        for i in range(na):
            if dist[i] > 0.002: continue
            gg = [int(x) for x in g[i]]
            rob = gg[0] if gg[0] in foot or gg[0] in calf else gg[1]
            nrm = fr[i, 0]
            if rob in foot:
                nz.append(abs(float(nrm[2]))); cnt[(int(w[i]), rob)] = cnt.get((int(w[i]), rob), 0) + 1
            elif rob in calf:
                calfn += 1; calfnz.append(abs(float(nrm[2])))
nz = torch.tensor(nz)
per = torch.tensor(list(cnt.values()), dtype=torch.float)
print(f"{where} {sys.argv[2:]}: foot contacts {len(nz)}, |n_z| mean {nz.mean():.4f}, <0.99: {(nz<0.99).float().mean()*100:.1f}%, <0.9: {(nz<0.9).float().mean()*100:.1f}%, <0.5: {(nz<0.5).float().mean()*100:.1f}%; calf contacts {calfn}" + (f", calf |n_z|<0.9 {(torch.tensor(calfnz)<0.9).float().mean()*100:.1f}%" if calfn else ""))
