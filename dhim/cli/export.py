"""Export a checkpoint for deployment: one self-contained ONNX file + policy.json beside it.

  dhim-export --checkpoint runs/<run>[/model_1500.pt] [--out policy.onnx]

Without --out: runs/<run>/policy.onnx (and policy.json), in the checkpoint's folder.

policy.onnx: inputs obs (B, 45), short_hist (B, 270), long_hist (B, 675); outputs actions
(B, 12) and estimates (B, 4: v_x, v_y, v_z, h) — or obs -> actions for estimator=none.
policy.json: joint order, nominal pose, action scale/clip, PD gains, torque limit, observation
layout/scales/clip, noise (off at deploy), histories, rates, gravity, commands, episode rules,
physics settings and terrain (docs/deploy.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a run dir (its latest model_*.pt) or a model_*.pt")
    p.add_argument("--out", help="ONNX file to write; the JSON goes beside it (.json). "
                   "Default: policy.onnx in the checkpoint's folder (the run dir)")
    args = p.parse_args(argv)
    if not Path(args.checkpoint).exists():
        p.error(f"checkpoint not found: {args.checkpoint}")
    if args.out is not None and not args.out.endswith(".onnx"):
        p.error(f"--out must end in .onnx, got {args.out}")

    from dhim.deploy.spec import export_policy

    try:
        onnx_path, json_path = export_policy(args.checkpoint, args.out)
    except (FileNotFoundError, ValueError) as e:
        print(f"[export] error: {e}", file=sys.stderr)
        return 2
    print(f"[export] wrote {onnx_path} ({onnx_path.stat().st_size / 1e6:.2f} MB) and {json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
