"""Peak memory of DAgger's aggregate at the GPU recipe's shapes (500 worlds x 400 steps a round, max_samples 1 M:
5 rounds kept), on the CPU: 7 rounds appended; ru_maxrss before and after, and the time per round's append.

    python docs/results/2026-12-21_h100_dagger_draws/aggregate_memory.py LABEL   (~1 min, ~6 GiB of memory; at 4d623c8, before the buffer: ~13 GiB)
"""
import resource, sys, tempfile, time, dataclasses
import torch
from dhim.config import compose
from dhim.imitate import imitate
from rsl_rl.storage import RolloutStorage
from dhim.algo.imitation import DHDAgger
run = tempfile.mkdtemp()
r = imitate(compose(["device=cpu", "num_envs=2", "terrain=plane", "imitation.rounds=0", f"log_dir={run}"], config_name="imitate"), run)
n, t = 500, 400
obs = r.env.get_observations()[:1].expand(n).clone()
storage = RolloutStorage("distillation", n, t, obs, [12], "cpu")
for k in storage.observations.keys():
    storage.observations[k].normal_()
cfg = dataclasses.replace(r.icfg, rounds=30)
alg = DHDAgger(r.alg.student, r.alg.teacher, storage, r.alg.critic, cfg)
rss = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # GiB
base = rss(); ts = []
for i in range(7):
    t0 = time.perf_counter(); size = alg._aggregate(); ts.append(time.perf_counter() - t0)
print(f"{sys.argv[1]}: aggregate {size} samples, peak RSS {base:.2f} GiB before, {rss():.2f} GiB after 7 rounds "
      f"(+{rss() - base:.2f}); append {1000 * sum(ts[5:]) / 2:.0f} ms a round once full")
