"""``policy.json``: everything a runtime needs to rebuild the policy's inputs and apply its
outputs, written beside the exported ``policy.onnx`` (``scripts/export.py``).

The file is the contract between training and any runtime (``dhim.deploy.mujoco_runtime``
here, a robot's controller elsewhere): joint order, nominal pose, action scale and clip, PD
gains and torque limit, the layout of o_t with its scales and clip, the noise it was trained
with (off at deploy), the history windows, control and physics rates, gravity, commands, the
task's episode rules (terminations, landing tolerance, spawn) for the metrics, the physics
settings and the training terrain (so the same MjModel can be rebuilt), and the names of the
ONNX inputs and outputs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

FORMAT = "dhim-policy"
VERSION = 1

#: what each component of o_t is, in words (the runtime implements exactly these names)
COMPONENTS = {
    "command": ("v_x_cmd [m/s], v_y_cmd [m/s] (always 0), h_cmd [m] (commanded apex CoM height)",
                ["v_x_cmd", "v_y_cmd", "h_cmd"]),
    "ang_vel": ("base angular velocity in the base frame [rad/s] (free joint qvel[3:6])",
                ["wx", "wy", "wz"]),
    "gravity": ("projected gravity: R(q_base)^T (0, 0, -1), unitless", ["gx", "gy", "gz"]),
    "joint_pos": ("q - q_bar [rad], joints in robot.joint_names order", None),
    "joint_vel": ("q_dot [rad/s], joints in robot.joint_names order", None),
    "last_action": ("the policy's previous action after clipping (0 at an episode's first step)", None),
}
ESTIMATE_NAMES = ["v_x", "v_y", "v_z", "h"]  #: dhim.eval.metrics.ESTIMATES


class PolicySpecError(ValueError):
    """A policy.json that is not ours, is of another version, or contradicts itself."""


def build_spec(env_cfg, onnx_file: str, input_names: list[str], output_names: list[str],
               estimator: dict | None = None, source: dict | None = None) -> dict[str, Any]:
    """The policy.json content for a policy trained on the env config ``env_cfg``
    (dhim.config.build_env_cfg of its checkpoint) with the estimator config ``estimator``
    (None: plain PPO); ``source`` (checkpoint, iteration, ...) is recorded as is."""
    import mujoco

    from dhim.envs.history import history_windows
    from dhim.envs.obs_layout import OBS_DIM, OBS_SLICES, obs_scale
    from dhim.sim.model import FOOT_GEOMS, JOINT_NAMES, build_model, joint_noise_foot_drop
    from dhim.utils.config import to_dict

    oc, sc = env_cfg.obs, env_cfg.sim
    est = estimator or {}
    variant = str(est.get("variant", "none"))
    if variant != "none" and (int(est["short_len"]) != oc.short_len or int(est["long_len"]) != oc.long_len):
        raise PolicySpecError(f"estimator windows ({est['short_len']}, {est['long_len']}) differ from "
                              f"the env's histories ({oc.short_len}, {oc.long_len})")
    # the geoms whose terrain contact ends an episode, by name (as dhim.sim.Simulator finds them)
    spec = mujoco.MjSpec.from_file(str(_robot_xml(sc.robot_xml)))
    by_class: dict[str, list[str]] = {}
    for g in spec.geoms:
        if g.name and g.classname is not None:
            by_class.setdefault(g.classname.name, []).append(g.name)
    mjm = build_model(sc)  # which of them collide with the terrain under these settings
    colliding = {mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(mjm.ngeom)
                 if mjm.geom_contype[i] or mjm.geom_conaffinity[i]}
    term_geoms = [n for c in env_cfg.termination.contact_classes for n in by_class.get(c, []) if n in colliding]
    # the env's spawn clearance: how far the spawn's joint noise can lower a foot below the stance
    stance = mjm.key_qpos[mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, "stance")].copy()
    stance[7:19] = env_cfg.default_joint_pos
    feet_ids = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_GEOM, n) for n in FOOT_GEOMS]
    noise_drop_m = joint_noise_foot_drop(mjm, stance, feet_ids, env_cfg.spawn.joint_noise_rad)

    layout = []
    for name, (a, b) in OBS_SLICES.items():
        text, comps = COMPONENTS[name]
        if comps is None:
            comps = [f"{j.removesuffix('_joint')}" for j in JOINT_NAMES]
        layout.append({"name": name, "start": a, "end": b, "components": comps, "meaning": text})
    nz = env_cfg.obs.noise
    inputs = {"obs": OBS_DIM, "short_hist": oc.short_len * OBS_DIM, "long_hist": oc.long_len * OBS_DIM}
    onnx = {
        "file": onnx_file,
        "inputs": [{"name": n, "shape": ["batch", inputs[n]]} for n in input_names],
        "outputs": [{"name": n, "shape": ["batch", 12 if n == "actions" else len(ESTIMATE_NAMES)]}
                    | ({"components": ESTIMATE_NAMES,
                        "meaning": "v_x, v_y, v_z: base linear velocity in the base frame [m/s]; "
                                   "h: CoM height above the terrain under it [m]"} if n == "estimates" else {})
                    for n in output_names],
    }
    return {
        "format": FORMAT,
        "version": VERSION,
        "source": dict(source or {}, estimator_variant=variant, reward_gated=bool(env_cfg.reward.gated),
                       sim2real=env_cfg.sim2real.name),
        "onnx": onnx,
        "estimates": ESTIMATE_NAMES if "estimates" in output_names else [],
        "robot": {
            "mjcf": sc.robot_xml,
            "base_body": "trunk",
            "joint_names": list(JOINT_NAMES),
            "foot_geoms": list(FOOT_GEOMS),
            "termination_geoms": term_geoms,
            "stance_keyframe": "stance",
        },
        "control": {
            "policy_dt_s": sc.timestep_s * sc.decimation,
            "physics_dt_s": sc.timestep_s,
            "decimation": sc.decimation,
            "default_joint_pos": [float(x) for x in env_cfg.default_joint_pos],
            "action_scale": env_cfg.action_scale,
            "clip_actions": env_cfg.clip_actions,
            "kp": sc.kp,
            "kd": sc.kd,
            "torque_limit_nm": sc.torque_limit,
            "law": "a = clip(action, -clip_actions, clip_actions); q* = default_joint_pos + action_scale * a, held "
                   "for one policy step; at every physics step tau = clip(kp (q* - q) - kd q_dot, +-torque_limit_nm)",
        },
        "observation": {
            "dim": OBS_DIM,
            "layout": layout,
            "scale": obs_scale(oc),
            "clip": oc.clip,
            "formula": "o_t = clip(raw * scale (+ noise, training only), -clip, clip)",
            "noise": {"at_deploy": False, "trained_with": to_dict(nz),
                      "meaning": "training: + U(-1, 1) * value * level * scale per component"},
        },
        "history": {
            "frame": "o_t as fed to 'obs' (scaled and clipped)",
            **{name: {"len": n, "stride": s} for name, (n, s) in history_windows(oc).items()},
            "order": "oldest frame first, frames concatenated: [o_{t-(len-1)*stride}, ..., o_t]",
            "on_reset": "at an episode's first step every slot holds that step's o_t (no frame of the previous episode)",
        },
        "physics": dict(to_dict(sc), gravity=[0.0, 0.0, -float(sc.gravity_mps2)]),
        "commands": dict(to_dict(env_cfg.commands), vy_cmd_mps=0.0),
        "episode": {
            "episode_length_s": env_cfg.episode_length_s,
            "termination": to_dict(env_cfg.termination),
            "landing": to_dict(env_cfg.landing),
            "h_thr_m": env_cfg.task_heights()[1],
            "spawn": to_dict(env_cfg.spawn),
            # added to the spawn height (as the env does) so that no foot starts inside the ground
            "spawn_joint_noise_clearance_m": noise_drop_m,
        },
        "terrain": to_dict(env_cfg.terrain),
    }


def _robot_xml(path: str) -> Path:
    from dhim.sim.model import resolve_path

    return resolve_path(path)


def write_spec(spec: dict, path: str | Path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(spec, indent=2) + "\n")
    return path


def load_spec(path: str | Path) -> dict[str, Any]:
    """Read and check a policy.json: ours, this version, and consistent in itself."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"policy JSON not found: {path}")
    try:
        spec = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise PolicySpecError(f"{path} is not JSON: {e}") from e
    if not isinstance(spec, dict) or spec.get("format") != FORMAT:
        raise PolicySpecError(f"{path} is not a dhim policy description (no \"format\": \"{FORMAT}\")")
    if spec.get("version") != VERSION:
        raise PolicySpecError(f"{path}: version {spec.get('version')} (this dhim reads version {VERSION})")
    check_spec(spec, str(path))
    return spec


def check_spec(spec: dict, where: str = "policy.json") -> None:
    """Self-consistency: the layout tiles o_t, sizes agree, the rates multiply out."""
    o, c, h = spec["observation"], spec["control"], spec["history"]
    n = len(spec["robot"]["joint_names"])
    if len(c["default_joint_pos"]) != n:
        raise PolicySpecError(f"{where}: {len(c['default_joint_pos'])} nominal joint positions for {n} joints")
    pos = 0
    for item in o["layout"]:
        if item["name"] not in COMPONENTS:
            raise PolicySpecError(f"{where}: unknown observation component {item['name']!r}")
        if item["start"] != pos or item["end"] - item["start"] != len(item["components"]):
            raise PolicySpecError(f"{where}: observation layout does not tile o_t at {item['name']!r}")
        pos = item["end"]
    if pos != o["dim"] or len(o["scale"]) != o["dim"]:
        raise PolicySpecError(f"{where}: layout covers {pos} of {o['dim']} entries, {len(o['scale'])} scales")
    if not math.isclose(c["policy_dt_s"], c["physics_dt_s"] * c["decimation"], rel_tol=1e-9):
        raise PolicySpecError(f"{where}: policy_dt_s != physics_dt_s * decimation")
    for k in ("short", "long"):
        if h[k]["len"] < 1 or h[k]["stride"] < 1:
            raise PolicySpecError(f"{where}: history.{k} needs len and stride >= 1")


def default_export_path(checkpoint: str | Path) -> Path:
    """Where ``dhim-export`` writes without ``--out``: ``policy.onnx`` in the run dir (the
    checkpoint's dir, or the folder of a checkpoint file), not the current folder."""
    p = Path(checkpoint)
    return (p if p.is_dir() else p.parent) / "policy.onnx"


def export_policy(checkpoint: str, out: str | Path | None = None) -> tuple[Path, Path]:
    """Checkpoint (a run dir or a model_*.pt) -> ``out`` (one self-contained ONNX file: actor,
    normalizer and estimators; default: ``default_export_path``) and ``out`` with suffix .json
    beside it. Returns both paths."""
    import contextlib
    import io

    import onnxruntime as ort

    from dhim.algo.export import export_onnx
    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.inference import load_policy

    ckpt_path = find_checkpoint(checkpoint)
    ck = load_checkpoint(ckpt_path)  # clear errors for a missing or foreign file, before any simulator
    out = default_export_path(checkpoint) if out is None else Path(out)
    if out.suffix != ".onnx":
        raise ValueError(f"--out must end in .onnx, got {out}")
    # the actor is loaded the way play/evaluate load it (same shape checks); the terrain does not
    # change the networks, so a plane keeps this cheap
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the networks
        pol = load_policy(ckpt_path, device="cpu", num_envs=1, terrain="plane")
    export_onnx(pol.actor, out)
    sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    inputs = [i.name for i in sess.get_inputs()]
    outputs = [o.name for o in sess.get_outputs()]
    from omegaconf import OmegaConf

    from dhim.config import build_env_cfg

    env_cfg = build_env_cfg(OmegaConf.create(ck["config"]), num_envs=1)  # the training env, its own terrain
    spec = build_spec(env_cfg, out.name, inputs, outputs, estimator=ck["config"].get("estimator"),
                      source={"checkpoint": str(ckpt_path), "iteration": int(ck["iter"])})
    check_spec(spec, str(out.with_suffix(".json")))
    return out, write_spec(spec, out.with_suffix(".json"))


def default_spec() -> dict[str, Any]:
    """The description of a dual-estimator policy on the default task config, without a
    checkpoint: what the open-loop comparison uses for its physics and control law when no
    policy.json is given."""
    from dhim.config import build_env_cfg, compose

    env_cfg = build_env_cfg(compose(["device=cpu"]), num_envs=1)
    est = {"variant": "dual", "short_len": env_cfg.obs.short_len, "long_len": env_cfg.obs.long_len}
    return build_spec(env_cfg, "policy.onnx", ["obs", "short_hist", "long_hist"], ["actions", "estimates"], est,
                      {"checkpoint": None, "note": "default task config, no checkpoint"})
