"""Cable-tension fluctuation on the emulated testbed with scripted motions (no policy needed).

Worlds: the robot standing still, and two scripted pronk cycles (all four legs crouch, then
extend fast, then hold the nominal pose; small and large amplitude) every ``period_s``. The
physics runs with decimation 1 (the PD law is evaluated every physics step either way), so
the cable force is logged at the physics rate (200 Hz), like a tension sensor, not only at
the 50 Hz policy rate. ``python scripts/matrix_eval.py --tension-demo`` prints the table.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from dhim.matrix.config import MatrixCfg
from dhim.matrix.rig import MatrixRig
from dhim.matrix.scene import MatrixScene

#: (name, amplitude of the scripted crouch/extend actions)
MOTIONS = (("standing", 0.0), ("hops, small", 1.0), ("hops, large", 1.5))


def scripted_pronk_action(t: float, amp: torch.Tensor, period_s: float = 1.6, start_s: float = 1.0,
                          crouch_s: float = 0.35, push_s: float = 0.15) -> torch.Tensor:
    """Actions (n, 12) at time t: crouch (thigh +1, calf -1) for crouch_s, extend (thigh -1.6,
    calf +2) for push_s, then the nominal pose until the next cycle; scaled per world by amp."""
    a = torch.zeros(amp.shape[0], 12, device=amp.device)
    if t >= start_s:
        ph = (t - start_s) % period_s
        if ph < crouch_s:
            a[:, 1::3], a[:, 2::3] = 1.0, -1.0
        elif ph < crouch_s + push_s:
            a[:, 1::3], a[:, 2::3] = -1.6, 2.0
    return a * amp.unsqueeze(-1)


class ScriptedHopPolicy:
    """``scripted_pronk_action`` as a policy callable (open loop: it counts its own calls at
    the policy rate ``dt``); a scripted baseline for the protocol (``--scripted hop``)."""

    def __init__(self, dt: float, amp: float = 1.0):
        self.dt, self.amp, self.k = dt, amp, 0

    def __call__(self, obs) -> torch.Tensor:
        n = obs.batch_size[0]
        a = scripted_pronk_action(self.k * self.dt, torch.full((n,), self.amp, device=obs.device))
        self.k += 1
        return a


def tension_demo(mcfg: MatrixCfg | None = None, duration_s: float = 8.0, settle_s: float = 1.0, device: str = "cpu",
                 sim_cfg=None) -> list[dict]:
    """Run the scripted motions; per world: lift statistics in kg-equivalent (f / g_earth; the
    cable tension is half of it), slack share, CoM height range, airborne share."""
    from dhim.sim.config import SimCfg
    from dhim.sim.simulator import Simulator

    mcfg = mcfg or MatrixCfg()
    base = sim_cfg or SimCfg()
    scene = MatrixScene(mcfg, task_gravity_mps2=base.gravity_mps2)
    dec = base.decimation
    sim = Simulator(dataclasses.replace(base, decimation=1), nworld=len(MOTIONS), device=device, spec_hook=scene.spec_hook)
    rig = MatrixRig(scene, sim)
    n = sim.nworld
    q = sim.stance_qpos_t.expand(n, -1).clone()
    v = torch.zeros_like(sim.qvel)
    rig.fill_reset(q, v)
    sim.reset_worlds(torch.ones(n, dtype=torch.bool, device=sim.device), q, v, sim.stance_ctrl_t.expand(n, -1))
    amp = torch.tensor([m[1] for m in MOTIONS], device=sim.device)
    dt = sim.dt
    steps = int(round(duration_s / dt))
    f_log, z_log, c_log = [], [], []
    ctrl = sim.stance_ctrl_t.expand(n, -1).clone()
    for i in range(steps):
        if i % dec == 0:  # the policy rate: targets held for `decimation` physics steps
            ctrl = sim.stance_ctrl_t + 0.25 * scripted_pronk_action(i * dt, amp)
        rig.apply_belt()
        sim.step(ctrl)
        f_log.append(rig.cable_force().clone())
        z_log.append(sim.subtree_com[:, sim.trunk_body, 2].clone())
        c_log.append(sim.geom_in_contact(sim.foot_geoms).any(-1))
    f = torch.stack(f_log).cpu().numpy()
    z = torch.stack(z_log).cpu().numpy()
    c = torch.stack(c_log).cpu().numpy()
    g = scene.g_earth
    k0 = int(round(settle_s / dt))
    static = scene.static_lift_n / g
    out = []
    for w, (name, _) in enumerate(MOTIONS):
        fw = f[k0:, w] / g
        out.append({
            "motion": name, "static_kg": static, "mean_kg": float(fw.mean()), "min_kg": float(fw.min()),
            "max_kg": float(fw.max()), "p5_kg": float(np.percentile(fw, 5)), "p95_kg": float(np.percentile(fw, 95)),
            "std_kg": float(fw.std()), "slack_pct": float(100 * (fw <= 0).mean()),
            "com_z_min": float(z[k0:, w].min()), "com_z_max": float(z[k0:, w].max()),
            "airborne_pct": float(100 * (~c[k0:, w]).mean()),
        })
    return out


def format_demo(rows: list[dict], scene_info: str = "") -> str:
    lines = ["**Cable pull on the harness, kg-equivalent (f / g_earth; tension = half), 200 Hz**", "",
             "| motion | static | mean | min | p5 | p95 | max | std | slack % | CoM z [m] | airborne % |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['motion']} | {r['static_kg']:.2f} | {r['mean_kg']:.2f} | {r['min_kg']:.2f} | {r['p5_kg']:.2f} | "
                     f"{r['p95_kg']:.2f} | {r['max_kg']:.2f} | {r['std_kg']:.2f} | {r['slack_pct']:.1f} | "
                     f"{r['com_z_min']:.2f}-{r['com_z_max']:.2f} | {r['airborne_pct']:.0f} |")
    return "\n".join(lines) + (f"\n\n{scene_info}" if scene_info else "")
