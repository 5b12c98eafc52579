"""The actor π(a | o_t, z_t): rsl-rl's ``MLPModel`` fed with the dual-horizon estimator's output.

Selected in the runner dict by ``actor.class_name: "dhim.algo.actor:DHActorModel"``; rsl-rl
passes the remaining ``actor`` keys (``estimator`` among them) to the constructor.
"""

from __future__ import annotations

import copy
import math
import warnings

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import HiddenState
from tensordict import TensorDict

from dhim.estimator import DualHorizonEstimator, EstimatorCfg, z_dim_of
from dhim.utils.config import ConfigError, from_dict


def set_action_std(actor, std: float) -> None:
    """Set the Gaussian's std of an rsl-rl actor to ``std`` (action units, every action)."""
    dist = actor.distribution
    if getattr(dist, "std_type", "scalar") == "log":
        dist.log_std_param.data.fill_(math.log(std))
    else:
        dist.std_param.data.fill_(std)


def action_std(actor) -> float:
    """The mean std of an rsl-rl actor's Gaussian."""
    dist = actor.distribution
    if getattr(dist, "std_type", "scalar") == "log":
        return float(dist.log_std_param.detach().exp().mean())
    return float(dist.std_param.detach().mean())


class DHActorModel(MLPModel):
    """MLP actor whose input is [normalize(o_t), z_t.detach()].

    o_t is the ``obs_groups[obs_set]`` groups (``["policy"]``), normalized by rsl-rl's empirical
    normalizer if ``obs_normalization``. z_t = [v̂_x, v̂_y, v̂_z, ĥ, h_s, h_l] comes from
    ``self.estimator`` applied to the ``short_hist_group`` / ``long_hist_group`` groups of the
    same TensorDict, under ``torch.no_grad()``: no PPO gradient reaches the estimator (as in
    HIM); the estimator is trained by :class:`dhim.algo.ppo.DHPPO` with its own optimizer.

    ``update_normalization`` (called by PPO) updates only the o_t normalizer: the estimator's
    frame statistics belong to the estimator's own update (``DHPPO.update_estimator``), so a
    PPO step leaves the estimator exactly as it was.

    ``self.last_estimates`` holds the (B, 4) estimates [v_x, v_y, v_z, h] of the latest forward
    pass, for evaluation code (estimator-vs-truth plots, MSE tables).
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        estimator: dict | EstimatorCfg | None = None,
        short_hist_group: str = "short_hist",
        long_hist_group: str = "long_hist",
    ) -> None:
        cfg = estimator if isinstance(estimator, EstimatorCfg) else from_dict(EstimatorCfg, estimator, "actor.estimator")
        if not cfg.enabled:
            raise ConfigError(
                "actor.estimator.variant: 'none' means plain PPO — use actor.class_name 'MLPModel' "
                "(dhim.algo.apply_estimator_cfg does this)"
            )
        for group in (short_hist_group, long_hist_group, cfg.future_obs_group):
            if group not in obs.keys():
                raise ConfigError(f"actor: observation group {group!r} is not in the env's observations {list(obs.keys())}")
        # Read by _get_latent_dim() inside MLPModel.__init__, before the MLP is built.
        self._z_dim = z_dim_of(cfg)
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        self.estimator_cfg = cfg
        self.short_hist_group = short_hist_group
        self.long_hist_group = long_hist_group
        self.estimator = DualHorizonEstimator(cfg)
        self._check_group_dims(obs)
        self.last_estimates: torch.Tensor | None = None

    def _check_group_dims(self, obs: TensorDict) -> None:
        cfg = self.estimator_cfg
        expected = {
            self.short_hist_group: cfg.short_len * cfg.obs_dim,
            self.long_hist_group: cfg.long_len * cfg.obs_dim,
            cfg.future_obs_group: cfg.obs_dim,
        }
        for group, dim in expected.items():
            if obs[group].shape[-1] != dim:
                raise ConfigError(
                    f"actor.estimator: group {group!r} has {obs[group].shape[-1]} features, the config expects {dim}"
                )

    def _get_latent_dim(self) -> int:
        return self.obs_dim + self._z_dim

    @property
    def z_dim(self) -> int:
        return self._z_dim

    def estimate(self, obs: TensorDict) -> tuple[torch.Tensor, torch.Tensor]:
        """(estimates (B, 4), z (B, z_dim)) for a batch of observations, without gradient."""
        with torch.no_grad():
            return self.estimator(obs[self.short_hist_group], obs[self.long_hist_group])

    def observed(self, obs: TensorDict) -> torch.Tensor:
        """normalize(o_t): the MLP's input without z_t."""
        return super().get_latent(obs)

    def z_with_latent_grad(self, short_hist: torch.Tensor, long_hist: torch.Tensor) -> torch.Tensor:
        """z_t with the gradient of its latents h_s, h_l (its estimates detached), for an imitation's
        behaviour loss that trains the latents (imitation.estimator_behavior_lr); PPO never calls it."""
        estimates, z = self.estimator(short_hist, long_hist)
        k = estimates.shape[-1]
        return torch.cat([z[:, :k].detach(), z[:, k:]], dim=-1)

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        """[normalize(o_t), z_t] — z_t computed without gradient."""
        o = super().get_latent(obs, masks, hidden_state)
        estimates, z = self.estimate(obs)
        self.last_estimates = estimates
        return torch.cat([o, z], dim=-1)

    # --- export ---------------------------------------------------------------------------------
    def as_onnx(self, verbose: bool = False) -> nn.Module:
        """(obs, short_hist, long_hist) → (actions (deterministic), estimates)."""
        return _ExportDHPolicy(self, verbose)

    def as_jit(self) -> nn.Module:
        """A traced TorchScript module with the same signature as ``as_onnx`` (rsl-rl's
        ``export_policy_to_jit`` scripts it; scripting a traced module returns it unchanged)."""
        module = _ExportDHPolicy(self, verbose=False).eval()
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore", torch.jit.TracerWarning)  # the static shape checks
            warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript: kept for rsl-rl's JIT export
            traced = torch.jit.trace(module, module.get_dummy_inputs(), check_trace=False)
        return traced


class _ExportDHPolicy(nn.Module):
    """Deterministic policy for export: a copy of the normalizer, the estimator and the MLP."""

    is_recurrent: bool = False

    def __init__(self, model: DHActorModel, verbose: bool = False) -> None:
        super().__init__()
        self.verbose = verbose
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.estimator = copy.deepcopy(model.estimator)
        self.mlp = copy.deepcopy(model.mlp)
        if model.distribution is not None:
            self.deterministic_output = model.distribution.as_deterministic_output_module()
        else:
            self.deterministic_output = nn.Identity()
        cfg = model.estimator_cfg
        self.input_sizes = (model.obs_dim, cfg.short_len * cfg.obs_dim, cfg.long_len * cfg.obs_dim)

    def forward(
        self, obs: torch.Tensor, short_hist: torch.Tensor, long_hist: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        estimates, z = self.estimator(short_hist, long_hist)
        x = torch.cat([self.obs_normalizer(obs), z], dim=-1)
        return self.deterministic_output(self.mlp(x)), estimates

    def get_dummy_inputs(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return tuple(torch.zeros(1, n) for n in self.input_sizes)  # type: ignore[return-value]

    @property
    def input_names(self) -> list[str]:
        return ["obs", "short_hist", "long_hist"]

    @property
    def output_names(self) -> list[str]:
        return ["actions", "estimates"]
