"""Losses of the dual-horizon estimator, as pure functions of tensors (paper Sec. II-B).

Rollout layout (rsl-rl's RolloutStorage): sample (t, n) is step t of env n, t = 0..T-1;
``dones[t, n] = 1`` means the transition taken at t ended the episode, so the observation
stored at t + 1 already belongs to the next episode. The future frame o_{t+δ} of sample
(t, n) is therefore usable only if t + δ <= T - 1 and dones[t .. t+δ-1, n] are all 0.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def regression_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """L_reg = Σ_q ‖q̂ − q‖², averaged over the batch: sum over the estimate columns, mean over rows."""
    return (pred - target).square().sum(dim=-1).mean()


def per_estimate_mse(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean squared error of each estimate column, shape (Q,)."""
    return (pred - target).square().mean(dim=0)


def info_nce(latent: torch.Tensor, target: torch.Tensor, tau: float) -> torch.Tensor:
    """InfoNCE with cosine similarity, mean over the B rows.

    Row i's positive is ``target[i]`` (φ of its own future frame); its negatives are the targets
    of the other rows of the batch:

        L = mean_i  −log( exp(cos(l_i, t_i)/τ) / Σ_j exp(cos(l_i, t_j)/τ) )

    The paper writes the denominator as Σ_{j∈B} exp(sim(h_b(t), φ(o_j))/τ); we read o_j as
    sample j's own target frame (its o_{j+δ}), so the positive is one of the B terms, L >= 0,
    and L is minimal when each latent points at its own target (the CPC / CLIP form).

    ``latent`` and ``target`` are (B, D). The (B, B) logit matrix is built whole: bound B
    before calling (see ``EstimatorCfg.infonce_max_batch``).
    """
    if latent.shape != target.shape or latent.dim() != 2:
        raise ValueError(f"info_nce: latent {tuple(latent.shape)} and target {tuple(target.shape)} must be (B, D)")
    logits = F.normalize(latent, dim=-1) @ F.normalize(target, dim=-1).T / tau
    labels = torch.arange(latent.shape[0], device=latent.device)
    return F.cross_entropy(logits, labels)


def info_nce_masked(latent: torch.Tensor, target: torch.Tensor, valid: torch.Tensor, tau: float) -> torch.Tensor:
    """``info_nce`` over the rows where ``valid`` is True, with shapes that do not depend on it.

    Equal to ``info_nce(latent[valid], target[valid], tau)`` (each valid row's negatives are the
    other valid rows' targets; invalid rows are neither anchors nor negatives), and 0 when fewer
    than two rows are valid (one sample is its own only candidate). Nothing here reads a value
    on the host (no ``nonzero``, no boolean indexing), so on CUDA it queues without waiting.
    """
    if latent.shape != target.shape or latent.dim() != 2 or valid.shape != latent.shape[:1]:
        raise ValueError(f"info_nce_masked: latent {tuple(latent.shape)}, target {tuple(target.shape)} "
                         f"must be (B, D) and valid {tuple(valid.shape)} (B,)")
    logits = F.normalize(latent, dim=-1) @ F.normalize(target, dim=-1).T / tau
    # invalid columns get a finite, hugely negative logit: exp() of it is exactly 0 next to any
    # valid one, and rows with no valid column stay finite (their gradient is weighted by 0 below)
    masked = logits.masked_fill(~valid.unsqueeze(0), -1.0e9)
    per_row = torch.logsumexp(masked, dim=-1) - logits.diagonal()
    w = valid.to(logits.dtype)
    n = w.sum()
    return torch.where(n >= 2, (per_row * w).sum() / n.clamp(min=1.0), logits.new_zeros(()))


def future_mask(dones: torch.Tensor, delta: int) -> torch.Tensor:
    """[T, N] bool: True where o_{t+δ} exists in the rollout and lies in the same episode as o_t.

    ``dones`` is [T, N] or [T, N, 1] (any dtype; nonzero = done). Valid iff t + δ <= T - 1 and
    no done in dones[t .. t+δ-1].
    """
    if delta < 0:
        raise ValueError(f"future_mask: delta must be >= 0, got {delta}")
    if dones.dim() == 3:
        dones = dones.squeeze(-1)
    T = dones.shape[0]
    valid = torch.zeros(dones.shape, dtype=torch.bool, device=dones.device)
    if delta >= T:
        return valid
    # C[k] = number of dones in steps 0..k-1, so dones in t..t+δ-1 = C[t+δ] - C[t].
    counts = torch.cat([torch.zeros_like(dones[:1], dtype=torch.long), (dones != 0).long().cumsum(0)], dim=0)
    valid[: T - delta] = (counts[delta:T] - counts[: T - delta]) == 0
    return valid


def gather_future(frames: torch.Tensor, delta: int) -> torch.Tensor:
    """[T, N, D] → [T, N, D] with out[t] = frames[t + δ]; the last δ steps (always masked) are 0."""
    out = torch.zeros_like(frames)
    if delta < frames.shape[0]:
        out[: frames.shape[0] - delta] = frames[delta:]
    return out


def future_index(flat_index: torch.Tensor, delta: int, num_envs: int) -> torch.Tensor:
    """Flat index (t·N + n) of o_{t+δ} for flat sample indices of a [T, N] rollout (no bounds check:
    use only where ``future_mask`` is True)."""
    return flat_index + delta * num_envs
