"""Replay the blow-up policy steps that dev/blowup_probe.py saved (--save) under model
variants, one world each, and count the steps that still produce a contact deeper than
--deep-cm or a trunk speed above 5 m/s. Screens narrowphase-side fixes on the very states
that blew up (fixes that change how deep the feet sink need the full probe instead).

  python dev/blowup_replay.py /tmp/events.pt [--variants base hf_base_0.1 ccd_100 ...]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch


def hook_for(variant: str):
    """spec edits of a variant (None: none)."""
    if variant.startswith("hf_base_"):
        base = float(variant.split("_")[-1])

        def hook(spec):
            for hf in spec.hfields:
                hf.size = [hf.size[0], hf.size[1], hf.size[2], base]
        return hook
    if variant.startswith("ccd_"):
        it = int(variant.split("_")[-1])

        def hook(spec):
            spec.option.ccd_iterations = it
        return hook
    if variant.startswith("tol_"):
        tol = float(variant.split("_")[-1])

        def hook(spec):
            spec.option.ccd_tolerance = tol
        return hook
    if variant.startswith("nativeccd_off"):
        def hook(spec):
            spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_NATIVECCD
        return hook
    return None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("events")
    p.add_argument("--variants", nargs="*", default=["base"])
    p.add_argument("--deep-cm", type=float, default=10.0)
    args = p.parse_args()
    from dhim.sim.config import SimCfg
    from dhim.sim.model import HeightField
    from dhim.sim.simulator import Simulator

    blob = torch.load(args.events, weights_only=False)
    events = blob["events"]
    hf = HeightField(blob["heights_m"].numpy(), blob["cell_size_m"])
    base_sim = blob["sim"]
    for variant in args.variants:
        simd = dict(base_sim)
        for kv in variant.split("+"):
            if "=" in kv:
                k, v = kv.split("=", 1)
                simd[k] = type(simd[k])(v) if not isinstance(simd[k], list) else v.strip("[]").split(",")
        cfg = replace(SimCfg(**simd), randomize_friction=True, use_graph=False)
        nsub = cfg.decimation
        cfg = replace(cfg, decimation=1)
        hooks = [hook_for(v) for v in variant.split("+")]
        hooks = [h for h in hooks if h is not None]
        r = Simulator(cfg, 1, hf, "cpu", spec_hook=(lambda spec, hooks=hooks: [h(spec) for h in hooks]) if hooks else None)
        n_deep = n_fast = 0
        worst = []
        for ev in events:
            r.set_state(ev["qpos"][None], ev["qvel"][None], ev["warm"][None], ev["ctrl"][None])
            r.gravity.copy_(ev["grav"].view(1, 3) if ev["grav"].dim() == 1 else ev["grav"][:1])
            r.geom_friction.copy_(ev["fric"][None])
            r.xfrc_applied.copy_(ev["xfrc"][None])
            mind = 0.0
            for _ in range(nsub):
                mjw.step(r.m, r.d)
                nc = int(r.d.nacon.numpy()[0])
                if nc:
                    mind = min(mind, float(r.d.contact.dist.numpy()[:nc].min()))
            v = r.d.qvel.numpy()[0]
            speed = float(np.linalg.norm(v[:3])) if np.isfinite(v).all() else float("inf")
            n_deep += mind < -args.deep_cm / 100
            n_fast += speed > 5.0
            worst.append(mind)
        print(f"{variant:>40}: {len(events)} steps; with a contact deeper than {args.deep_cm:g} cm: {n_deep}, "
              f"trunk speed > 5 m/s after the step: {n_fast}; deepest {min(worst) * 100:.1f} cm", flush=True)


if __name__ == "__main__":
    main()
