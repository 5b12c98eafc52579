"""DHActorModel / DHPPO / export on a synthetic rollout.

The observations follow the env's contract (groups policy, critic, short_hist, long_hist,
est_target) and fill rsl-rl's real RolloutStorage through PPO's own act/process_env_step; the
ground truth is a known function of the histories. Training on the real env is the lead's test.
"""

from __future__ import annotations

import copy
import os
from types import SimpleNamespace

import onnx
import onnxruntime as ort
import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from dhim.algo import apply_estimator_cfg
from dhim.algo.actor import DHActorModel
from dhim.algo.export import export_onnx
from dhim.algo.ppo import DHPPO
from dhim.config import load_preset
from dhim.estimator import EstimatorCfg, future_index, future_mask
from dhim.utils.config import ConfigError, to_dict

N, T, A, CRITIC_DIM = 16, 8, 12, 20
VARIANTS = ["dual", "short_only", "long_only"]


def make_obs(g: torch.Generator, n: int = N) -> TensorDict:
    short = torch.randn(n, 6, 45, generator=g)
    long = torch.randn(n, 15, 45, generator=g)
    policy = long[:, -1].clone()
    short[:, -1] = policy  # the newest frame of both windows is o_t
    target = torch.stack(
        [0.5 * long[:, -1, 0], 0.3 * long[:, 7, 1], short[:, -1, 3] - short[:, 0, 3], 0.3 + 0.1 * long[:, 3, 6]], dim=-1
    )
    return TensorDict(
        {
            "policy": policy,
            "critic": torch.cat([policy[:, :10], torch.randn(n, CRITIC_DIM - 10, generator=g)], dim=-1),
            "short_hist": short.flatten(1),
            "long_hist": long.flatten(1),
            "est_target": target,
        },
        batch_size=[n],
    )


def runner_cfg(variant: str, **est_overrides) -> dict:
    cfg = load_preset("algo", "ppo")
    est = load_preset("estimator", variant)  # as training composes it (defaults list, interpolations)
    est.update(est_overrides)
    cfg = apply_estimator_cfg(cfg, est)
    cfg["num_steps_per_env"] = T
    cfg["actor"]["hidden_dims"] = [32, 32]  # small for CPU tests
    cfg["critic"]["hidden_dims"] = [32, 32]
    cfg["multi_gpu"] = None  # the runner sets this
    return cfg


def build(variant: str = "dual", seed: int = 0, cfg: dict | None = None, **est_overrides) -> DHPPO:
    torch.manual_seed(seed)
    cfg = runner_cfg(variant, **est_overrides) if cfg is None else cfg
    obs = make_obs(torch.Generator().manual_seed(123))
    env = SimpleNamespace(num_envs=N, num_actions=A)  # the two numbers construct_algorithm reads
    alg_class = DHPPO if cfg["algorithm"]["class_name"].endswith("DHPPO") else PPO
    return alg_class.construct_algorithm(obs, env, cfg, "cpu")


def fill(alg: PPO, seed: int, dones: torch.Tensor | None = None) -> None:
    """One rollout of T steps through PPO's act/process_env_step; ``dones`` [T, N] or random."""
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)  # action sampling
    obs = make_obs(g)
    with torch.inference_mode():
        for t in range(T):
            alg.act(obs)
            obs = make_obs(g)
            done = dones[t] if dones is not None else torch.rand(N, generator=g) < 0.1
            alg.process_env_step(obs, torch.randn(N, generator=g), done.long(), {})
        alg.compute_returns(obs)


def estimator_params(alg: DHPPO) -> set[int]:
    return {id(p) for p in alg.estimator.parameters()}


def optimizer_params(opt: torch.optim.Optimizer) -> set[int]:
    return {id(p) for group in opt.param_groups for p in group["params"]}


def snapshot(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def assert_state_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


# --- optimizers and gradient isolation -----------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_ppo_optimizer_holds_no_estimator_parameter(variant):
    alg = build(variant)
    est = estimator_params(alg)
    ppo = optimizer_params(alg.optimizer)
    assert est and not (est & ppo)
    assert optimizer_params(alg.estimator_optimizer) == est
    everything = {id(p) for m in (alg.actor, alg.critic) for p in m.parameters()}
    assert ppo | est == everything


def test_fixed_target_encoder_is_not_optimized():
    alg = build("dual", target_trainable=False)
    phi = {id(p) for p in alg.estimator.target_encoder.parameters()}
    assert not (phi & optimizer_params(alg.estimator_optimizer)) and not (phi & optimizer_params(alg.optimizer))
    before = snapshot(alg.estimator.target_encoder)
    fill(alg, 1)
    alg.update()
    assert_state_equal(snapshot(alg.estimator.target_encoder), before)


def test_ppo_step_leaves_the_estimator_unchanged():
    alg = build("dual")
    fill(alg, 1)
    alg.update_estimator()  # estimator has Adam state and had grads: they must be gone now
    assert all(p.grad is None for p in alg.estimator.parameters())
    alg.storage.clear()
    fill(alg, 2)
    est_before = snapshot(alg.estimator)
    mlp_before = snapshot(alg.actor.mlp)
    PPO.update(alg)  # the PPO part alone
    assert_state_equal(snapshot(alg.estimator), est_before)  # weights and frame statistics
    assert any(not torch.equal(mlp_before[k], v) for k, v in alg.actor.mlp.state_dict().items())
    assert all(p.grad is None for p in alg.estimator.parameters())


def test_estimator_update_changes_only_the_estimator():
    alg = build("dual")
    fill(alg, 1)
    actor_before, critic_before = snapshot(alg.actor), snapshot(alg.critic)
    stats = alg.update_estimator()
    actor_after = snapshot(alg.actor)
    for k, v in actor_before.items():
        if k.startswith("estimator."):
            continue
        assert torch.equal(actor_after[k], v), k  # MLP, std, o_t normalizer untouched
    assert_state_equal(snapshot(alg.critic), critic_before)
    changed = [k for k in actor_before if k.startswith("estimator.") and not torch.equal(actor_after[k], actor_before[k])]
    assert any(".short_encoder." in k for k in changed) and any(".long_encoder." in k for k in changed)
    assert any(".target_encoder." in k for k in changed) and any("frame_normalizer" in k for k in changed)
    assert stats["est_total"] > 0


def test_estimator_update_queues_without_a_host_read():
    """The estimator's whole update (pre-update MSE, minibatches, normalizer) leaves its numbers on
    the device; update() then reads them (and the KLs) in one go."""
    import os

    import rsl_rl.modules.normalization

    import dhim
    from dhim.utils.sync_check import HostSyncRecorder

    alg = build("dual")
    fill(alg, 1)
    data = alg._rollout_tensors()
    with HostSyncRecorder() as rec:
        stats = alg._update_estimator(data)
    # dhim's own files, by the package's directory (not a "/dhim/" substring: a checkout in a
    # folder named dhim with its venv inside has rsl-rl's files under .../dhim/.venv/...)
    ours = rec.events_in(dhim)
    assert ours == [], ours[:3]
    # what remains is rsl-rl's normalizer making its batch count from a host int, once per update
    normalizer = rsl_rl.modules.normalization.__file__
    assert len(rec.events) <= 1 and all(os.path.samefile(e.filename, normalizer) for e in rec.events), rec.events
    assert all(isinstance(v, torch.Tensor) and v.dim() == 0 for v in stats.values())
    assert stats["est_total"].item() > 0


@pytest.mark.parametrize("variant", VARIANTS)
def test_update_returns_ppo_and_estimator_terms(variant):
    alg = build(variant)
    fill(alg, 1)
    losses = alg.update()
    branches = EstimatorCfg(variant=variant).branches
    expected = {"value", "surrogate", "entropy", "est_reg", "est_total", "mse_vx", "mse_vy", "mse_vz", "mse_h",
                "kl_before_ppo", "kl_ppo", "kl_estimator"}
    expected |= {f"est_nce_{b}" for b in branches} | {f"est_valid_{b}" for b in branches}
    assert set(losses) == expected
    assert all(isinstance(v, float) and v == v for v in losses.values())
    assert alg.storage.step == 0  # PPO cleared the storage after the estimator used it


def _record_schedule_kls(alg: DHPPO) -> list[float]:
    """The KLs PPO's adaptive schedule computes, minibatch by minibatch (a recording wrapper
    around the actor's own KL method; nothing is replaced)."""
    seen: list[float] = []
    own = alg.actor.get_kl_divergence

    def recording(old, new):
        kl = own(old, new)
        seen.append(float(kl.mean()))
        return kl

    alg.actor.get_kl_divergence = recording
    return seen


def test_ppo_first_minibatch_sees_the_policy_that_acted():
    """Right before PPO's first minibatch the stored action distribution is the current
    policy's (KL 0): the estimator, which moves the actor's inputs z_t, trains after PPO."""
    alg = build("dual")
    for it in range(3):
        fill(alg, 10 + it)
        seen = _record_schedule_kls(alg)
        losses = alg.update()
        del alg.actor.get_kl_divergence
        assert len(seen) == 5 * 4  # one per PPO minibatch
        assert seen[0] < 1e-6, seen[0]
        assert losses["kl_before_ppo"] < 1e-6
        assert losses["kl_ppo"] > 0.0
        # the estimator's own update moves the policy (measured, logged), after PPO
        assert losses["kl_estimator"] > 1e-6


def test_estimator_mse_falls_over_updates_on_the_synthetic_rollout():
    alg = build("dual")
    first = None
    for it in range(12):
        fill(alg, 1000 + it)
        losses = alg.update()
        mse = sum(losses[f"mse_{q}"] for q in ("vx", "vy", "vz", "h"))
        first = mse if first is None else first
    assert mse < 0.3 * first, (first, mse)


# --- masking ---------------------------------------------------------------------------------
def test_rollout_masks_exclude_futures_across_dones():
    alg = build("dual")
    dones = torch.zeros(T, N, dtype=torch.bool)
    dones[2, 0] = True  # env 0: episode ends after step 2
    dones[6, 3] = True  # env 3: episode ends after step 6
    fill(alg, 1, dones)
    data = alg._rollout_tensors()
    valid_short = data["valid_short"].view(T, N)
    valid_long = data["valid_long"].view(T, N)
    # short (δ = 1): (2, 0) and (6, 3) point into the next episode; the last step has no future
    assert not valid_short[2, 0] and not valid_short[6, 3] and not valid_short[T - 1].any()
    assert valid_short[1, 0] and valid_short[3, 0] and valid_short[5, 3]
    # long (δ = 6, T = 8): only t = 0, 1 have a future in the rollout; env 0's both cross the
    # done at t = 2; env 3's from t = 0 ends at o_6 (valid), from t = 1 crosses the done at t = 6
    assert not valid_long[0, 0] and not valid_long[1, 0]
    assert valid_long[0, 3] and not valid_long[1, 3] and valid_long[1, 5]
    assert not valid_long[2:].any()
    assert torch.equal(valid_long, future_mask(alg.storage.dones, 6))
    # the future frame of a valid sample is the stored o_{t+δ} of the same env
    k = torch.tensor([0 * N + 3])
    frames = alg.storage.observations["policy"]
    assert torch.equal(data["frames"][future_index(k, 6, N)][0], frames[6, 3])


# --- plain PPO ---------------------------------------------------------------------------------
def test_variant_none_is_plain_ppo():
    cfg = runner_cfg("none")
    assert cfg["actor"]["class_name"] == "rsl_rl.models:MLPModel" and "estimator" not in cfg["actor"]
    ours = build(cfg=cfg)
    plain_cfg = copy.deepcopy(cfg)
    plain_cfg["algorithm"]["class_name"] = "PPO"
    plain = build(cfg=plain_cfg)
    assert type(ours) is DHPPO and type(plain) is PPO and type(ours.actor) is MLPModel
    assert ours.estimator is None and ours.estimator_optimizer is None
    for alg in (ours, plain):
        fill(alg, 1)
        torch.manual_seed(7)
        losses = alg.update()
        assert not any(k.startswith(("est_", "mse_")) for k in losses)
    assert_state_equal(snapshot(ours.actor), snapshot(plain.actor))
    assert_state_equal(snapshot(ours.critic), snapshot(plain.critic))


def test_the_estimator_config_has_one_place_the_actor():
    cfg = runner_cfg("dual", tau=0.5)
    assert "estimator" not in cfg["algorithm"] and cfg["actor"]["estimator"]["tau"] == 0.5
    alg = build(cfg=cfg)
    assert alg.estimator_cfg is alg.actor.estimator_cfg and alg.estimator_cfg.tau == 0.5
    # a second copy (the layout before) is refused, naming where the config lives now
    two = copy.deepcopy(cfg)
    two["algorithm"]["estimator"] = copy.deepcopy(cfg["actor"]["estimator"])
    with pytest.raises(ConfigError, match=r"algorithm\.estimator.*actor\.estimator"):
        build(cfg=two)
    with pytest.raises(ConfigError, match=r"algorithm\.estimator"):
        apply_estimator_cfg(two, cfg["actor"]["estimator"])


# --- checkpoints -----------------------------------------------------------------------------
def _optimizer_states_equal(a: dict, b: dict) -> None:
    assert a["param_groups"] == b["param_groups"]
    assert a["state"].keys() == b["state"].keys()
    for i in a["state"]:
        for k, v in a["state"][i].items():
            assert torch.equal(v, b["state"][i][k]) if torch.is_tensor(v) else v == b["state"][i][k]


def test_save_load_restores_everything_bit_for_bit(tmp_path):
    a = build("dual", seed=0)
    for it in range(2):
        fill(a, 10 + it)
        a.update()
    saved = a.save()
    saved["iter"], saved["infos"] = 2, None  # what OnPolicyRunner.save adds
    path = tmp_path / "model_2.pt"
    torch.save(saved, path)
    loaded = torch.load(path, weights_only=False)
    for key in ("actor_state_dict", "critic_state_dict", "optimizer_state_dict", "estimator_optimizer_state_dict"):
        assert key in loaded
    assert loaded["estimator_cfg"] == to_dict(EstimatorCfg())
    assert loaded["config"]["actor"]["estimator"] == to_dict(EstimatorCfg())
    assert "estimator" not in loaded["config"]["algorithm"]  # one copy, the actor's
    assert loaded["actor_state_dict"]["obs_normalizer.count"] > 0
    assert loaded["actor_state_dict"]["estimator.frame_normalizer.count"] > 0
    assert loaded["critic_state_dict"]["obs_normalizer.count"] > 0

    b = build("dual", seed=99)  # different initial weights
    assert b.load(loaded, None, True) is True
    assert b.loaded_config == a.run_config
    assert_state_equal(snapshot(b.actor), snapshot(a.actor))
    assert_state_equal(snapshot(b.critic), snapshot(a.critic))
    _optimizer_states_equal(b.optimizer.state_dict(), a.optimizer.state_dict())
    _optimizer_states_equal(b.estimator_optimizer.state_dict(), a.estimator_optimizer.state_dict())
    assert b.learning_rate == a.learning_rate

    obs = make_obs(torch.Generator().manual_seed(5))
    act_a, act_b = a.actor(obs), b.actor(obs)
    assert torch.equal(act_a, act_b)
    assert torch.equal(a.actor.last_estimates, b.actor.last_estimates)
    # Training continues identically (Adam moments, adaptive lr, normalizer counts restored).
    for alg in (a, b):
        fill(alg, 20)
        torch.manual_seed(21)
        alg.update()
    assert_state_equal(snapshot(b.actor), snapshot(a.actor))
    assert_state_equal(snapshot(b.critic), snapshot(a.critic))


def test_loading_a_checkpoint_of_another_variant_is_refused():
    saved = build("short_only").save()
    with pytest.raises(ConfigError, match="short_only"):
        build("dual").load(saved, None, True)


# --- export ----------------------------------------------------------------------------------
def _trained_actor(variant: str = "dual") -> DHPPO:
    alg = build(variant)
    fill(alg, 1)
    alg.update()  # non-trivial normalizer statistics
    alg.eval_mode()
    return alg


def test_onnx_export_matches_torch(tmp_path):
    alg = _trained_actor("dual")
    path = export_onnx(alg.get_policy(), tmp_path / "policy.onnx")
    assert sorted(os.listdir(tmp_path)) == ["policy.onnx"]  # one file, no *.onnx.data
    model = onnx.load(path)
    assert all(t.data_location != onnx.TensorProto.EXTERNAL for t in model.graph.initializer)
    assert [i.name for i in model.graph.input] == ["obs", "short_hist", "long_hist"]
    assert [o.name for o in model.graph.output] == ["actions", "estimates"]

    obs = make_obs(torch.Generator().manual_seed(3), n=5)  # batch size unlike the export's
    with torch.no_grad():
        actions = alg.actor(obs)
        estimates = alg.actor.last_estimates
    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    out_actions, out_estimates = sess.run(
        ["actions", "estimates"],
        {k: obs[g].numpy() for k, g in (("obs", "policy"), ("short_hist", "short_hist"), ("long_hist", "long_hist"))},
    )
    assert out_actions.shape == (5, A) and out_estimates.shape == (5, 4)
    assert torch.allclose(torch.from_numpy(out_actions), actions, atol=1e-5, rtol=0)
    assert torch.allclose(torch.from_numpy(out_estimates), estimates, atol=1e-5, rtol=0)


def test_onnx_export_of_plain_mlp_actor(tmp_path):
    alg = _trained_actor("none")
    path = export_onnx(alg.get_policy(), tmp_path / "policy.onnx")
    assert sorted(os.listdir(tmp_path)) == ["policy.onnx"]
    obs = make_obs(torch.Generator().manual_seed(3), n=3)
    with torch.no_grad():
        actions = alg.actor(obs)
    (out,) = ort.InferenceSession(path, providers=["CPUExecutionProvider"]).run(None, {"obs": obs["policy"].numpy()})
    assert torch.allclose(torch.from_numpy(out), actions, atol=1e-5, rtol=0)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # torch.jit.script, as rsl-rl's runner calls it
def test_jit_export_matches_torch():
    alg = _trained_actor("long_only")
    scripted = torch.jit.script(alg.get_policy().as_jit())  # what OnPolicyRunner.export_policy_to_jit does
    obs = make_obs(torch.Generator().manual_seed(4), n=3)
    with torch.no_grad():
        actions = alg.actor(obs)
        actions_jit, estimates_jit = scripted(obs["policy"], obs["short_hist"], obs["long_hist"])
    assert torch.allclose(actions_jit, actions, atol=1e-6)
    assert torch.allclose(estimates_jit, alg.actor.last_estimates, atol=1e-6)


def test_actor_input_is_obs_and_detached_z():
    alg = build("dual")
    actor: DHActorModel = alg.actor
    assert actor.mlp[0].in_features == 45 + 36
    obs = make_obs(torch.Generator().manual_seed(0))
    latent = actor.get_latent(obs)
    assert not latent[:, 45:].requires_grad
    estimates, z = actor.estimate(obs)
    assert torch.equal(latent[:, 45:], z) and torch.equal(actor.last_estimates, estimates)


# --- multi-GPU reduction (gloo, 2 CPU processes) ---------------------------------------------
def _gloo_worker(rank: int, world_size: int, init_file: str, out_dir: str) -> None:
    import torch.distributed as dist

    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world_size)
    try:
        cfg = runner_cfg("dual")
        cfg["multi_gpu"] = {"global_rank": rank, "local_rank": rank, "world_size": world_size}
        alg = build(cfg=cfg, seed=0)  # same initial weights on both ranks
        # 1) reduction itself: rank r holds grad r + 1; on rank 0 phi has no grad (zeros)
        for name, p in alg.estimator.named_parameters():
            p.grad = None if (rank == 0 and name.startswith("target_encoder")) else torch.full_like(p, rank + 1.0)
        alg.reduce_estimator_gradients()
        grads = {n: p.grad.clone() for n, p in alg.estimator.named_parameters()}
        alg.estimator_optimizer.zero_grad(set_to_none=True)
        # 2) an estimator update on different data per rank keeps the ranks identical
        fill(alg, 100 + rank)
        alg.update_estimator()
        torch.save({"grads": grads, "state": snapshot(alg.estimator)}, os.path.join(out_dir, f"rank{rank}.pt"))
    finally:
        dist.destroy_process_group()


def test_estimator_gradients_are_averaged_across_ranks(tmp_path):
    import torch.multiprocessing as mp

    import time

    ctx = mp.start_processes(
        _gloo_worker, args=(2, str(tmp_path / "store"), str(tmp_path)), nprocs=2, join=False, start_method="spawn"
    )
    deadline = time.monotonic() + 120.0
    while not ctx.join(timeout=1.0):  # raises if a worker failed
        if time.monotonic() > deadline:
            for proc in ctx.processes:
                proc.terminate()
            pytest.fail("gloo workers did not finish within 120 s")
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt") for r in (0, 1))
    for name, g in r0["grads"].items():
        expected = 1.0 if name.startswith("target_encoder") else 1.5
        assert torch.equal(g, torch.full_like(g, expected)), name
        assert torch.equal(r1["grads"][name], g)
    assert_state_equal(r0["state"], r1["state"])
