"""Dual-Horizon Hybrid Internal Model: encoders, target encoder and losses (pure torch)."""

from dhim.estimator.config import ESTIMATE_NAMES, REDUCED_FRAME_SLICE, VARIANTS, EstimatorCfg
from dhim.estimator.losses import (
    future_index,
    future_mask,
    gather_future,
    info_nce,
    info_nce_masked,
    per_estimate_mse,
    regression_loss,
)
from dhim.estimator.model import DualHorizonEstimator, z_dim_of

__all__ = [
    "ESTIMATE_NAMES",
    "REDUCED_FRAME_SLICE",
    "VARIANTS",
    "DualHorizonEstimator",
    "EstimatorCfg",
    "future_index",
    "future_mask",
    "gather_future",
    "info_nce",
    "info_nce_masked",
    "per_estimate_mse",
    "regression_loss",
    "z_dim_of",
]
