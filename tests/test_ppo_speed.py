"""Issue 23, CPU half: DHPPO's update without host syncs in its minibatch loops, the logged KLs
from a subsample, and the bench's profiling hooks. Real env (plane, 8 worlds, CPU physics) and
real rsl-rl objects; the reference for "learning is unchanged" is rsl-rl's own ``PPO.update``."""

from __future__ import annotations

import copy
import json

import pytest
import torch

import dhim

from dhim.algo.ppo import DHPPO, adapted_lr
from dhim.config import build_env_cfg, compose
from dhim.utils.sync_check import HostSyncRecorder

NUM_ENVS = 8


@pytest.fixture(scope="module")
def env():
    from dhim.envs.lunar_pronk import LunarPronkEnv

    cfg = compose(["device=cpu", "terrain=plane", f"num_envs={NUM_ENVS}"])
    return LunarPronkEnv(build_env_cfg(cfg), device="cpu")


def collected(env, *overrides: str, seed: int = 0) -> DHPPO:
    """A runner's algorithm holding one real rollout (the runner's own collection loop)."""
    from dhim.train import make_runner

    torch.manual_seed(seed)
    cfg = compose(["device=cpu", "terrain=plane", f"num_envs={NUM_ENVS}", *overrides])
    runner = make_runner(cfg, env, log_dir=None)
    alg = runner.alg
    alg.train_mode()
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            actions = alg.act(obs)
            obs, rewards, dones, extras = env.step(actions)
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    return alg


def state(alg: DHPPO) -> dict[str, torch.Tensor]:
    return {**{f"actor.{k}": v for k, v in alg.actor.state_dict().items()},
            **{f"critic.{k}": v for k, v in alg.critic.state_dict().items()}}


# ------------------------------------------------------------------ host syncs
@pytest.mark.parametrize("variant", ["dual", "short_only", "long_only"])
def test_update_reads_the_host_once_and_never_inside_its_minibatch_loops(env, variant):
    """rsl-rl's loop reads 3 losses and compares its KL on the host in every minibatch (86 calls
    per update at 5 x 4 minibatches, measured on the code before); ours reads once, at the end.
    (``estimator=none`` stays rsl-rl's PPO bit for bit, its syncs included: tests/test_algo.py.)"""
    alg = collected(env, f"estimator={variant}")
    with HostSyncRecorder() as rec:
        losses = alg.update()
    ours = rec.events_in(dhim)  # dhim's own files, by the package's directory (not a "/dhim/" in the path)
    assert len(ours) == 1 and "_to_floats" in ours[0][1], ours  # the one read of all loss values
    rest = [e for e in rec.events if e not in ours]
    # what remains: rsl-rl's normalizers making their batch count from a host int, once per update
    # each (actor's, critic's, and the estimator's frame normalizer)
    assert all("rsl_rl/modules/normalization.py" in e[1] for e in rest), rest
    assert len(rec.events) <= 4, rec.events
    assert isinstance(alg.learning_rate, float) and all(isinstance(v, float) for v in losses.values())
    assert all(isinstance(g["lr"], float) for g in alg.optimizer.param_groups)  # as rsl-rl leaves it


# ------------------------------------------------------------------ same learning
def test_adapted_lr_follows_rsl_rls_rule_on_a_hand_sequence():
    def rsl_rl_rule(lr: float, kl: float, desired: float) -> float:  # rsl_rl/algorithms/ppo.py, 5.5.1
        if kl > desired * 2.0:
            return max(1e-5, lr / 1.5)
        elif kl < desired / 2.0 and kl > 0.0:
            return min(1e-2, lr * 1.5)
        return lr

    kls = [0.0, 0.05, 0.0201, 0.02, 0.0049, 0.005, 0.01, 1e-9] + [1.0] * 25 + [1e-4] * 30 + [0.03, 0.001]
    lr_ref, lr = 1e-3, torch.tensor(1e-3, dtype=torch.float64)
    for kl in kls:
        lr_ref = rsl_rl_rule(lr_ref, kl, 0.01)
        lr = adapted_lr(lr, torch.tensor(kl, dtype=torch.float64), 0.01)
        assert lr.item() == lr_ref, (kl, lr.item(), lr_ref)
    # both bounds were reached, and a KL in float32 (as PPO's) compares as rsl-rl's does
    assert adapted_lr(torch.tensor(1e-5, dtype=torch.float64), torch.tensor(1.0), 0.01).item() == 1e-5
    assert adapted_lr(torch.tensor(1e-2, dtype=torch.float64), torch.tensor(1e-4), 0.01).item() == 1e-2
    kl32 = torch.tensor(0.02, dtype=torch.float32)  # float32(0.02) > 0.02: rsl-rl's comparison says no
    assert adapted_lr(torch.tensor(1e-3, dtype=torch.float64), kl32, 0.01).item() == rsl_rl_rule(1e-3, 0.02, 0.01)


@pytest.mark.parametrize("desired_kl", [0.01, 1.0])  # the lr falls to its floor / rises, then falls
def test_sync_free_update_learns_exactly_what_rsl_rls_update_learns(env, desired_kl):
    alg = collected(env)
    alg.desired_kl = desired_kl
    ref = copy.deepcopy(alg)
    torch.manual_seed(5)
    ours = alg.update()
    torch.manual_seed(5)
    theirs = ref._update_with_rsl_rl_loop()  # rsl-rl's PPO.update, then the same estimator update
    assert alg.learning_rate == ref.learning_rate
    assert alg.learning_rate != 1e-3 and (desired_kl != 0.01 or alg.learning_rate == 1e-5)
    a, b = state(alg), state(ref)
    assert a.keys() == b.keys()
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6, msg=k)
    assert ours.keys() == theirs.keys()
    # the logged means: rsl-rl sums each minibatch's loss as a Python float (float64), ours on the
    # device in float32 and reads once: the same numbers to float32 rounding over 20 minibatches
    for k in ("value", "surrogate", "entropy", "est_total", "mse_vx"):
        assert ours[k] == pytest.approx(theirs[k], rel=1e-4, abs=1e-7), k
    assert ours["kl_before_ppo"] < 1e-6 and theirs["kl_before_ppo"] < 1e-6


# ------------------------------------------------------------------ logged KLs
def test_subsampled_kl_equals_the_full_kl_when_the_subsample_covers_the_rollout(env):
    alg = collected(env)
    data = alg._rollout_tensors()
    batch = data["obs"].batch_size[0]
    with torch.no_grad():  # move the policy so that the KL is not 0
        for p in alg._raw_actor.mlp.parameters():
            p.add_(0.05 * torch.randn_like(p))
    actor = alg._raw_actor
    new_full = alg._distribution_params(data["obs"])
    per_sample = type(actor).get_kl_divergence(actor, data["old_dist"], new_full)
    assert per_sample.shape[0] == batch and per_sample.mean() > 1e-4
    for n in (batch, 10**9):
        alg.kl_log_samples = n
        obs, old = alg._kl_subsample(data)
        assert alg._kl(old, alg._distribution_params(obs)) == per_sample.mean()
    # a smaller subsample: distinct samples, drawn by the algorithm's own generator (PPO's and the
    # estimator's random draws stay those of an unsampled run)
    alg.kl_log_samples = 37
    g = torch.Generator().manual_seed(0)
    g.set_state(alg._kl_generator.get_state())
    idx = torch.randperm(batch, generator=g)[:37]
    rng = torch.get_rng_state()
    obs, old = alg._kl_subsample(data)
    assert torch.equal(torch.get_rng_state(), rng)
    assert idx.unique().numel() == 37
    torch.testing.assert_close(alg._kl(old, alg._distribution_params(obs)), per_sample[idx].mean())


def test_learning_does_not_depend_on_the_kl_subsample_size(env):
    alg = collected(env)
    other = copy.deepcopy(alg)
    alg.kl_log_samples, other.kl_log_samples = 16, 10**9
    torch.manual_seed(3)
    a = alg.update()
    torch.manual_seed(3)
    b = other.update()
    for k, v in state(alg).items():
        assert torch.equal(v, state(other)[k]), k
    assert alg.learning_rate == other.learning_rate
    assert {k: v for k, v in a.items() if k not in ("kl_ppo", "kl_estimator")} == \
           {k: v for k, v in b.items() if k not in ("kl_ppo", "kl_estimator")}
    assert a["kl_ppo"] > 0 and a["kl_estimator"] > 0


def test_kl_before_ppo_catches_an_estimator_step_taken_before_ppo(env):
    """The guard of SPEC §5's ordering, now free (the schedule's KL on PPO's first minibatch):
    0 in the right order, and not 0 when the estimator has moved the policy first."""
    alg = collected(env)
    wrong = copy.deepcopy(alg)
    assert alg.update()["kl_before_ppo"] < 1e-7
    wrong._update_estimator(wrong._rollout_tensors())  # the order the SPEC forbids
    assert wrong.update()["kl_before_ppo"] > 1e-5


def test_kl_log_samples_is_checked():
    from dhim.utils.config import ConfigError

    with pytest.raises(ConfigError, match="kl_log_samples"):
        DHPPO(None, None, None, kl_log_samples=0)  # type: ignore[arg-type]


# ------------------------------------------------------------------ profiling hooks
def test_bench_profile_prints_one_line_per_part_of_the_iteration(capsys):
    from dhim.cli.bench import main

    assert main(["--mode", "ppo", "--profile", "--num-envs", "4", "--terrain", "plane", "--iterations", "1"]) == 0
    out, err = capsys.readouterr()
    # stdout is JSON lines and nothing else (rsl-rl's model printout, the progress lines: stderr)
    rows = [json.loads(line, parse_constant=lambda c: pytest.fail(f"not JSON: {c}")) for line in out.splitlines()]
    assert "Actor Model:" in err and "it 1/1 | " in err, err[-2000:]  # what else was printed went to stderr
    head, parts = rows[0], {r["part"]: r for r in rows[1:]}
    assert head["mode"] == "ppo" and "error" not in head, head
    assert head["update_host_syncs"] <= 4 and "cpu" in head["update_sync_check"]  # 86 before issue 23
    assert all(r["mode"] == "ppo_profile" and r["clock"] == "cpu_wall_clock" and r["num_envs"] == 4 for r in rows[1:])
    assert set(parts) == {"act", "env_step", "process_env_step", "collection_other", "compute_returns", "update",
                          "ppo_update", "estimator_update", "kl_logged", "host_read", "logging"}
    assert parts["env_step"]["calls_per_iteration"] == parts["act"]["calls_per_iteration"] == 24
    assert parts["kl_logged"]["calls_per_iteration"] == 2
    inner = sum(parts[k]["s_per_iteration"] for k in ("ppo_update", "estimator_update", "kl_logged", "host_read"))
    assert 0 < inner <= parts["update"]["s_per_iteration"] <= head["learn_s"] * 1.001
    collection = sum(parts[k]["s_per_iteration"] for k in ("act", "env_step", "process_env_step", "collection_other"))
    assert collection == pytest.approx(head["collect_s"], abs=1e-5)  # parts are printed to 1 µs
