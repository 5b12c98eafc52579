"""Compile warp's CUDA kernels ahead of time on a CPU-only machine, for a GPU session.

  python dev/aot_cache.py [--arch 90] [--out .devcache/warpcache.tar.xz]

Exercises the simulator and env on the CPU (plane and curriculum terrain, default and fast
contact settings) so that mujoco-warp creates every module it will use, then compiles each module
for the given CUDA arch (90 = H100/H200) with NVRTC and packs the cubins in warp's cache layout
(<version>/<module id>/<module id>.sm<arch>.cubin + .meta). On the GPU machine, unpack it into
~/.cache/warp (dev/gpu_session.sh does) and warp loads those kernels instead of compiling them.
Modules whose hash differs on the GPU (a device-dependent code path) are still compiled there.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tarfile
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arch", type=int, default=90)
    p.add_argument("--out", default=".devcache/warpcache.tar.xz")
    args = p.parse_args()

    import torch
    import warp as wp

    from dhim.config import build_env_cfg, compose
    from dhim.envs.lunar_pronk import LunarPronkEnv

    fast = ["task.sim.cone=pyramidal", "task.sim.impratio=1.0", "task.sim.foot_condim=3",
            "task.sim.iterations=15", "task.sim.ls_iterations=10"]
    for ov in (["terrain=curriculum", *fast], ["terrain=plane", *fast], ["terrain=curriculum"], ["terrain=plane"]):
        env = LunarPronkEnv(build_env_cfg(compose(["device=cpu", *ov]), num_envs=2), device="cpu",
                            episode_extras="accumulate")
        for _ in range(3):
            env.step(torch.zeros(2, 12))
    work = Path(tempfile.mkdtemp())
    flat = work / "flat"
    done = skipped = 0
    for name, mod in list(wp._src.context.user_modules.items()):
        try:
            wp.compile_aot_module(mod, arch=args.arch, module_dir=str(flat))
            done += 1
        except RuntimeError:  # modules of generic functions only: nothing to compile
            skipped += 1
    layout = work / "layout" / wp.config.version
    suffix = f".sm{args.arch}.cubin"
    for cubin in flat.glob(f"*{suffix}"):
        ident = cubin.name[: -len(suffix)]
        d = layout / ident
        d.mkdir(parents=True, exist_ok=True)
        shutil.copy(cubin, d)
        shutil.copy(flat / f"{ident}.meta", d)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tarfile.open(out, "w:xz") as tar:
        tar.add(layout, arcname=wp.config.version)
    print(f"compiled {done} modules for sm_{args.arch} ({skipped} had nothing to compile) -> {out} "
          f"({out.stat().st_size / 1e6:.1f} MB)")
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
