"""Why the scripted pronk (the shipped imitation keys) falls on one heightfield type: 64 worlds x 500 policy
steps under the imitation's collection config, levels 0-5; the termination causes counted.

    python docs/results/2026-12-21_cpu_hfield_surface/causes.py <type> [overrides]
"""
import sys, torch
from dhim.config import compose, build_env_cfg
from dhim.imitate import split_config, collection_env_cfg, place_worlds
from dhim.envs.lunar_pronk import LunarPronkEnv
from dhim.envs.scripted import ScriptedController
n = 64
cfg = compose(["device=cpu", f"num_envs={n}", "imitation.terrain=null", "terrain=curriculum", f"imitation.terrain_types=[{sys.argv[1]}]"] + sys.argv[2:], config_name="imitate")
tcfg, icfg = split_config(cfg)
env = LunarPronkEnv(collection_env_cfg(build_env_cfg(tcfg, num_envs=n), icfg), device="cpu")
place_worlds(env, icfg)
seen = {}
orig = env._termination_causes
def spy(bad):
    c = orig(bad); seen.update({k: v.clone() for k, v in c.items()}); return c
env._termination_causes = spy
T = ScriptedController(env, ["pronk_fwd"] * n, adapt=False, push_until_liftoff=True, push_hold_steps=6, h_offset=0.07)
obs, _ = env.reset(); T.reset(torch.ones(n, dtype=torch.bool))
counts = {}
with torch.inference_mode():
    for t in range(500):
        obs, r, d, ex = env.step(T()); T.reset(d)
        term = d & ~ex["time_outs"]
        for i in term.nonzero().flatten().tolist():
            cs = "+".join(c for c, v in seen.items() if bool(v[i])); counts[cs] = counts.get(cs, 0) + 1
print(sys.argv[1:], counts)
