"""dhim.inference: a checkpoint's actor without a trainer. The loader's actions and estimates equal
those of the actor a training runner restores from the same checkpoint (both shipped
checkpoints), nothing of training is built or imported on the way (evaluation and MATRIX stand
beside dhim.train, not on it), and the one ``eval_h_cmd`` rule."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = [ROOT / "checkpoints" / "lunar_pronk_dual.pt", ROOT / "tests" / "data" / "smoke_checkpoint_a4aded8.pt"]


@pytest.mark.parametrize("path", CHECKPOINTS, ids=lambda p: p.name)
def test_the_loaders_actions_equal_the_training_runners_on_the_same_observations(path):
    from tensordict import TensorDict

    from dhim.inference import load_actor, load_policy
    from dhim.train import make_runner

    pol = load_policy(str(path), device="cpu", num_envs=3, terrain="plane")
    env = pol.env
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the networks
        runner = make_runner(pol.config, env, log_dir=None, device="cpu")
    runner.load(str(path), load_cfg={"actor": True, "critic": True, "iteration": True}, map_location="cpu")
    runner.alg.eval_mode()
    ref = runner.alg.get_policy()
    assert runner.current_learning_iteration == pol.iteration
    obs = env.get_observations()
    g = torch.Generator().manual_seed(7)
    noisy = TensorDict({k: v + torch.randn(v.shape, generator=g) for k, v in obs.items()}, batch_size=obs.batch_size)
    standalone = load_actor(str(path), obs, env.num_actions, "cpu")  # the loader by path, against the same env
    with torch.inference_mode():
        for o in (obs, noisy):
            want = ref(o)
            want_est = getattr(ref, "last_estimates", None)
            for actor in (pol.actor, standalone):
                got = actor(o)
                torch.testing.assert_close(got, want, rtol=0, atol=0)
                if want_est is not None:
                    torch.testing.assert_close(actor.last_estimates, want_est, rtol=0, atol=0)
            assert want.shape == (3, 12) and torch.isfinite(want).all()
    assert not torch.equal(ref(obs), ref(noisy))  # the inputs matter: the comparison can fail
    assert not standalone.training and pol.variant == str(pol.config.estimator.variant)


def test_a_checkpoint_whose_weights_do_not_fit_its_config_is_refused_by_name(tmp_path):
    from dhim.checkpoint import load_checkpoint
    from dhim.inference import load_actor, load_policy

    src = CHECKPOINTS[1]
    pol = load_policy(str(src), device="cpu", num_envs=1, terrain="plane")
    ck = load_checkpoint(str(src))
    ck["actor_state_dict"] = {k: v for k, v in ck["actor_state_dict"].items() if not k.startswith("mlp.0.")}
    with pytest.raises(ValueError, match="bad.pt: weights do not fit"):
        load_actor(ck, pol.env.get_observations(), 12, source="bad.pt")
    ck = load_checkpoint(str(src))
    ck["estimator_cfg"] = {**ck["estimator_cfg"], "variant": "long_only"}
    with pytest.raises(ValueError, match="its estimator is 'long_only'"):
        load_actor(ck, pol.env.get_observations(), 12)


def test_load_policy_takes_overrides_and_can_keep_the_training_spawn():
    from dhim.checkpoint import load_checkpoint
    from dhim.inference import load_policy

    trained = load_checkpoint(str(CHECKPOINTS[1]))["config"]["task"]["spawn"]["air_fraction"]
    pol = load_policy(str(CHECKPOINTS[1]), device="cpu", num_envs=2, terrain="plane",
                      overrides=["task.sim.iterations=20"], as_trained=True)
    assert pol.env.cfg.sim.iterations == 20 and pol.env.cfg.spawn.air_fraction == trained
    evaluation = load_policy(str(CHECKPOINTS[1]), device="cpu", num_envs=2, terrain="plane")
    assert evaluation.env.cfg.spawn.air_fraction == 0.0  # evaluation starts on the ground


def test_eval_h_cmd_is_the_middle_of_the_training_range():
    from dhim.inference import eval_h_cmd

    assert eval_h_cmd([0.5, 0.65]) == pytest.approx(0.575)
    assert eval_h_cmd((0.4, 0.4)) == 0.4


#: every module of dhim.eval and dhim.matrix, a checkpoint loaded and run through the loader and
#: through MATRIX's adapter; then what is imported
_PROBE = r"""
import importlib, json, pkgutil, sys
import dhim.inference
import dhim.deploy.mujoco_runtime
torch_free = "torch" not in sys.modules
import dhim.eval, dhim.matrix
mods = []
for pkg in (dhim.eval, dhim.matrix):
    for m in pkgutil.iter_modules(pkg.__path__):
        mods.append(importlib.import_module(f"{pkg.__name__}.{m.name}").__name__)
from dhim.inference import load_policy
from dhim.matrix.evaluate import load_checkpoint_policy
pol = load_policy(sys.argv[1], device="cpu", num_envs=1, terrain="plane")
a = pol.act(pol.env.get_observations())
b = load_checkpoint_policy(sys.argv[1], pol.env)(pol.env.get_observations())
training = [m for m in ("dhim.train", "dhim.algo.ppo", "rsl_rl.runners") if m in sys.modules]
# (rsl_rl.algorithms and rsl_rl.storage are imported as modules by rsl-rl's own lookup of the simple
# class name "GaussianDistribution", which walks its packages; nothing of them may be built)
import gc, torch
kinds = (torch.optim.Optimizer,) + tuple(getattr(sys.modules.get(m), c) for m, c in (
    ("rsl_rl.storage", "RolloutStorage"), ("rsl_rl.algorithms", "PPO")) if m in sys.modules)
built = sorted({type(o).__name__ for o in gc.get_objects() if isinstance(o, kinds)})
print(json.dumps({"torch_free": torch_free, "modules": mods, "training": training, "built": built,
                  "same": bool((a == b).all())}))
"""


def test_eval_and_matrix_load_policies_without_importing_training():
    r = subprocess.run([sys.executable, "-c", _PROBE, str(CHECKPOINTS[1])], cwd=ROOT, capture_output=True, text=True,
                       timeout=300, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["training"] == [], f"imported on the inference path: {out['training']}"
    assert out["built"] == [], f"built on the inference path: {out['built']}"
    assert {"dhim.eval.evaluate", "dhim.matrix.evaluate"} <= set(out["modules"]) and out["same"]
    # the rule module (and the numpy deploy runtime that reads it) stays torch-free
    assert out["torch_free"]
