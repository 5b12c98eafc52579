"""Offscreen rendering (MuJoCo) and the estimation figure (matplotlib).

Pick the GL backend before mujoco is imported: ``choose_gl_backend()`` probes EGL (a GPU
machine, or Mesa's software EGL on a CPU one), then OSMesa, each in a subprocess, and sets
MUJOCO_GL; it returns None when no offscreen GL works (then no video is written).
"""

from __future__ import annotations

import os
import subprocess
import sys

PROBE = "import mujoco; c = mujoco.GLContext(64, 64); c.make_current(); c.free()"


def choose_gl_backend() -> str | None:
    if os.environ.get("MUJOCO_GL"):
        cands = [os.environ["MUJOCO_GL"]]
    else:
        cands = ["egl", "osmesa"]
    for gl in cands:
        env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl)
        try:
            r = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, timeout=60)
        except subprocess.TimeoutExpired:
            continue
        if r.returncode == 0:
            os.environ["MUJOCO_GL"] = gl
            os.environ["PYOPENGL_PLATFORM"] = gl
            return gl
    return None


def render_frames(mjm, qpos_seq, width: int = 480, height: int = 360, distance: float = 2.2):
    """Frames (H, W, 3) uint8 of world-0 states ``qpos_seq`` (T, nq), camera following the trunk."""
    import mujoco
    import numpy as np

    d = mujoco.MjData(mjm)
    r = mujoco.Renderer(mjm, height, width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation, cam.azimuth = distance, -15.0, 135.0
    frames = []
    try:
        for q in qpos_seq:
            d.qpos[:] = q
            mujoco.mj_forward(mjm, d)
            cam.lookat[:] = d.qpos[0:3]
            r.update_scene(d, camera=cam)
            frames.append(np.array(r.render()))
    finally:
        r.close()
    return frames


def write_mp4(frames, path: str, fps: int) -> None:
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise RuntimeError("writing MP4 needs imageio-ffmpeg: pip install 'dhim[viz]'") from e
    h, w = frames[0].shape[:2]
    gen = imageio_ffmpeg.write_frames(path, (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                      macro_block_size=8, quality=6)
    gen.send(None)
    for f in frames:
        gen.send(f.tobytes())
    gen.close()


def plot_estimates(t, est, truth, path: str, title: str, window: tuple[float, float] | None = None) -> None:
    """The paper's Fig. 5: estimated vs true v_z and h over a jump cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for a, i, name, unit in ((ax[0], 2, "v_z", "m/s"), (ax[1], 3, "h", "m")):
        a.plot(t, truth[:, i], "k-", lw=1.5, label=f"true {name}")
        if est is not None:
            a.plot(t, est[:, i], "-", color="tab:orange", lw=1.2, label=f"estimated {name}")
        a.set_ylabel(f"{name} [{unit}]")
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
        if window is not None:
            a.axvspan(*window, color="tab:blue", alpha=0.08)
    ax[1].set_xlabel("time [s]")
    ax[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
