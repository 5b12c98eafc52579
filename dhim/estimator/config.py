"""Configuration of the Dual-Horizon Hybrid Internal Model (SPEC §5, paper Sec. II-B).

One ``EstimatorCfg`` describes both the networks (read by the actor model that owns them) and
their training (read by :class:`dhim.algo.ppo.DHPPO`, from the actor). The train script puts the
chosen estimator (these defaults, plus ``configs/estimator/<variant>.yaml``'s differences) into
``actor.estimator`` of the rsl-rl runner dict (see :func:`dhim.algo.apply_estimator_cfg`), its one
place. Its history lengths ``short_len`` /
``long_len`` are interpolated from the env's ``task.obs`` in the YAML, so they cannot disagree.

Defaults that the paper leaves open, and why:

- ``tau = 0.2``: cosine similarities lie in [-1, 1], so 1/τ sets the logit range. The negatives
  of a minibatch include near-duplicates of the positive (neighbouring steps of the same env,
  envs in the same state); a small τ (0.05–0.1, SimCLR/CLIP) punishes those hard, a large one
  (≥ 0.5) gives a weak signal. 0.2 is also HIMLoco's SwAV temperature.
- ``lambda_reg = lambda_short = lambda_long = 1``: HIMLoco sums its estimation and contrastive
  losses with unit weights. Regression targets are in SI units (|v| ≲ 2 m/s, h ≈ 0.3 m), so
  L_reg is O(0.1–1) once learning starts, and InfoNCE is ≤ log(batch) ≈ 8: neither swamps the
  other for long.
- ``learning_rate = 1e-3``, ``max_grad_norm = 10``: HIMLoco's estimator values (own Adam,
  clipping at 10). Unlike PPO's, this lr is not KL-adapted.
- ``num_epochs = 5``, ``num_mini_batches = 4``: HIMLoco trains the estimator once per PPO
  minibatch, i.e. PPO's 5 × 4 passes over the rollout; we keep that count.
- ``target_trainable = True``: φ is trained jointly with the encoders (as HIM's target encoder
  is). The batch negatives of InfoNCE prevent the collapse that a jointly-trained target would
  otherwise allow; ``False`` keeps φ a fixed random projection.
- ``obs_normalization = True``: every frame is normalized by running per-feature statistics of
  o_t (shared by all frames of both windows and by φ's input), updated once per PPO update like
  rsl-rl's own normalizers. This keeps the 675-input MLP conditioned whatever the env's obs
  scales are. The statistics are part of the actor's state_dict, hence of checkpoints and ONNX.
- ``normalize_latent = True``: InfoNCE with cosine similarity fixes only the direction of h_b;
  its norm is free to drift. The actor therefore receives h_b / ‖h_b‖ (HIMLoco does the same).
- ``infonce_max_batch = 4096``: the per-branch logit matrix is at most 4096² floats (64 MiB,
  about 3× that with the softmax and its gradient); a PPO minibatch of 4096 envs × 24 steps / 4
  holds 24576 samples, so InfoNCE uses a uniformly random subset of the valid ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from dhim.envs.config import ObsCfg
from dhim.envs.obs_layout import OBS_DIM, obs_slice
from dhim.utils.config import ConfigError

#: Order of the explicit estimates everywhere in dhim (estimator output, ``est_target``, logs).
ESTIMATE_NAMES: tuple[str, ...] = ("vx", "vy", "vz", "h")

#: The features of a frame kept by ``long_input: reduced``: o_t[3:21] = base angular velocity
#: (3), projected gravity (3), joint positions (12) — 18 per frame, 15 × 18 = 270 inputs
#: (from the table of o_t, dhim.envs.obs_layout).
_REDUCED = obs_slice("ang_vel", "joint_pos")
REDUCED_FRAME_SLICE: tuple[int, int] = (_REDUCED.start, _REDUCED.stop)

VARIANTS = ("dual", "short_only", "long_only", "none")


@dataclass
class EstimatorCfg:
    """Dual-horizon estimator: networks, losses and their optimizer."""

    variant: Literal["dual", "short_only", "long_only", "none"] = "dual"
    """``dual`` (ours): f_s → v̂_z, h_s and f_l → v̂_x, v̂_y, ĥ, h_l. ``short_only``: one short
    encoder estimates all four (+ h_s). ``long_only``: one long encoder (+ h_l). ``none``:
    plain PPO, the actor is rsl-rl's ``MLPModel`` and nothing below is used."""

    # --- inputs -----------------------------------------------------------------------------
    obs_dim: int = OBS_DIM
    """Size of one frame o_t."""
    short_len: int = ObsCfg.short_len
    """Frames in H_s = o_{t-5..t}: the env's (task.obs.short_len; configs/estimator/dual.yaml
    interpolates it, so an override of the task's reaches the estimator)."""
    long_len: int = ObsCfg.long_len
    """Frames in H_l = o_{t-42}, o_{t-39}, …, o_t: the env's (task.obs.long_len)."""
    long_input: Literal["full", "reduced"] = "full"
    """``full``: f_l sees all 45 features of each frame (675 inputs). ``reduced``: 18 per frame
    (angular velocity, projected gravity, joint positions: o[3:21]), 270 inputs as the paper's
    [270, 128, 64, 19] reads."""
    obs_normalization: bool = True
    """Normalize every frame (and φ's input) by running per-feature statistics of o_t."""

    # --- networks ---------------------------------------------------------------------------
    hidden_dims: list[int] = field(default_factory=lambda: [128, 64])
    """Hidden layers of f_s and f_l (paper: [·, 128, 64, ·])."""
    latent_dim: int = 16
    """Size of h_s and h_l, and of φ's output."""
    target_hidden_dims: list[int] = field(default_factory=lambda: [64])
    """Hidden layers of the one-frame target encoder φ: [45, 64, 16]."""
    activation: str = "elu"
    normalize_latent: bool = True
    """Feed h_b / ‖h_b‖ to the actor (the contrastive loss is scale-free)."""
    target_trainable: bool = True
    """Train φ jointly with the encoders (False: φ stays a fixed random projection)."""

    # --- losses -----------------------------------------------------------------------------
    tau: float = 0.2
    """InfoNCE temperature on cosine similarity."""
    delta_short: int = 1
    """δ_s: the short branch's positive is φ(o_{t+1})."""
    delta_long: int = 6
    """δ_l = Δ: the long branch's positive is φ(o_{t+6}) (0.12 s at 50 Hz)."""
    lambda_reg: float = 1.0
    lambda_short: float = 1.0
    lambda_long: float = 1.0
    infonce_max_batch: int = 4096
    """Upper bound on the samples entering one InfoNCE logit matrix (B × B)."""

    # --- its own optimization, on the rollout, before PPO's ---------------------------------
    learning_rate: float = 1.0e-3
    num_epochs: int = 5
    num_mini_batches: int = 4
    max_grad_norm: float = 10.0

    # --- observation groups of the env's TensorDict -----------------------------------------
    future_obs_group: str = "policy"
    """Group holding single frames o_t: φ's input (at t + δ) and the source of the frame
    normalization statistics."""
    target_group: str = "est_target"
    """Group holding the ground truth [v_x, v_y, v_z (base frame, m/s), h (m)]."""

    # -----------------------------------------------------------------------------------------
    @property
    def enabled(self) -> bool:
        return self.variant != "none"

    @property
    def branches(self) -> tuple[str, ...]:
        """Encoders present: a subset of ("short", "long"), in that order."""
        return {"dual": ("short", "long"), "short_only": ("short",), "long_only": ("long",), "none": ()}[
            self.variant
        ]

    def delta(self, branch: str) -> int:
        return self.delta_short if branch == "short" else self.delta_long

    def lambda_nce(self, branch: str) -> float:
        return self.lambda_short if branch == "short" else self.lambda_long

    @property
    def short_input_dim(self) -> int:
        return self.short_len * self.obs_dim

    @property
    def long_frame_dim(self) -> int:
        lo, hi = REDUCED_FRAME_SLICE
        return self.obs_dim if self.long_input == "full" else hi - lo

    @property
    def long_input_dim(self) -> int:
        return self.long_len * self.long_frame_dim

    def validate(self, path: str = "") -> None:
        """Range checks; raise ConfigError naming the key."""

        def key(name: str) -> str:
            return f"{path}.{name}" if path else name

        for name in ("obs_dim", "short_len", "long_len", "latent_dim", "num_epochs", "num_mini_batches"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{key(name)}: must be >= 1, got {getattr(self, name)}")
        for name in ("delta_short", "delta_long"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{key(name)}: a future offset must be >= 1, got {getattr(self, name)}")
        if self.infonce_max_batch < 2:
            raise ConfigError(f"{key('infonce_max_batch')}: InfoNCE needs >= 2 samples, got {self.infonce_max_batch}")
        if not self.tau > 0.0:
            raise ConfigError(f"{key('tau')}: the temperature must be > 0, got {self.tau}")
        if not self.learning_rate > 0.0:
            raise ConfigError(f"{key('learning_rate')}: must be > 0, got {self.learning_rate}")
        if not self.max_grad_norm > 0.0:
            raise ConfigError(f"{key('max_grad_norm')}: must be > 0, got {self.max_grad_norm}")
        for name in ("lambda_reg", "lambda_short", "lambda_long"):
            if getattr(self, name) < 0.0:
                raise ConfigError(f"{key(name)}: a loss weight must be >= 0, got {getattr(self, name)}")
        if not self.hidden_dims or any(d < 1 for d in self.hidden_dims):
            raise ConfigError(f"{key('hidden_dims')}: needs >= 1 positive layer size, got {self.hidden_dims}")
        if not self.target_hidden_dims or any(d < 1 for d in self.target_hidden_dims):
            raise ConfigError(
                f"{key('target_hidden_dims')}: needs >= 1 positive layer size, got {self.target_hidden_dims}"
            )
        if self.long_input == "reduced" and self.obs_dim < REDUCED_FRAME_SLICE[1]:
            raise ConfigError(
                f"{key('long_input')}: 'reduced' keeps o[{REDUCED_FRAME_SLICE[0]}:{REDUCED_FRAME_SLICE[1]}], "
                f"but obs_dim is {self.obs_dim}"
            )
        from rsl_rl.utils import resolve_nn_activation

        try:
            resolve_nn_activation(self.activation)
        except ValueError as e:
            raise ConfigError(f"{key('activation')}: {e}") from None
