# Dual-Horizon Hybrid Internal Model (ours, paper Sec. II-B). Fields of dhim.estimator.EstimatorCfg;
# the docstring of dhim/estimator/config.py justifies every default the paper leaves open.
# The base of the short_only / long_only ablations (each is this file plus its difference).
# Copied into the runner dict's actor.estimator by dhim.algo.apply_estimator_cfg (the
# algorithm reads it from the actor).
variant: dual          # f_s -> v_z, h_s ; f_l -> v_x, v_y, h, h_l
obs_dim: 45
short_len: ${task.obs.short_len}   # H_s = o_{t-5..t}: the env's history, never a second value
long_len: ${task.obs.long_len}     # H_l = o_{t-42}, o_{t-39}, ..., o_t (every task.obs.long_stride-th step)
long_input: full       # full: 15 x 45 = 675 inputs; reduced: 15 x 18 (o[3:21]) = 270, the paper's figure
obs_normalization: true   # running per-feature frame statistics (shared by all frames and phi)
hidden_dims: [128, 64]    # [in, 128, 64, out] (paper)
latent_dim: 16            # h_s, h_l, phi(o)
target_hidden_dims: [64]  # phi: [45, 64, 16]
activation: elu
normalize_latent: true    # the actor sees h_b / |h_b| (cosine InfoNCE leaves the norm free)
target_trainable: true    # phi trained jointly; batch negatives prevent collapse
tau: 0.2                  # InfoNCE temperature (cosine similarity)
delta_short: 1            # delta_s
delta_long: 6             # delta_l = Delta (0.12 s)
lambda_reg: 1.0
lambda_short: 1.0
lambda_long: 1.0
infonce_max_batch: 4096   # bound on each B x B logit matrix (random subset of valid samples)
learning_rate: 1.0e-3     # own Adam, not KL-adapted (HIMLoco's estimator lr)
num_epochs: 5             # 5 x 4 estimator steps per iteration = one per PPO minibatch (as HIMLoco)
num_mini_batches: 4
max_grad_norm: 10.0       # HIMLoco's estimator clipping
future_obs_group: policy  # single frames o_t: phi's input at t + delta
target_group: est_target  # ground truth [v_x, v_y, v_z, h]
