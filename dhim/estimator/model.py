"""The Dual-Horizon Hybrid Internal Model's networks (paper Sec. II-B, SPEC §5).

``DualHorizonEstimator`` owns the encoders, the one-frame target encoder φ and the running
per-feature frame statistics. It knows nothing of rsl-rl or the env: inputs are flat history
tensors, frames oldest → newest, each frame the 45-d o_t.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F
from rsl_rl.modules import MLP, EmpiricalNormalization

from dhim.estimator.config import ESTIMATE_NAMES, REDUCED_FRAME_SLICE, EstimatorCfg
from dhim.estimator.losses import info_nce_masked, per_estimate_mse, regression_loss
from dhim.utils.config import ConfigError, from_dict


class DualHorizonEstimator(nn.Module):
    """f_s over H_s, f_l over H_l, and φ over one frame.

    Variants (``cfg.variant``):

    - ``dual``: f_s: [270, 128, 64, 1+16] → v̂_z, h_s; f_l: [675 | 270, 128, 64, 3+16] →
      v̂_x, v̂_y, ĥ, h_l; z = [v̂_x, v̂_y, v̂_z, ĥ, h_s, h_l] (36).
    - ``short_only``: f_s: [270, 128, 64, 4+16] → all four estimates and h_s; z (20).
    - ``long_only``: f_l: [675 | 270, 128, 64, 4+16] → all four estimates and h_l; z (20).

    ``forward`` returns ``(estimates (B, 4) [v_x, v_y, v_z, h], z (B, z_dim))``. The latents in
    z are unit-normalized if ``cfg.normalize_latent``; ``encode`` returns them raw, for the
    losses.
    """

    def __init__(self, cfg: EstimatorCfg | dict) -> None:
        super().__init__()
        cfg = from_dict(EstimatorCfg, cfg) if isinstance(cfg, dict) else cfg
        if not cfg.enabled:
            raise ConfigError("estimator.variant: 'none' has no estimator (the actor is a plain MLPModel)")
        self.cfg = cfg
        self.branches: tuple[str, ...] = cfg.branches
        self.frame_normalizer: nn.Module = (
            EmpiricalNormalization(cfg.obs_dim) if cfg.obs_normalization else nn.Identity()
        )
        n_est = len(ESTIMATE_NAMES)
        if cfg.variant == "dual":
            n_short, n_long = 1, n_est - 1  # v̂_z | v̂_x, v̂_y, ĥ
        else:
            n_short, n_long = n_est, n_est
        self.short_encoder = (
            MLP(cfg.short_input_dim, n_short + cfg.latent_dim, cfg.hidden_dims, cfg.activation)
            if "short" in self.branches
            else None
        )
        self.long_encoder = (
            MLP(cfg.long_input_dim, n_long + cfg.latent_dim, cfg.hidden_dims, cfg.activation)
            if "long" in self.branches
            else None
        )
        self.target_encoder = MLP(cfg.obs_dim, cfg.latent_dim, cfg.target_hidden_dims, cfg.activation)
        if not cfg.target_trainable:
            self.target_encoder.requires_grad_(False)
        self.z_dim = z_dim_of(cfg)

    # --- inputs -------------------------------------------------------------------------------
    def _frames(self, hist: torch.Tensor, length: int) -> torch.Tensor:
        """(B, L·F) → normalized (B, L, F)."""
        if hist.shape[-1] != length * self.cfg.obs_dim:
            raise ValueError(
                f"history has {hist.shape[-1]} features, expected {length} frames × {self.cfg.obs_dim}"
            )
        return self.frame_normalizer(hist.unflatten(-1, (length, self.cfg.obs_dim)))

    def _short_input(self, short_hist: torch.Tensor) -> torch.Tensor:
        return self._frames(short_hist, self.cfg.short_len).flatten(-2)

    def _long_input(self, long_hist: torch.Tensor) -> torch.Tensor:
        frames = self._frames(long_hist, self.cfg.long_len)
        if self.cfg.long_input == "reduced":
            lo, hi = REDUCED_FRAME_SLICE
            frames = frames[..., lo:hi]
        return frames.flatten(-2)

    # --- networks -----------------------------------------------------------------------------
    def encode(self, short_hist: torch.Tensor, long_hist: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Explicit estimates (B, 4) [v_x, v_y, v_z, h] and the raw per-branch latents
        ``{"short": h_s, "long": h_l}`` (only the branches of the variant)."""
        n_est = len(ESTIMATE_NAMES)
        latents: dict[str, torch.Tensor] = {}
        if self.cfg.variant == "dual":
            s = self.short_encoder(self._short_input(short_hist))
            lg = self.long_encoder(self._long_input(long_hist))
            estimates = torch.cat([lg[..., 0:2], s[..., 0:1], lg[..., 2:3]], dim=-1)
            latents["short"] = s[..., 1:]
            latents["long"] = lg[..., n_est - 1 :]
        elif self.cfg.variant == "short_only":
            s = self.short_encoder(self._short_input(short_hist))
            estimates, latents["short"] = s[..., :n_est], s[..., n_est:]
        else:  # long_only
            lg = self.long_encoder(self._long_input(long_hist))
            estimates, latents["long"] = lg[..., :n_est], lg[..., n_est:]
        return estimates, latents

    def forward(self, short_hist: torch.Tensor, long_hist: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(estimates (B, 4), z (B, z_dim)) with z = [estimates, h_s?, h_l?]."""
        estimates, latents = self.encode(short_hist, long_hist)
        parts = [estimates]
        for branch in self.branches:
            h = latents[branch]
            parts.append(F.normalize(h, dim=-1) if self.cfg.normalize_latent else h)
        return estimates, torch.cat(parts, dim=-1)

    def target(self, frames: torch.Tensor) -> torch.Tensor:
        """φ(o): (B, obs_dim) → (B, latent_dim)."""
        return self.target_encoder(self.frame_normalizer(frames))

    @torch.no_grad()
    def update_normalization(self, frames: torch.Tensor) -> None:
        """Update the per-feature frame statistics from (M, obs_dim) frames (train mode only)."""
        if self.cfg.obs_normalization:
            self.frame_normalizer.update(frames.reshape(-1, self.cfg.obs_dim))

    # --- losses -------------------------------------------------------------------------------
    def losses(
        self,
        short_hist: torch.Tensor,
        long_hist: torch.Tensor,
        est_target: torch.Tensor,
        futures: dict[str, tuple[torch.Tensor, torch.Tensor]],
        generator: torch.Generator | None = None,
    ) -> dict[str, torch.Tensor]:
        """L_DH on one minibatch.

        Args:
            short_hist, long_hist: (B, ·) histories.
            est_target: (B, 4) ground truth [v_x, v_y, v_z, h].
            futures: per branch, ``(future_frames (B, obs_dim), valid (B,) bool)``: o_{t+δ_b}
                and whether it exists within the episode; invalid rows are left out of InfoNCE.
            generator: RNG for the InfoNCE sub-sample (only used when more than
                ``cfg.infonce_max_batch`` rows are valid).

        Returns:
            ``reg``, ``nce_<branch>`` per branch, ``total`` (weighted), ``mse`` (4,) and
            ``nce_<branch>_samples`` (rows that entered InfoNCE) — all tensors.
        """
        cfg = self.cfg
        estimates, latents = self.encode(short_hist, long_hist)
        out: dict[str, torch.Tensor] = {}
        out["reg"] = regression_loss(estimates, est_target)
        out["mse"] = per_estimate_mse(estimates.detach(), est_target)
        total = cfg.lambda_reg * out["reg"]
        batch = estimates.shape[0]
        keep = min(batch, cfg.infonce_max_batch)
        for branch in self.branches:
            frames, valid = futures[branch]
            if keep < batch:
                # a uniformly random subset of `keep` valid rows, with a fixed shape: random keys,
                # invalid rows' keys above every valid one's, the `keep` smallest (when fewer rows
                # are valid, all of them plus invalid ones that the mask then leaves out)
                keys = torch.rand(batch, device=valid.device, generator=generator).masked_fill(~valid, 2.0)
                rows = keys.topk(keep, largest=False, sorted=False).indices
                lat, tgt, ok = latents[branch][rows], frames[rows], valid[rows]
            else:
                lat, tgt, ok = latents[branch], frames, valid
            nce = info_nce_masked(lat, self.target(tgt), ok, cfg.tau)
            out[f"nce_{branch}"] = nce
            out[f"nce_{branch}_samples"] = ok.sum().to(estimates.dtype)
            total = total + cfg.lambda_nce(branch) * nce
        out["total"] = total
        return out


def z_dim_of(cfg: EstimatorCfg) -> int:
    """Width of z for a config: 4 estimates + one latent per branch (0 for ``none``)."""
    if not cfg.enabled:
        return 0
    return len(ESTIMATE_NAMES) + cfg.latent_dim * len(cfg.branches)
