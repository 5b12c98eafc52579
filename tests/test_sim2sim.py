"""Deployment and sim-to-sim (issue #16): scripts/export.py writes policy.onnx + policy.json;
the C-MuJoCo runtime rebuilds the policy's inputs from MjData and the JSON alone.

Checked against the training env itself (MuJoCo-Warp, CPU), with a real 1-iteration checkpoint:
observations, histories (across episode starts) and estimator targets agree to float precision
for the same physical states; the ONNX file computes the torch actor's actions and estimates;
an open-loop action replay stays together in both engines; the episode bookkeeping counts
jumps and landings as the env does; the script prints the metrics and writes a video.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_scripts import TINY, run, strict_json  # noqa: E402

from dhim.sim.model import JOINT_NAMES  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> SimpleNamespace:
    """A 1-iteration checkpoint, exported with the user's command."""
    d = tmp_path_factory.mktemp("s2s")
    run("scripts/train.py", "task=lunar_pronk", *TINY, "max_iterations=1", f"hydra.run.dir={d / 'run'}")
    r = run("scripts/export.py", "--checkpoint", str(d / "run"), "--out", str(d / "out" / "policy.onnx"))
    assert "[export] wrote" in r.stdout
    return SimpleNamespace(dir=d, run=d / "run", onnx=d / "out" / "policy.onnx", json=d / "out" / "policy.json")


@pytest.fixture(scope="module")
def warp_env(exported):
    """The checkpoint's policy and env (MuJoCo-Warp), noise off, 0.3 s episodes (resets inside
    the comparison window), on a heightfield preset."""
    import dataclasses

    from dhim.inference import load_policy

    def edit(cfg):
        r = dataclasses.replace
        return r(cfg, episode_length_s=0.3, obs=r(cfg.obs, noise=r(cfg.obs.noise, enabled=False)))

    return load_policy(str(exported.run), device="cpu", num_envs=2, terrain="mare_plains", env_cfg_edit=edit,
                       sim2real="none")


# --- export -----------------------------------------------------------------------------------
def test_export_writes_one_onnx_and_a_json_that_describes_the_training_env(exported):
    from dhim.deploy.spec import load_spec

    assert sorted(p.name for p in exported.onnx.parent.iterdir()) == ["policy.json", "policy.onnx"]
    s = load_spec(exported.json)
    ck = torch.load(sorted(exported.run.glob("model_*.pt"))[-1], weights_only=False)
    task = ck["config"]["task"]
    assert s["robot"]["joint_names"] == list(JOINT_NAMES)
    assert s["control"]["default_joint_pos"] == task["default_joint_pos"]
    c = s["control"]
    assert (c["action_scale"], c["clip_actions"], c["kp"], c["kd"], c["torque_limit_nm"]) == (
        task["action_scale"], task["clip_actions"], task["sim"]["kp"], task["sim"]["kd"], task["sim"]["torque_limit"])
    assert (c["physics_dt_s"], c["decimation"]) == (0.005, 4) and c["policy_dt_s"] == pytest.approx(0.02)
    assert s["history"]["short"] == {"len": 6, "stride": 1} and s["history"]["long"] == {"len": 15, "stride": 3}
    assert s["physics"]["gravity"] == [0.0, 0.0, -1.62]
    assert s["observation"]["noise"]["at_deploy"] is False
    assert s["observation"]["noise"]["trained_with"]["enabled"] is True
    assert [x["name"] for x in s["observation"]["layout"]] == ["command", "ang_vel", "gravity", "joint_pos",
                                                                "joint_vel", "last_action"]
    assert s["commands"]["h_cmd_range_m"] == task["commands"]["h_cmd_range_m"]
    assert [i["name"] for i in s["onnx"]["inputs"]] == ["obs", "short_hist", "long_hist"]
    assert s["estimates"] == ["v_x", "v_y", "v_z", "h"]
    assert s["terrain"]["kind"] == "plane"  # the checkpoint's own training terrain
    assert "trunk_left" in s["robot"]["termination_geoms"] and "FR_thigh_0" in s["robot"]["termination_geoms"]
    assert not any("calf" in g for g in s["robot"]["termination_geoms"])


def test_export_writes_into_the_run_dir_by_default_and_quietly(exported, tmp_path):
    """Without --out the files go into the checkpoint's run dir, not the folder it was run from
    (the repo root in the Quick start, where they were not git-ignored); torch's exporter's four
    "torchvision is not installed" warnings are not shown."""
    import shutil

    run_dir, cwd = tmp_path / "run", tmp_path / "cwd"
    shutil.copytree(exported.run, run_dir)
    cwd.mkdir()
    r = run(str(Path(__file__).resolve().parents[1] / "scripts/export.py"), "--checkpoint", str(run_dir / "model_1.pt"),
            cwd=cwd)
    assert (run_dir / "policy.onnx").is_file() and (run_dir / "policy.json").is_file()
    assert not list(cwd.iterdir())
    assert "torchvision" not in r.stdout + r.stderr, r.stderr[-2000:]


def test_export_refuses_missing_and_foreign_checkpoints(tmp_path):
    r = run("scripts/export.py", "--checkpoint", str(tmp_path / "nope"), check=False, timeout=120)
    assert r.returncode != 0 and "checkpoint not found" in r.stderr
    bad = tmp_path / "model_3.pt"
    torch.save({"foo": 1}, bad)
    r = run("scripts/export.py", "--checkpoint", str(bad), "--out", str(tmp_path / "p.onnx"), check=False, timeout=120)
    assert r.returncode != 0 and "not a dhim checkpoint" in r.stderr
    assert not (tmp_path / "p.onnx").exists()
    (tmp_path / "empty_run").mkdir()
    r = run("scripts/export.py", "--checkpoint", str(tmp_path / "empty_run"), check=False, timeout=120)
    assert r.returncode != 0 and "no model_*.pt" in r.stderr


def test_json_roundtrip_refuses_foreign_or_inconsistent_files(exported, tmp_path):
    from dhim.deploy.spec import PolicySpecError, load_spec

    s = json.loads(exported.json.read_text())
    for edit, needle in [(lambda s: s.update(format="other"), "not a dhim policy"),
                         (lambda s: s.update(version=99), "version 99"),
                         (lambda s: s["observation"]["layout"][2].update(start=7), "does not tile"),
                         (lambda s: s["control"].update(decimation=3), "decimation")]:
        t = json.loads(json.dumps(s))
        edit(t)
        p = tmp_path / "p.json"
        p.write_text(json.dumps(t))
        with pytest.raises(PolicySpecError, match=needle):
            load_spec(p)


# --- observations: C-MuJoCo runtime vs the warp env -----------------------------------------
def test_observations_histories_and_targets_match_the_warp_env(exported, warp_env):
    """Same physical state in both: each step the warp env's qpos/qvel is copied into MjData;
    the runtime (JSON only) must produce the env's o_t, H_s, H_l and estimator targets,
    through two episode starts (0.3 s episodes), where the histories refill."""
    from dhim.deploy.mujoco_runtime import MujocoRuntime, build_mj_model
    from dhim.deploy.spec import load_spec

    spec = load_spec(exported.json)
    env = warp_env.env
    assert np.allclose(spec["observation"]["scale"], env.obs_scale_vec.numpy())
    mjm, tmap = build_mj_model(spec, "mare_plains")
    rts = [MujocoRuntime(spec, mjm, terrain_map=tmap) for _ in range(env.num_envs)]
    g = torch.Generator().manual_seed(0)

    def check(obs, step):
        for i, rt in enumerate(rts):
            rt.set_state(env.sim.qpos[i].double().numpy(), env.sim.qvel[i].double().numpy())
            inp = rt.inputs()
            for key in ("obs", "short_hist", "long_hist"):
                want = obs["policy" if key == "obs" else key][i].numpy()
                np.testing.assert_allclose(inp[key], want, rtol=1e-5, atol=2e-5, err_msg=f"{key}, world {i}, step {step}")
            np.testing.assert_allclose(rt.truth(), obs["est_target"][i].numpy(), rtol=0, atol=2e-5,
                                       err_msg=f"estimator targets, world {i}, step {step}")

    resets, moving = 0, 0.0
    with torch.inference_mode():
        obs, _ = env.reset()
        for i, rt in enumerate(rts):
            rt.set_state(env.sim.qpos[i].double().numpy(), env.sim.qvel[i].double().numpy())
            rt.start_episode(float(env.vx_cmd[i]), float(env.h_cmd[i]))
        check(obs, 0)
        for t in range(1, 36):
            a = warp_env.act(obs) + torch.randn(env.num_envs, 12, generator=g)
            obs, _, dones, _ = env.step(a)
            for i, rt in enumerate(rts):
                rt.apply_action(a[i].numpy())
                rt.set_state(env.sim.qpos[i].double().numpy(), env.sim.qvel[i].double().numpy())
                if dones[i]:
                    rt.start_episode(float(env.vx_cmd[i]), float(env.h_cmd[i]))
                    long = rt.inputs()["long_hist"].reshape(15, 45)
                    assert (long == long[-1]).all()  # only the new episode's first frame
                    resets += 1
                else:
                    rt.observe()
            check(obs, t)
            moving = max(moving, float(obs["long_hist"][:, :45].sub(obs["policy"]).abs().max()))
    assert resets >= 2 * env.num_envs  # episodes of 15 steps: at least two starts per world
    assert moving > 0.1  # the histories held distinct frames: the comparison was not of constants


def test_onnx_equals_the_torch_actor_on_env_observations(exported, warp_env):
    """The exported file (as the runtime runs it) gives the torch actor's actions and estimates."""
    from dhim.deploy.mujoco_runtime import MujocoRuntime, build_mj_model
    from dhim.deploy.spec import load_spec

    spec = load_spec(exported.json)
    mjm, tmap = build_mj_model(spec, "mare_plains")
    rt = MujocoRuntime(spec, mjm, exported.onnx, tmap)
    env = warp_env.env
    g = torch.Generator().manual_seed(1)
    with torch.inference_mode():
        obs, _ = env.reset()
        for _ in range(5):
            obs, *_ = env.step(torch.randn(env.num_envs, 12, generator=g))
        actions = warp_env.act(obs)
        estimates = warp_env.estimates()
    for i in range(env.num_envs):
        a, e = rt.act({k: obs["policy" if k == "obs" else k][i].numpy() for k in rt.input_names})
        np.testing.assert_allclose(a, actions[i].numpy(), atol=1e-5, rtol=0)
        np.testing.assert_allclose(e, estimates[i].numpy(), atol=1e-5, rtol=0)


# --- bookkeeping: the same jump / landing counts as the env --------------------------------
def test_bookkeeping_counts_jumps_and_landings_like_the_env():
    from dhim.deploy.mujoco_runtime import Bookkeeping, Sim2SimResult
    from dhim.envs.jumps import LANDING_FAILS, JumpState
    from dhim.envs.lunar_pronk import LunarPronkEnv

    rng = np.random.default_rng(0)
    h_thr, h_cmd = 0.36, 0.575
    # stance, jumps (apex above h_thr) and low hops (airborne >= 5 steps, CoM below h_thr), with
    # contact flicker: only jump flights may end in a counted landing
    h, contact = [], []
    for k in range(24):
        n_stand, n_air = rng.integers(3, 12), rng.integers(6, 50)
        apex = rng.uniform(0.45, 0.7) if k % 3 else rng.uniform(0.30, 0.35)
        h += [0.28] * n_stand + list(0.28 + (apex - 0.28) * np.sin(np.linspace(0, np.pi, n_air)))
        contact += [True] * n_stand + [False] * n_air
    h = np.array(h) + rng.normal(0, 0.005, len(h))
    contact = np.array(contact) | (rng.random(len(h)) < 0.03)
    T = len(h)
    roll, pitch = rng.normal(0, 0.2, T), rng.normal(0, 0.2, T)
    ns = SimpleNamespace(
        h_thr_m=h_thr, cfg=SimpleNamespace(reward=SimpleNamespace(h_thr_m=h_thr),
                            landing=SimpleNamespace(min_air_steps=5, roll_pitch_tol_rad=0.25)),
        jump_state=JumpState(torch.zeros(1, dtype=torch.long), torch.zeros(1), torch.zeros(1, dtype=torch.bool),
                             torch.zeros(1, dtype=torch.bool)),
        jump_count=torch.zeros(1), apex_err_sum=torch.zeros(1), h_cmd=torch.full((1,), h_cmd),
        landing_successes=torch.zeros(1), touchdown_roll=torch.zeros(1),
        touchdown_pitch=torch.zeros(1), **{k: torch.zeros(1) for k in LANDING_FAILS})
    book = Bookkeeping(h_thr, 5, 0.25)
    for k in range(T):
        ns.com_height = torch.tensor([h[k]], dtype=torch.float32)
        ns.foot_contact = torch.tensor([[bool(contact[k])] * 4])
        ns.roll, ns.pitch = torch.tensor([roll[k]], dtype=torch.float32), torch.tensor([pitch[k]], dtype=torch.float32)
        LunarPronkEnv._update_jumps(ns)  # the env's own bookkeeping, on these tensors
        book.step(float(ns.com_height), h_cmd, bool(contact[k]), float(ns.roll), float(ns.pitch))
    assert book.jumps == int(ns.jump_count) and book.jumps >= 10
    assert book.landing_successes == int(ns.landing_successes)
    assert book.fails == {k: int(getattr(ns, k)) for k in LANDING_FAILS} and sum(book.fails.values()) > 0
    assert book.apex_err_sum == pytest.approx(float(ns.apex_err_sum), abs=1e-4)
    # the summary's "landings" (play.py's key) is the jump count: every jump ends in its landing
    res = Sim2SimResult(episodes=[{"survival_s": 1.0, "episode_s": 1.0, "time_out": True, "jumps": book.jumps,
                                   "apex_err_sum": book.apex_err_sum, "landing_successes": book.landing_successes,
                                   **book.fails}])
    s = res.summary()
    assert s["landings"] == s["jumps"] == book.jumps
    assert s["Landing SR (%)"] == pytest.approx(100.0 * book.landing_successes / book.jumps)
    assert s["Landed nose up (%)"] == pytest.approx(100.0 * book.fails["landings_nose_up"] / book.jumps)


# --- physics: open-loop replay in both engines ----------------------------------------------
def test_open_loop_replay_stays_together_in_both_engines(exported):
    """A jump's first 0.5 s (stand, crouch, push-off) from the same state: on the plane the
    engines agree to float precision (so the runtime applies actions exactly as training does:
    joint order, scale, PD law, decimation); on a heightfield within the loose 5 cm bound."""
    from dhim.deploy.compare import compare_open_loop
    from dhim.deploy.spec import load_spec

    spec = load_spec(exported.json)
    plane = compare_open_loop(spec, 0.5, "jump", "plane", windows=(0.5,))["windows"]["0.5s"]
    assert plane["base_z_m"] < 1e-4 and plane["joint_rad"] < 1e-3 and plane["attitude_deg"] < 0.05, plane
    rough = compare_open_loop(spec, 0.5, "jump", "mare_plains", windows=(0.5,))
    assert rough["finite"] and rough["windows"]["0.5s"]["base_z_m"] < 0.05, rough["windows"]


# --- the script --------------------------------------------------------------------------------
def test_sim2sim_script_prints_play_metrics_and_writes_a_video(exported, tmp_path):
    mp4, out = tmp_path / "run.mp4", tmp_path / "m.json"
    r = run("scripts/sim2sim.py", "--policy", str(exported.onnx), "--terrain", "plane", "--seconds", "1",
            "--episodes", "2", "--video", str(mp4), "--fps", "5", "--width", "160", "--height", "120",
            "--out", str(out), timeout=300)
    line = next(x for x in r.stdout.splitlines() if x.startswith("[sim2sim] metrics: "))
    m = strict_json(line.removeprefix("[sim2sim] metrics: "))  # NaN would be an error: null
    for k in ("v_z MSE", "v_x MSE", "v_y MSE", "h MSE", "jumps", "landings", "Landing SR (%)", "Height Err. (m)",
              "falls", "episodes finished", "Survival (s)"):
        assert k in m, k
    assert m["steps"] <= 100 and m["episodes finished"] == 2 and 0 < m["Survival (s)"] <= 1.0
    assert 0 < m["h MSE"] < 1.0  # scored against the true CoM height: finite, not zero
    assert strict_json(out.read_text()) == m  # --out: the same, as JSON a strict reader takes
    if "video skipped" in r.stdout:
        pytest.skip("no offscreen GL on this machine: video not checked (metrics were)")
    assert mp4.is_file() and mp4.stat().st_size > 1000
