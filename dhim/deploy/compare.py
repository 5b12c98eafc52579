"""Open-loop sim-to-sim: the same action sequence from the same initial state in MuJoCo-Warp
(the training simulator, float32) and in the C MuJoCo engine through the deployment runtime
(float64), and how far the two trajectories drift apart. No policy in the loop, so what
diverges is the physics (float precision, solver and collision implementations) plus anything
the runtime gets wrong in applying actions (joint order, scale, PD law, decimation).

  python scripts/sim2sim.py --compare-open-loop [--policy policy.onnx] [--pattern jump|random]
         [--terrain PRESET] [--seconds 2]
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

PATTERNS = ("jump", "random", "stand")
LEVEL_HFIELD = "level_heightfield"  #: a terrain name of this comparison only: z = 0 as an 8 m x 8 m heightfield
#: joint offsets [rad] per leg (hip, thigh, calf) of the open-loop jump: crouch, then push off
_CROUCH = np.array([0.0, 0.4, -0.5])
_EXTEND = np.array([0.0, -0.12, 0.21])


def open_loop_actions(steps: int, dt: float, action_scale: float, pattern: str = "jump", seed: int = 0) -> np.ndarray:
    """(steps, 12) actions in policy units (q* = q_bar + action_scale a), joints FR FL RR RL x
    hip thigh calf.

    ``jump``: stand 0.3 s, crouch 0.2 s, extend 0.1 s (rear legs 1.6x), then the nominal pose:
    one take-off, a lunar flight of ~1 s and a landing within 2 s. ``random``: smoothed
    Gaussian joint-target noise (first-order low-pass, ~0.15 rad std) on a standing robot.
    ``stand``: a = 0 (the robot settles on its feet from 1 cm above the ground)."""
    t = np.arange(steps) * dt
    a = np.zeros((steps, 12))
    if pattern == "jump":
        a[(t >= 0.3) & (t < 0.5)] = np.tile(_CROUCH, 4)
        a[(t >= 0.5) & (t < 0.6)] = np.concatenate([_EXTEND, _EXTEND, 1.6 * _EXTEND, 1.6 * _EXTEND])
    elif pattern == "random":
        rng = np.random.default_rng(seed)
        x = np.zeros(12)
        for i in range(steps):
            x = 0.8 * x + 0.2 * rng.normal(0.0, 0.45, 12)
            a[i] = x
    elif pattern != "stand":
        raise ValueError(f"unknown pattern {pattern!r} (known: {', '.join(PATTERNS)})")
    return (a / action_scale).astype(np.float32)


def quat_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] between (T, 4) quaternions."""
    n1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
    n2 = q2 / np.linalg.norm(q2, axis=-1, keepdims=True)
    return 2.0 * np.arccos(np.clip(np.abs(np.sum(n1 * n2, -1)), 0.0, 1.0))


def compare_open_loop(spec: dict | None = None, seconds: float = 2.0, pattern: str = "jump",
                      terrain: str | None = "plane", seed: int = 0, windows: tuple[float, ...] = (0.5, 1.0, 2.0)) -> dict:
    """Run ``pattern`` for ``seconds`` in both engines, compared at every policy step.

    ``spec``: a policy.json (its physics, control law, joint order); default: the default task
    config. ``terrain``: a preset, None = the spec's training terrain, or ``"level_heightfield"``
    (flat ground as a heightfield: isolates the engines' heightfield collision). Start: the stance pose at
    rest at the centre of patch (0, 0) (the origin on a plane), dropped from the spawn offset
    above the highest ground under it. Returns {"pattern", "terrain", "seconds", "windows":
    {"<w>s": {"base_z_m", "joint_rad", "attitude_deg", "base_xy_m"}} (max absolute divergence
    over [0, w]), "apex_base_z_m": {"warp", "c"}, "series": per-step arrays}."""
    import torch

    from dhim.deploy.mujoco_runtime import MujocoRuntime, build_mj_model, sim_cfg_for
    from dhim.deploy.spec import default_spec
    from dhim.sim.model import JOINT_NAMES, HeightField
    from dhim.sim.simulator import Simulator

    spec = spec or default_spec()
    ctl = spec["control"]
    if list(spec["robot"]["joint_names"]) != list(JOINT_NAMES):
        raise ValueError("the warp Simulator's joint order (dhim.sim.model.JOINT_NAMES) differs from policy.json's")
    if terrain == LEVEL_HFIELD:  # level ground as a heightfield: the heightfield collision alone
        h = np.zeros((81, 81), dtype=np.float32)
        h[0, 0] = 0.05  # a span for MuJoCo's elevation scale, 5.6 m from the robot
        tmap = SimpleNamespace(heights_m=h, cell_size_m=0.1, patch_origins=np.zeros((1, 1, 3), dtype=np.float32))
        from dhim.sim.model import build_model

        mjm = build_model(sim_cfg_for(spec), HeightField(h, 0.1, x0=-4.0, y0=-4.0))
        mjm.opt.gravity[:] = spec["physics"]["gravity"]
    else:
        mjm, tmap = build_mj_model(spec, terrain)
    rt = MujocoRuntime(spec, mjm, terrain_map=tmap)
    rt.spawn(None)
    qpos0 = rt.d.qpos.copy()
    steps = int(round(seconds / rt.dt))
    actions = open_loop_actions(steps, rt.dt, ctl["action_scale"], pattern, seed)

    c_traj = np.zeros((steps + 1, mjm.nq))
    c_traj[0] = rt.d.qpos
    c_con = np.zeros(steps, dtype=int)
    for i in range(steps):
        rt.apply_action(actions[i])
        rt.physics_step()
        c_traj[i + 1] = rt.d.qpos
        c_con[i] = rt.d.ncon

    # MuJoCo-Warp, one world, the training simulator's policy step (graph, PD at every physics step)
    hf = None if tmap is None else HeightField(tmap.heights_m, tmap.cell_size_m,
                                               *((-4.0, -4.0) if terrain == LEVEL_HFIELD else (0.0, 0.0)))
    sim = Simulator(sim_cfg_for(spec), nworld=1, terrain=hf, device="cpu")
    sim.gravity[0] = torch.tensor(spec["physics"]["gravity"], dtype=torch.float32)
    q = torch.as_tensor(qpos0, dtype=torch.float32).unsqueeze(0)
    sim.set_state(q, torch.zeros_like(sim.qvel), torch.zeros_like(sim.qacc_warmstart), q[:, 7:19])
    w_traj = np.zeros_like(c_traj)
    w_traj[0] = sim.qpos[0].numpy()
    q_bar = torch.tensor(ctl["default_joint_pos"], dtype=torch.float32)
    acts = torch.as_tensor(actions).clamp(-ctl["clip_actions"], ctl["clip_actions"])
    w_con = np.zeros(steps, dtype=int)
    for i in range(steps):
        sim.step((q_bar + ctl["action_scale"] * acts[i]).unsqueeze(0))
        w_traj[i + 1] = sim.qpos[0].numpy()
        w_con[i] = int(sim.d.nacon.numpy()[0])  # contacts of the last physics step (one world)

    t = np.arange(steps + 1) * rt.dt
    dz = np.abs(w_traj[:, 2] - c_traj[:, 2])
    dxy = np.linalg.norm(w_traj[:, 0:2] - c_traj[:, 0:2], axis=-1)
    dq = np.abs(w_traj[:, rt.jq] - c_traj[:, rt.jq]).max(-1)
    datt = np.degrees(quat_angle(w_traj[:, 3:7], c_traj[:, 3:7]))
    out = {"pattern": pattern, "terrain": terrain or spec["terrain"]["kind"], "seconds": round(steps * rt.dt, 6),
           "windows": {}}
    for w in windows:
        m = t <= w + 1e-9
        out["windows"][f"{w:g}s"] = {"base_z_m": float(dz[m].max()), "joint_rad": float(dq[m].max()),
                                     "attitude_deg": float(datt[m].max()), "base_xy_m": float(dxy[m].max())}
    out["apex_base_z_m"] = {"warp": float(w_traj[:, 2].max()), "c": float(c_traj[:, 2].max())}
    out["final_base_z_m"] = {"warp": float(w_traj[-1, 2]), "c": float(c_traj[-1, 2])}
    out["contacts"] = {"warp_max": int(w_con.max()), "c_max": int(c_con.max()),
                       "steps_with_different_count": int((w_con != c_con).sum()), "steps": steps}
    out["finite"] = bool(np.isfinite(w_traj).all() and np.isfinite(c_traj).all())
    out["series"] = {"t": t, "base_z_warp": w_traj[:, 2], "base_z_c": c_traj[:, 2], "dz": dz, "dq": dq,
                     "datt_deg": datt}
    return out
