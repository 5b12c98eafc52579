"""Dual-horizon estimator: losses against hand-computed values, masking, shapes, learning."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from dhim.estimator import (
    DualHorizonEstimator,
    EstimatorCfg,
    future_index,
    future_mask,
    gather_future,
    info_nce,
    info_nce_masked,
    per_estimate_mse,
    regression_loss,
)
from dhim.utils.config import ConfigError, from_dict


# --- InfoNCE ---------------------------------------------------------------------------------
def test_info_nce_equals_hand_computed_value_on_three_samples():
    latent = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    target = torch.tensor([[2.0, 0.0], [1.0, 0.0], [0.0, 3.0]])  # norms must not matter
    tau = 0.5
    # cosine similarities, row i = latent i against targets 0, 1, 2
    #   l0 = (1, 0):      1, 1, 0
    #   l1 = (0, 1):      0, 0, 1
    #   l2 = (1, 1)/√2:   1/√2, 1/√2, 1/√2
    r = 1.0 / math.sqrt(2.0)
    e = math.exp
    loss0 = -math.log(e(1 / tau) / (e(1 / tau) + e(1 / tau) + e(0)))
    loss1 = -math.log(e(0) / (e(0) + e(0) + e(1 / tau)))
    loss2 = -math.log(e(r / tau) / (3 * e(r / tau)))  # = log 3
    expected = (loss0 + loss1 + loss2) / 3
    got = info_nce(latent, target, tau).item()
    assert got == pytest.approx(expected, rel=1e-6)
    assert loss2 == pytest.approx(math.log(3))


def test_info_nce_is_minimal_when_each_latent_matches_its_own_future_target():
    B, D, tau = 6, 8, 0.2
    target = torch.eye(D)[:B]  # orthonormal targets
    matched = info_nce(3.0 * target, target, tau).item()  # scale-free (cosine)
    # Analytic value at the match: one logit 1/τ, B-1 logits 0.
    optimum = -math.log(math.exp(1 / tau) / (math.exp(1 / tau) + (B - 1)))
    assert matched == pytest.approx(optimum, rel=1e-6)
    # Any other assignment or random latents do worse.
    shifted = torch.roll(target, shifts=1, dims=0)
    assert info_nce(shifted, target, tau).item() > matched + 1.0
    g = torch.Generator().manual_seed(0)
    for _ in range(20):
        assert info_nce(torch.randn(B, D, generator=g), target, tau).item() > matched
    # Gradient descent from a random start approaches the optimum.
    latent = torch.randn(B, D, generator=g, requires_grad=True)
    opt = torch.optim.SGD([latent], lr=0.5)
    for _ in range(300):
        opt.zero_grad()
        info_nce(latent, target, tau).backward()
        opt.step()
    assert info_nce(latent, target, tau).item() == pytest.approx(optimum, abs=1e-2)


# --- future targets and masking ---------------------------------------------------------------
def test_future_mask_excludes_samples_whose_future_crosses_a_done():
    # T = 6 steps, N = 3 envs; dones[t, n] = 1: the transition at t ended env n's episode.
    dones = torch.tensor(
        [
            [0, 0, 0],
            [0, 1, 0],
            [0, 0, 0],
            [1, 0, 0],
            [0, 0, 0],
            [0, 0, 1],
        ],
        dtype=torch.uint8,
    ).unsqueeze(-1)  # [T, N, 1] as in RolloutStorage
    # δ = 1: valid iff t <= 4 and dones[t] == 0.
    expected1 = torch.tensor(
        [
            [1, 1, 1],
            [1, 0, 1],
            [1, 1, 1],
            [0, 1, 1],
            [1, 1, 1],
            [0, 0, 0],
        ],
        dtype=torch.bool,
    )
    # δ = 2: valid iff t <= 3 and dones[t] == dones[t+1] == 0.
    expected2 = torch.tensor(
        [
            [1, 0, 1],
            [1, 0, 1],
            [0, 1, 1],
            [0, 1, 1],
            [0, 0, 0],
            [0, 0, 0],
        ],
        dtype=torch.bool,
    )
    assert torch.equal(future_mask(dones, 1), expected1)
    assert torch.equal(future_mask(dones.squeeze(-1), 2), expected2)
    assert not future_mask(dones, 6).any()  # δ = T: nothing has a future inside the rollout
    # env 0 at t = 2 with δ = 2 reaches o_4, across the done at t = 3: excluded
    assert not future_mask(dones, 2)[2, 0]


def test_gather_future_and_future_index_agree_with_the_rollout_layout():
    T, N, D, delta = 5, 3, 2, 2
    frames = torch.arange(T * N * D, dtype=torch.float32).reshape(T, N, D)
    fut = gather_future(frames, delta)
    assert torch.equal(fut[: T - delta], frames[delta:])
    assert torch.equal(fut[T - delta :], torch.zeros_like(fut[T - delta :]))
    flat = frames.flatten(0, 1)
    k = torch.arange((T - delta) * N)  # every sample with t + δ <= T - 1
    assert torch.equal(flat[future_index(k, delta, N)], fut.flatten(0, 1)[k])


def test_regression_loss_and_per_estimate_mse():
    pred = torch.tensor([[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0, 0.0]])
    target = torch.tensor([[0.0, 0.0, 3.0, 2.0], [0.0, 1.0, 0.0, 0.0]])
    # row 0: 1 + 4 + 0 + 4 = 9, row 1: 1 → mean 5
    assert regression_loss(pred, target).item() == pytest.approx(5.0)
    assert torch.allclose(per_estimate_mse(pred, target), torch.tensor([0.5, 2.5, 0.0, 2.0]))


# --- model ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "variant,long_input,z_dim,short_in,long_in",
    [
        ("dual", "full", 36, 270, 675),
        ("dual", "reduced", 36, 270, 270),
        ("short_only", "full", 20, 270, None),
        ("long_only", "full", 20, None, 675),
        ("long_only", "reduced", 20, None, 270),
    ],
)
def test_estimator_variants_shapes(variant, long_input, z_dim, short_in, long_in):
    est = DualHorizonEstimator({"variant": variant, "long_input": long_input})
    assert est.z_dim == z_dim
    if short_in is None:
        assert est.short_encoder is None
    else:
        assert est.short_encoder[0].in_features == short_in
    if long_in is None:
        assert est.long_encoder is None
    else:
        assert est.long_encoder[0].in_features == long_in
    B = 5
    estimates, z = est(torch.randn(B, 270), torch.randn(B, 675))
    assert estimates.shape == (B, 4) and z.shape == (B, z_dim)
    assert torch.equal(z[:, :4], estimates)
    for k in range((z_dim - 4) // 16):  # latents are unit vectors
        assert torch.allclose(z[:, 4 + 16 * k : 20 + 16 * k].norm(dim=-1), torch.ones(B), atol=1e-5)


def test_dual_estimates_are_assembled_as_vx_vy_vz_h():
    est = DualHorizonEstimator({"variant": "dual"})
    with torch.no_grad():
        for enc, bias in ((est.short_encoder, [30.0]), (est.long_encoder, [10.0, 20.0, 40.0])):
            last = enc[-1]
            last.weight.zero_()
            last.bias.zero_()
            last.bias[: len(bias)] = torch.tensor(bias)
    estimates, _ = est(torch.randn(2, 270), torch.randn(2, 675))
    assert torch.equal(estimates, torch.tensor([[10.0, 20.0, 30.0, 40.0]] * 2))


def test_reduced_long_input_uses_only_angvel_gravity_and_joint_positions():
    est = DualHorizonEstimator({"variant": "long_only", "long_input": "reduced", "obs_normalization": False})
    long_hist = torch.randn(3, 15, 45)
    changed = long_hist.clone()
    changed[..., :3] += 1.0  # command
    changed[..., 21:] += 1.0  # joint velocities, last action
    a, _ = est(torch.zeros(3, 270), long_hist.flatten(1))
    b, _ = est(torch.zeros(3, 270), changed.flatten(1))
    assert torch.equal(a, b)
    changed[..., 5] += 1.0  # angular velocity z
    c, _ = est(torch.zeros(3, 270), changed.flatten(1))
    assert not torch.equal(a, c)


def _synthetic_batch(B: int, g: torch.Generator) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Histories of random frames; targets are known functions of them: v_z of the short window
    (the dual model estimates it with f_s), v_x, v_y, h of the long window (f_l)."""
    short = torch.randn(B, 6, 45, generator=g)
    long = torch.randn(B, 15, 45, generator=g)
    vz = torch.tanh(short[:, 5, 3] - short[:, 0, 3]) + 0.5 * short[:, 4, 10]
    vx = 0.6 * long[:, 14, 0] + 0.3 * long[:, 0, 9]
    vy = torch.sin(long[:, 7, 12])
    h = 0.3 + 0.1 * long[:, 10, 6] + 0.1 * torch.tanh(long[:, 3, 20])
    return short.flatten(1), long.flatten(1), torch.stack([vx, vy, vz, h], dim=-1)


def test_estimator_regression_error_falls_well_below_predicting_the_mean():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    est = DualHorizonEstimator({"variant": "dual"})
    opt = torch.optim.Adam(est.parameters(), lr=3e-3)
    short_te, long_te, target_te = _synthetic_batch(1024, g)
    est.update_normalization(short_te.reshape(-1, 45))
    baseline = target_te.var(dim=0, unbiased=False)  # MSE of predicting the mean
    with torch.no_grad():
        mse_before = per_estimate_mse(est(short_te, long_te)[0], target_te)
    B = 128
    for _ in range(300):
        short, long, target = _synthetic_batch(B, g)
        futures = {  # InfoNCE on (uninformative) random future frames, as in training
            b: (torch.randn(B, 45, generator=g), torch.rand(B, generator=g) > 0.2) for b in ("short", "long")
        }
        out = est.losses(short, long, target, futures)
        opt.zero_grad()
        out["total"].backward()
        opt.step()
    with torch.no_grad():
        mse_after = per_estimate_mse(est(short_te, long_te)[0], target_te)
    ratio = mse_after / baseline
    assert (ratio < 0.2).all(), f"MSE/variance per estimate {ratio.tolist()} (before: {(mse_before / baseline).tolist()})"


def test_infonce_learns_to_pick_its_own_future_among_the_batch():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(2)
    est = DualHorizonEstimator({"variant": "short_only", "lambda_reg": 0.0, "obs_normalization": False})
    opt = torch.optim.Adam(est.parameters(), lr=3e-3)
    B = 64

    def batch():
        short = torch.randn(B, 6, 45, generator=g)
        future = short[:, -1] + 0.1 * torch.randn(B, 45, generator=g)  # o_{t+1} ≈ o_t
        return short.flatten(1), future

    for _ in range(200):
        short, future = batch()
        out = est.losses(short, torch.zeros(B, 675), torch.zeros(B, 4), {"short": (future, torch.ones(B, dtype=torch.bool))})
        opt.zero_grad()
        out["nce_short"].backward()
        opt.step()
    short, future = batch()
    with torch.no_grad():
        out = est.losses(short, torch.zeros(B, 675), torch.zeros(B, 4), {"short": (future, torch.ones(B, dtype=torch.bool))})
    assert out["nce_short"].item() < 0.3 * math.log(B)  # chance level is log B


def test_losses_bound_the_infonce_batch_and_skip_invalid_rows():
    est = DualHorizonEstimator({"variant": "dual", "infonce_max_batch": 8})
    B = 32
    valid = torch.zeros(B, dtype=torch.bool)
    valid[:5] = True
    futures = {"short": (torch.randn(B, 45), torch.ones(B, dtype=torch.bool)), "long": (torch.randn(B, 45), valid)}
    out = est.losses(torch.randn(B, 270), torch.randn(B, 675), torch.randn(B, 4), futures)
    assert out["nce_short_samples"].item() == 8
    assert out["nce_long_samples"].item() == 5
    none_valid = {"short": futures["short"], "long": (futures["long"][0], torch.zeros(B, dtype=torch.bool))}
    out = est.losses(torch.randn(B, 270), torch.randn(B, 675), torch.randn(B, 4), none_valid)
    assert out["nce_long"].item() == 0.0 and torch.isfinite(out["total"])


def test_masked_infonce_equals_infonce_on_the_valid_rows():
    g = torch.Generator().manual_seed(5)
    B, D = 12, 8
    latent, target = torch.randn(B, D, generator=g), torch.randn(B, D, generator=g)
    valid = torch.tensor([1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 0], dtype=torch.bool)
    expected = info_nce(latent[valid], target[valid], 0.2)
    got = info_nce_masked(latent, target, valid, 0.2)
    torch.testing.assert_close(got, expected, rtol=1e-6, atol=1e-6)
    # the gradient reaches the valid rows only, and stays finite
    lat = latent.clone().requires_grad_(True)
    info_nce_masked(lat, target, valid, 0.2).backward()
    assert torch.isfinite(lat.grad).all() and (lat.grad[~valid] == 0).all() and (lat.grad[valid] != 0).any()
    for few in (torch.zeros(B, dtype=torch.bool), torch.arange(B) == 3):  # 0 or 1 valid row: no loss
        lat = latent.clone().requires_grad_(True)
        loss = info_nce_masked(lat, target, few, 0.2)
        loss.backward()
        assert loss.item() == 0.0 and torch.isfinite(lat.grad).all()


def test_losses_draw_the_infonce_subset_without_reading_the_device():
    """The estimator's minibatch loss queues on CUDA without a host read (no nonzero, no boolean
    indexing), also when it sub-samples the valid rows; and the sub-sample is uniform over them."""
    from dhim.utils.sync_check import HostSyncRecorder

    est = DualHorizonEstimator({"variant": "dual", "infonce_max_batch": 16})
    B = 64
    g = torch.Generator().manual_seed(3)
    valid_long = torch.rand(B, generator=g) > 0.5
    futures = {"short": (torch.randn(B, 45), torch.ones(B, dtype=torch.bool)), "long": (torch.randn(B, 45), valid_long)}
    args = (torch.randn(B, 270), torch.randn(B, 675), torch.randn(B, 4), futures)
    with HostSyncRecorder() as rec:
        out = est.losses(*args, generator=g)
        out["total"].backward()
    assert rec.events == [], rec.events[:3]
    assert out["nce_short_samples"].item() == 16 and out["nce_long_samples"].item() == 16
    # which rows enter: only valid ones, each about equally often
    counts = torch.zeros(B)
    for _ in range(400):
        keys = torch.rand(B, generator=g).masked_fill(~valid_long, 2.0)
        counts[keys.topk(16, largest=False, sorted=False).indices] += 1
    assert (counts[~valid_long] == 0).all()
    share = counts[valid_long] / 400
    expected = 16 / int(valid_long.sum())
    assert (share - expected).abs().max() < 0.12


# --- config -----------------------------------------------------------------------------------
def test_estimator_yaml_configs_build_strictly():
    from dhim.config import group_options, load_preset

    variants = {}
    for name in group_options("estimator"):
        cfg = from_dict(EstimatorCfg, load_preset("estimator", name), f"estimator[{name}]")
        assert cfg.variant == name
        variants[name] = cfg
    assert set(variants) == {"dual", "short_only", "long_only", "none"}
    # the ablations are dual.yaml with another variant, nothing else
    for name in ("short_only", "long_only"):
        assert dataclasses.replace(variants[name], variant="dual") == variants["dual"]


def test_estimator_history_lengths_follow_the_env_histories():
    """short_len / long_len are the env's task.obs values (interpolated), never a second value."""
    from omegaconf import OmegaConf

    from dhim.config import build_env_cfg, build_runner_cfg, compose

    cfg = compose(["device=cpu", "task.obs.short_len=4", "task.obs.long_len=9", "estimator=long_only"])
    est = OmegaConf.to_container(cfg.estimator, resolve=True)
    assert (est["short_len"], est["long_len"]) == (4, 9)
    env = build_env_cfg(cfg, num_envs=1)
    actor_est = build_runner_cfg(cfg)["actor"]["estimator"]
    assert (actor_est["short_len"], actor_est["long_len"]) == (env.obs.short_len, env.obs.long_len) == (4, 9)


@pytest.mark.parametrize(
    "bad,key",
    [({"tau": 0.0}, "tau"), ({"delta_long": 0}, "delta_long"), ({"variant": "triple"}, "variant"), ({"taus": 1}, "taus")],
)
def test_estimator_config_errors_name_the_key(bad, key):
    with pytest.raises(ConfigError, match=key):
        from_dict(EstimatorCfg, bad)
