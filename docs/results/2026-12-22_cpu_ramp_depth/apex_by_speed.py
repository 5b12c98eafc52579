import sys, torch
from dhim.inference import eval_h_cmd, load_policy
for ck in sys.argv[1:]:
    for vx in (0.3, 0.5, 0.7):
        pol = load_policy(ck, device="cpu", num_envs=16, terrain="plane")
        env = pol.env
        h = eval_h_cmd(env.cfg.commands.h_cmd_range_m)
        env.fixed_vx_cmd = torch.full((16,), vx); env.fixed_h_cmd = torch.full((16,), h)
        apex = []
        with torch.inference_mode():
            obs, _ = env.reset()
            for _ in range(500):
                obs, _, d, _ = env.step(pol.act(obs))
                m = env.last_jump_ended
                apex += (env.apex_h[m] - h).tolist()
        a = torch.tensor(apex)
        print(ck, f"vx {vx}: {len(apex)} jumps, apex - h_cmd {a.mean():+.3f} m (sd {a.std():.3f}), |err| {a.abs().mean():.3f} m", flush=True)
