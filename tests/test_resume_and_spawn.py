"""A resumed run takes today's safety limits (and says which differ from its checkpoint's); the
C-MuJoCo runtime spawns with the env's joint-noise foot clearance, so no foot starts inside the
ground."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from dhim import checkpoint as C
from dhim.config import compose

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "tests" / "data" / "smoke_checkpoint_a4aded8.pt"


@pytest.fixture()
def old_limits_ckpt(tmp_path) -> Path:
    """The committed smoke checkpoint with the old 50 m/s blow-up limit and explicit buffers."""
    ck = torch.load(COMMITTED, map_location="cpu", weights_only=False)
    ck["config"]["task"]["termination"]["max_speed_mps"] = 50.0
    ck["config"]["task"]["sim"]["njmax"] = 77
    ck["config"].pop("allow_unfixed_hfield", None)  # written before the key existed
    p = tmp_path / "model_1.pt"
    torch.save(ck, p)
    return p


def test_resume_takes_todays_safety_limits_and_says_which_differ(old_limits_ckpt, capsys):
    p = str(old_limits_ckpt)
    ov = [f"resume={p}"]
    saved = C.config_for_resume(compose(["device=cpu", *ov]), p, ov)
    today = compose(["device=cpu"])
    assert saved.task.termination.max_speed_mps == today.task.termination.max_speed_mps == 10.0
    assert saved.task.sim.njmax is None and saved.allow_unfixed_hfield is False
    out = capsys.readouterr().out
    assert "task.termination.max_speed_mps=10.0 (today's; the checkpoint had 50.0" in out
    assert "task.sim.njmax=None (today's; the checkpoint had 77" in out
    assert "task.sim.nconmax" not in out  # equal: nothing said
    # the task itself is still the checkpoint's, and keeping an old limit takes saying so
    assert saved.task.sim.cone == torch.load(COMMITTED, map_location="cpu", weights_only=False)["config"]["task"]["sim"]["cone"]
    keep = [f"resume={p}", "task.termination.max_speed_mps=50.0"]
    assert C.config_for_resume(compose(["device=cpu", *keep]), p, keep).task.termination.max_speed_mps == 50.0


def test_the_key_table_lists_what_a_resume_may_change():
    text = (ROOT / "docs" / "configuration.md").read_text()  # the top-level keys' table
    row = next(ln for ln in text.splitlines() if ln.startswith("| `resume` |"))
    for key in C.RESUME_MUTABLE:
        assert f"`{key}`" in row, key


# --- the C-MuJoCo runtime's spawn -------------------------------------------------------------
@pytest.fixture(scope="module")
def runtime():
    from dhim.deploy.mujoco_runtime import MujocoRuntime, build_mj_model
    from dhim.deploy.spec import default_spec

    spec = default_spec()
    mjm, tmap = build_mj_model(spec, "plane")
    return MujocoRuntime(spec, mjm, policy=None, terrain_map=tmap)


class _WorstNoise:
    """An rng whose joint noise is the combination that lowers a foot most (found by brute force
    over the corners, as the env's clearance is), no xy noise, yaw 0."""

    def __init__(self, dq: np.ndarray):
        self.dq = dq

    def uniform(self, lo, hi, size=None):
        if size == len(self.dq):
            return self.dq.copy()
        return np.zeros(size) if size is not None else 0.0

    def integers(self, n):
        return 0


def _sole_clearance(rt) -> float:
    """The lowest foot sphere's distance above the ground (plane at 0) after a spawn."""
    r = float(rt.m.geom_size[rt.feet[0], 0])
    return float((rt.d.geom_xpos[rt.feet, 2] - r).min())


def test_the_policy_json_carries_the_envs_spawn_clearance(runtime):
    from dhim.sim.model import build_model, joint_noise_foot_drop
    from dhim.sim.config import SimCfg

    ep = runtime.spec["episode"]
    assert ep["spawn"]["joint_noise_rad"] == 0.05
    assert ep["spawn_joint_noise_clearance_m"] == pytest.approx(0.0136, abs=5e-4)  # the A1 at 0.05 rad
    assert runtime.spawn_clearance_m == ep["spawn_joint_noise_clearance_m"]
    # one function computes it for the export and the runtime's fallback (an old policy.json)
    old = {**runtime.spec, "episode": {k: v for k, v in ep.items() if k != "spawn_joint_noise_clearance_m"}}
    from dhim.deploy.mujoco_runtime import MujocoRuntime

    assert MujocoRuntime(old, runtime.m).spawn_clearance_m == pytest.approx(ep["spawn_joint_noise_clearance_m"], abs=1e-6)
    m = build_model(SimCfg())
    q = m.key_qpos[0].copy()
    assert joint_noise_foot_drop(m, q, runtime.feet, 0.0) == 0.0


def test_the_runtime_spawn_keeps_every_foot_out_of_the_ground(runtime):
    rt = runtime
    noise = float(rt.spec["episode"]["spawn"]["joint_noise_rad"])
    offset = float(rt.spec["episode"]["spawn"]["height_offset_m"])
    # no noise: the stance dropped from height_offset + the clearance (the keyframe's feet touch
    # z = 0 to ~0.1 mm: its joints are not exactly q_bar)
    rt.spawn(None)
    nominal = _sole_clearance(rt)
    assert nominal == pytest.approx(offset + rt.spawn_clearance_m, abs=1e-4)
    # the worst joint noise lowers a foot by at most the clearance: every foot stays at least
    # height_offset above the ground (before: the lowest 2.3 mm inside it)
    import itertools

    deepest = np.inf
    for signs in itertools.product((-1.0, 0.0, 1.0), repeat=3):
        dq = noise * np.tile(signs, 4)
        rt.spawn(_WorstNoise(dq))
        c = _sole_clearance(rt)
        deepest = min(deepest, c)
    assert deepest >= nominal - rt.spawn_clearance_m - 1e-6
    assert deepest >= offset - 1e-4 and deepest > 0.0, deepest
    # and random spawns, as sim2sim draws them
    rng = np.random.default_rng(3)
    for _ in range(20):
        rt.spawn(rng)
        mujoco.mj_kinematics(rt.m, rt.d)
        assert _sole_clearance(rt) >= deepest - 1e-6
