# rsl-rl-lib 5.5 runner dict (OnPolicyRunner's train_cfg), HIMLoco / legged_gym PPO values.
#
# The estimator config is NOT written here: the train script puts the chosen
# configs/estimator/<variant>.yaml into `actor.estimator` (its one place: DHPPO reads it from
# the actor) with dhim.algo.apply_estimator_cfg(runner_cfg, estimator_cfg), which also swaps the
# actor to rsl-rl's plain MLPModel for `estimator=none`.
#
# rsl-rl passes every key of `actor` (minus class_name) to the actor's constructor and every
# key of `algorithm` to the algorithm's; old pre-4.0 keys (`policy`, `empirical_normalization`)
# would be silently ignored, so none are used here.

num_steps_per_env: 24          # HIMLoco/legged_gym: 24 steps x 4096 envs per iteration
# The run length and the checkpoint interval are the top-level keys max_iterations and
# save_interval (configs/config.yaml), not keys of this group.
check_for_nan: true
torch_compile_mode: null
logger: tensorboard

obs_groups:
  actor: [policy]              # o_t (45); the histories are read by name by DHActorModel
  critic: [critic]             # privileged vector (asymmetric critic)

algorithm:
  class_name: dhim.algo.ppo:DHPPO
  # PPO (legged_gym / HIMLoco defaults)
  learning_rate: 1.0e-3
  schedule: adaptive           # KL-adaptive lr ...
  desired_kl: 0.01             # ... towards this KL per update
  clip_param: 0.2
  entropy_coef: 0.01
  value_loss_coef: 1.0
  use_clipped_value_loss: true
  gamma: 0.99
  lam: 0.95
  num_learning_epochs: 5
  num_mini_batches: 4          # 4096 x 24 / 4 = 24576 samples per minibatch
  max_grad_norm: 1.0
  optimizer: adam
  normalize_advantage_per_mini_batch: false
  use_mixed_precision: false
  # kl_log_samples (DHPPO, default 4096 in code): rollout samples the logged kl_ppo/kl_estimator
  # average over; set with +algo.algorithm.kl_log_samples=N
  # (no estimator here: DHPPO reads the actor's)

actor:
  class_name: dhim.algo.actor:DHActorModel   # apply_estimator_cfg makes it MLPModel for `none`
  hidden_dims: [512, 256, 128]               # HIMLoco actor
  activation: elu
  # Deviation from legged_gym/HIMLoco (which feed pre-scaled obs unnormalized): a running
  # normalizer on o_t costs nothing and makes the policy independent of the env's obs scales.
  obs_normalization: true
  distribution_cfg:
    class_name: GaussianDistribution         # rsl_rl.modules.distribution
    init_std: 1.0
    std_type: scalar
  short_hist_group: short_hist               # (N, 6*45), oldest -> newest
  long_hist_group: long_hist                 # (N, 15*45), o_{t-42}, o_{t-39}, ..., o_t
  # estimator: <- filled in by apply_estimator_cfg from configs/estimator/<variant>.yaml

critic:
  class_name: MLPModel
  hidden_dims: [512, 256, 128]
  activation: elu
  # The privileged vector mixes units (velocities, heights in m, gravity in m/s^2, forces in N,
  # friction, a height scan): normalize it rather than hand-tuning per-term scales.
  obs_normalization: true
