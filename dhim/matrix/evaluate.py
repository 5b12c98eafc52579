"""The paper's MATRIX protocol (Sec. IV-D) on the emulated testbed: Tables II and III.

- Table II: policies (none / dr / pd / dr_pd, or any given) x treadmill speeds on one scene
  (mare plains), mean survival time of ``trials`` trials of up to 20 s.
- Table III: the scenes (mare plains, uneven ground, hilly, crater) x speeds for one policy.

All trials of both tables run in one batch of worlds (the Table III row of the Table II scene
is the same cells as that policy's Table II row, as in the paper, and is run once). Policies
are callables ``policy(obs: TensorDict) -> actions (B, 12)``; each acts on its own contiguous
block of worlds. ``load_checkpoint_policy`` makes one from a dhim checkpoint (dhim.inference:
the actor alone, no trainer).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path

import torch

from dhim.envs.config import EnvCfg
from dhim.inference import eval_h_cmd, load_actor
from dhim.matrix.config import MatrixCfg
from dhim.matrix.env import REASONS, MatrixEnv, Trials
from dhim.matrix.virtual import SCENE_LABELS, VirtualTerrain

Policy = Callable[..., torch.Tensor]


@dataclasses.dataclass(frozen=True)
class Cell:
    policy: str
    scene: str
    speed: float


def protocol_cells(policies: list[str], mcfg: MatrixCfg, table3_policy: str | None,
                   tables: tuple[str, ...] = ("II", "III")) -> list[Cell]:
    """The cells both tables need, each once, grouped by policy (contiguous world blocks)."""
    pc = mcfg.protocol
    want = []
    if "II" in tables:
        want += [Cell(p, pc.table2_scene, v) for p in policies for v in pc.speeds_mps]
    if "III" in tables and table3_policy is not None:
        want += [Cell(table3_policy, s, v) for s in pc.scenes for v in pc.speeds_mps]
    seen, cells = set(), []
    for p in policies:
        for c in want:
            if c.policy == p and c not in seen:
                seen.add(c)
                cells.append(c)
    return cells


def build_trials(cells: list[Cell], mcfg: MatrixCfg, terrain: VirtualTerrain, h_cmd: float,
                 seed: int | None = None) -> tuple[Trials, list[tuple[Cell, int]]]:
    """``trials`` worlds per cell. Trial k of a cell starts at patch (start_rows[k % R], k % 4)
    of its scene plus a uniform offset, heading +x; the same k gets the same start in every
    cell (paired comparisons across policies and speeds)."""
    pc = mcfg.protocol
    g = torch.Generator().manual_seed(pc.seed if seed is None else seed)
    starts = []
    for k in range(pc.trials):
        off = (torch.rand(2, generator=g) * 2 - 1) * pc.start_xy_noise_m
        yaw = (torch.rand((), generator=g) * 2 - 1) * math.radians(pc.start_yaw_noise_deg)
        starts.append((k, off, float(yaw)))
    speed, h, scene, xy, yaw, meta = [], [], [], [], [], []
    for c in cells:
        for k, off, y in starts:
            r = pc.start_rows[k % len(pc.start_rows)]
            ox, oy = terrain.patch_origin(c.scene, r, k)
            speed.append(c.speed)
            h.append(h_cmd)
            scene.append(terrain.index(c.scene))
            xy.append([ox + float(off[0]), oy + float(off[1])])
            yaw.append(y)
            meta.append((c, k))
    tr = Trials(torch.tensor(speed), torch.tensor(h), torch.tensor(scene, dtype=torch.long), torch.tensor(xy),
                torch.tensor(yaw))
    return tr, meta


@torch.inference_mode()
def run_trials(env: MatrixEnv, policies: list[Policy], blocks: list[slice], max_steps: int | None = None,
               check_every: int = 50, progress: bool = False) -> dict[str, torch.Tensor]:
    """Step every world until its trial is over (or ``max_steps``); returns env.trial_results().
    ``policies[i]`` acts on worlds ``blocks[i]``."""
    steps = env.max_episode_length if max_steps is None else int(max_steps)
    obs = env.get_observations()
    actions = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    t0 = time.time()
    for t in range(steps):
        for pol, sl in zip(policies, blocks):
            actions[sl] = pol(obs[sl]).to(actions.dtype)
        obs, _, _, _ = env.step(actions)
        if (t + 1) % check_every == 0:
            over = bool(env.trial_over.all())  # one host read every check_every steps
            if progress:
                n_over = int(env.trial_over.sum())
                print(f"[matrix] t = {(t + 1) * env.dt:5.1f} s: {n_over}/{env.num_envs} trials over "
                      f"({time.time() - t0:.0f} s)", flush=True)
            if over:
                break
    return env.trial_results()


def zero_action_policy(obs) -> torch.Tensor:
    """Holds the nominal stance (a = 0): a scripted baseline."""
    return torch.zeros(obs.batch_size[0], 12, device=obs.device)


# ------------------------------------------------------------------ checkpoints
def _env_key(e: EnvCfg) -> tuple:
    """What must agree for policies to share one env: observation layout/scales/noise, action
    scale, nominal pose, control (gains, timestep, decimation)."""
    s = e.sim
    return (dataclasses.astuple(e.obs), e.action_scale, tuple(e.default_joint_pos), e.clip_actions,
            s.kp, s.kd, s.timestep_s, s.decimation, s.torque_limit, s.robot_xml, tuple(s.terrain_collision_classes))


def load_checkpoint_policy(path: str, env: MatrixEnv) -> Policy:
    """A deterministic policy callable from a dhim checkpoint, built against ``env``'s
    observations (dhim.inference.load_actor)."""
    actor = load_actor(path, env.get_observations(), env.num_actions, env.device)

    def policy(obs):
        return actor(obs)

    policy.actor = actor  # type: ignore[attr-defined]
    return policy


# ------------------------------------------------------------------ the protocol
def evaluate(policies: dict[str, Policy | str], env_cfg: EnvCfg, mcfg: MatrixCfg, device: str = "cpu",
             table3_policy: str | None = None, tables: tuple[str, ...] = ("II", "III"), max_steps: int | None = None,
             progress: bool = False) -> dict:
    """Run the protocol for ``policies`` (label -> callable, or label -> checkpoint path) on one
    env built from ``env_cfg`` (the policies' training env). Returns per-trial rows and the
    tables (see ``make_tables``)."""
    labels = list(policies)
    if table3_policy is None and "III" in tables:
        table3_policy = "dr_pd" if "dr_pd" in labels else labels[-1]
    if table3_policy is not None and table3_policy not in labels:
        raise ValueError(f"table3 policy {table3_policy!r} is not one of {labels}")
    pc = mcfg.protocol
    scenes = sorted({pc.table2_scene} | (set(pc.scenes) if "III" in tables else set()), key=_scene_order(pc))
    terrain = VirtualTerrain.from_presets(scenes, device=device)
    h_cmd = pc.h_cmd_m if pc.h_cmd_m is not None else eval_h_cmd(env_cfg.commands.h_cmd_range_m)
    cells = protocol_cells(labels, mcfg, table3_policy, tables)
    trials, meta = build_trials(cells, mcfg, terrain, h_cmd)
    t0 = time.time()
    env = MatrixEnv(env_cfg, mcfg, trials, terrain, device=device)
    build_s = time.time() - t0
    fns, blocks = [], []
    for lab in labels:
        idx = [i for i, (c, _) in enumerate(meta) if c.policy == lab]
        if not idx:
            continue
        pol = policies[lab]
        fns.append(load_checkpoint_policy(pol, env) if isinstance(pol, (str, Path)) else pol)
        blocks.append(slice(idx[0], idx[-1] + 1))
    t1 = time.time()
    res = run_trials(env, fns, blocks, max_steps=max_steps, progress=progress)
    run_s = time.time() - t1
    rows = []
    for i, (c, k) in enumerate(meta):
        row = {"policy": c.policy, "scene": c.scene, "speed_mps": c.speed, "trial": k}
        for key, v in res.items():
            row[key] = float(v[i]) if key != "reason" else REASONS[int(v[i])]
        rows.append(row)
    return {"rows": rows, "labels": labels, "table3_policy": table3_policy, "scenes": scenes,
            "speeds": list(pc.speeds_mps), "table2_scene": pc.table2_scene, "tables": tables,
            "h_cmd_m": h_cmd, "num_worlds": env.num_envs, "build_s": build_s, "run_s": run_s,
            "scene_info": env.scene.describe(), "device": env.device}


def _scene_order(pc):
    order = list(pc.scenes) + [pc.table2_scene]
    return lambda s: order.index(s) if s in order else len(order)


def _cell_stats(rows: list[dict]) -> dict:
    s = torch.tensor([r["survival_s"] for r in rows], dtype=torch.float64)
    return {"mean": float(s.mean()), "std": float(s.std(unbiased=False)) if len(rows) > 1 else 0.0,
            "n": len(rows)}


def make_tables(result: dict) -> dict[str, str]:
    """Markdown Tables II / III (mean survival [s], paper layout) and a cable summary."""
    rows, speeds = result["rows"], result["speeds"]
    hdr = " | ".join(f"{v:g} m/s" for v in speeds)
    out = {}

    def cell(pred):
        sel = [r for r in rows if pred(r)]
        return _cell_stats(sel) if sel else None

    if "II" in result["tables"]:
        lines = [f"**Table II (emulated MATRIX, {SCENE_LABELS.get(result['table2_scene'], result['table2_scene'])})** "
                 "— mean survival time [s] (± std over trials)", "", f"| Method | {hdr} |",
                 "|---|" + "---|" * len(speeds)]
        for lab in result["labels"]:
            cs = [cell(lambda r, v=v: r["policy"] == lab and r["scene"] == result["table2_scene"] and r["speed_mps"] == v)
                  for v in speeds]
            if all(c is None for c in cs):
                continue
            lines.append(f"| {lab} | " + " | ".join(_fmt(c) for c in cs) + " |")
        out["table2"] = "\n".join(lines)
    if "III" in result["tables"] and result["table3_policy"] is not None:
        p3 = result["table3_policy"]
        lines = [f"**Table III (emulated MATRIX, policy {p3})** — mean survival time [s] (± std over trials)", "",
                 f"| Terrain | {hdr} |", "|---|" + "---|" * len(speeds)]
        for s in result["scenes"]:
            cs = [cell(lambda r, v=v, s=s: r["policy"] == p3 and r["scene"] == s and r["speed_mps"] == v) for v in speeds]
            if all(c is None for c in cs):
                continue
            lines.append(f"| {SCENE_LABELS.get(s, s)} | " + " | ".join(_fmt(c) for c in cs) + " |")
        out["table3"] = "\n".join(lines)
    # cable and failure summary per policy
    lines = ["**Cable pull on the harness (kg-equivalent, f / g) and trial outcomes**", "",
             "| Policy | lift mean | lift min | lift max | max - min | slack % | jumps | falls (contact/tilt/off deck/nonfinite) |",
             "|---|---|---|---|---|---|---|---|"]
    for lab in result["labels"]:
        sel = [r for r in rows if r["policy"] == lab and r["cable_samples"] > 0]
        if not sel:
            continue
        w = torch.tensor([r["cable_samples"] for r in sel], dtype=torch.float64)
        mean = float((torch.tensor([r["lift_mean_kg"] for r in sel], dtype=torch.float64) * w).sum() / w.sum())
        lo = min(r["lift_min_kg"] for r in sel)
        hi = max(r["lift_max_kg"] for r in sel)
        spread = sum(r["lift_max_kg"] - r["lift_min_kg"] for r in sel) / len(sel)
        slack = float((torch.tensor([r["slack_fraction"] for r in sel], dtype=torch.float64) * w).sum() / w.sum())
        jumps = sum(r["jumps"] for r in sel) / len(sel)
        reasons = [sum(1 for r in rows if r["policy"] == lab and r["reason"] == x)
                   for x in ("contact", "tilt", "off_deck", "nonfinite")]
        lines.append(f"| {lab} | {mean:.2f} | {lo:.2f} | {hi:.2f} | {spread:.2f} (per-trial mean) | {100 * slack:.1f} | "
                     f"{jumps:.1f} | {'/'.join(map(str, reasons))} |")
    out["cable"] = "\n".join(lines)
    return out


def _fmt(c) -> str:
    if c is None:
        return "–"
    return f"{c['mean']:.1f} ± {c['std']:.1f}"


def write_outputs(result: dict, out_dir: str | None) -> str:
    """Print-ready Markdown; with ``out_dir``: table2.md/.csv, table3.md/.csv, trials.csv, cable.md."""
    t = make_tables(result)
    md = "\n\n".join(t[k] for k in ("table2", "table3", "cable") if k in t)
    md += (f"\n\n{result['scene_info']}\n{result['num_worlds']} worlds on {result['device']}, h_cmd "
           f"{result['h_cmd_m']:.3f} m; build {result['build_s']:.0f} s, run {result['run_s']:.0f} s")
    if out_dir:
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        (d / "matrix_tables.md").write_text(md + "\n")
        rows = result["rows"]
        with open(d / "matrix_trials.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        for name, key, rowkey, sel in (
            ("table2", "II", "policy", lambda r: r["scene"] == result["table2_scene"]),
            ("table3", "III", "scene", lambda r: r["policy"] == result["table3_policy"]),
        ):
            if key not in result["tables"] or (key == "III" and result["table3_policy"] is None):
                continue
            (d / f"{name}.md").write_text(t["table2" if key == "II" else "table3"] + "\n")
            groups = result["labels"] if key == "II" else result["scenes"]
            with open(d / f"{name}.csv", "w", newline="") as f:
                w = csv.writer(f)
                w.writerow([rowkey] + [f"{v:g}_mean_s" for v in result["speeds"]] + [f"{v:g}_std_s" for v in result["speeds"]]
                           + ["trials_per_cell"])
                for gname in groups:
                    cs = []
                    for v in result["speeds"]:
                        s = [r for r in result["rows"] if sel(r) and r[rowkey] == gname and r["speed_mps"] == v]
                        cs.append(_cell_stats(s) if s else None)
                    if all(c is None for c in cs):
                        continue
                    w.writerow([gname] + [f"{c['mean']:.3f}" if c else "" for c in cs]
                               + [f"{c['std']:.3f}" if c else "" for c in cs] + [max((c["n"] for c in cs if c), default=0)])
    return md
