# mjw_hfield_fix: {"applied": true, "matched_sources": "4.1.0", "mujoco_warp_version": "4.1.0", "reason": "_tri_affine_coord rebound at its 4 call sites in _tri_point_intersect, _epa_witness, _inflate, _inflate and _epa_witness measure a capsule from its lower end (sources of mujoco-warp 4.1.0)", "state": "applied"}
# (heightfield witness fix applied (mujoco-warp 4.1.0): _tri_affine_coord rebound at its 4 call sites in _tri_point_intersect, _epa_witness, _inflate, _inflate and _epa_witness measure a capsule from its lower end (sources of mujoco-warp 4.1.0))
task:
  episode_length_s: 20.0
  action_scale: 0.25
  clip_actions: 100.0
  default_joint_pos:
  - -0.1
  - 0.8
  - -1.5
  - 0.1
  - 0.8
  - -1.5
  - -0.1
  - 1.0
  - -1.5
  - 0.1
  - 1.0
  - -1.5
  sim:
    robot_xml: assets/a1/a1.xml
    timestep_s: 0.005
    decimation: 4
    kp: 40.0
    kd: 1.0
    torque_limit: 33.5
    gravity_mps2: 1.62
    cone: elliptic
    impratio: 100.0
    solver: newton
    iterations: 100
    ls_iterations: 50
    integrator: euler
    foot_condim: 6
    joint_frictionloss: true
    terrain_collision_classes:
    - trunk
    - thigh
    - calf
    - foot
    terrain_friction: 0.8
    hfield_surface_contacts: true
    nconmax: null
    njmax: null
    use_graph: true
    contact_dist_threshold_m: 0.002
  commands:
    vx_range_mps:
    - 0.0
    - 0.7
    vx_choices_mps: []
    h_cmd_range_m:
    - 0.5
    - 0.65
  obs:
    lin_vel_scale: 2.0
    ang_vel_scale: 0.25
    joint_pos_scale: 1.0
    joint_vel_scale: 0.05
    h_cmd_scale: 1.0
    noise:
      enabled: true
      level: 1.0
      ang_vel: 0.2
      gravity: 0.05
      joint_pos: 0.01
      joint_vel: 1.5
    short_len: 6
    long_len: 15
    long_stride: 3
    scan_points: 9
    scan_spacing_m: 0.1
    clip: 100.0
  termination:
    contact_classes:
    - trunk
    - thigh
    tilt_limit_rad: 1.0
    max_speed_mps: 10.0
  domain_rand:
    friction_enabled: true
    friction_range:
    - 0.5
    - 1.25
  spawn:
    xy_noise_m: 0.5
    random_yaw: true
    joint_noise_rad: 0.05
    height_offset_m: 0.01
    air_fraction: 0.25
  landing:
    min_air_steps: 5
    roll_pitch_tol_rad: 0.25
terrain:
  kind: curriculum
  num_rows: 10
  num_cols: 20
  patch_size_m: 8.0
  cell_size_m: 0.1
  border_m: 10.0
  proportions:
    pure_flat: 0.05
    flat: 0.1
    perlin_flat: 0.15
    smooth_slope: 0.1
    rough_slope: 0.1
    perlin_slope: 0.15
    discrete_obstacles: 0.1
    crater: 0.1
    perlin_crater: 0.15
  difficulty_min: 0.0
  difficulty_max: 1.0
  seed: 0
  edge_blend_m: 0.5
  platform_size_m: 2.0
  roughness_m:
  - 0.01
  - 0.06
  roughness_lattice_m: 0.2
  slope_deg:
  - 0.0
  - 20.0
  slope_down_prob: 0.5
  perlin_f0_per_patch: 10.0
  perlin_lacunarity: 2.0
  perlin_gain: 0.25
  perlin_octaves: 2
  perlin_z_scale_m:
  - 0.02
  - 0.12
  obstacle_height_m:
  - 0.05
  - 0.2
  obstacle_count:
  - 4
  - 30
  obstacle_side_min_m: 0.4
  obstacle_side_max_m: 1.2
  crater_rim_radius_m: 3.0
  crater_depth_m:
  - 0.05
  - 0.42
  crater_rim_height_m:
  - 0.01
  - 0.1
  crater_curvature:
  - 0.5
  - 3.0
  crater_rim_falloff_m: 0.35
  curriculum:
    max_init_level: 3
    promote_survival_frac: 0.9
    promote_landing_success: 0.8
    promote_min_jumps: 8
    demote_survival_frac: 0.5
    demote_landing_success: 0.5
reward:
  gated: true
  h_stance_m: null
  h_thr_m: null
  alpha: 0.5
  k_v: 4.0
  c_torque: 0.0001
  c_action_rate: 0.01
  c_joint_vel: 0.0
  delta_h_m: 0.04
  apex_sigma_m: 0.1
  k_z: 4.0
  w_f: 40
  w_h: 1.0
  scales:
    velocity: 1.0
    regularization: 1.0
    peak: 10.0
    apex: 2.0
    takeoff: 1.0
    flight: 1.0
    land: 1.0
    termination: 0.0
sim2real:
  name: dr_pd
  gravity:
    enabled: true
    range_mps2:
    - 0.68
    - 2.56
  disturbance:
    enabled: true
    probability: 0.5
    force_range_n:
    - 3.0
    - 11.8
    duration_range_s:
    - 0.02
    - 0.1
    on_takeoff: true
    on_landing: true
estimator:
  variant: dual
  obs_dim: 45
  short_len: 6
  long_len: 15
  long_input: full
  obs_normalization: true
  hidden_dims:
  - 128
  - 64
  latent_dim: 16
  target_hidden_dims:
  - 64
  activation: elu
  normalize_latent: true
  target_trainable: true
  tau: 0.2
  delta_short: 1
  delta_long: 6
  lambda_reg: 1.0
  lambda_short: 1.0
  lambda_long: 1.0
  infonce_max_batch: 4096
  learning_rate: 0.001
  num_epochs: 5
  num_mini_batches: 4
  max_grad_norm: 10.0
  future_obs_group: policy
  target_group: est_target
algo:
  num_steps_per_env: 24
  check_for_nan: true
  torch_compile_mode: null
  logger: tensorboard
  obs_groups:
    actor:
    - policy
    critic:
    - critic
  algorithm:
    class_name: dhim.algo.ppo:DHPPO
    learning_rate: 1.0e-05
    schedule: fixed
    desired_kl: 0.01
    clip_param: 0.2
    entropy_coef: 0.0
    value_loss_coef: 1.0
    use_clipped_value_loss: true
    gamma: 0.99
    lam: 0.95
    num_learning_epochs: 5
    num_mini_batches: 4
    max_grad_norm: 1.0
    optimizer: adam
    normalize_advantage_per_mini_batch: false
    use_mixed_precision: false
  actor:
    class_name: dhim.algo.actor:DHActorModel
    hidden_dims:
    - 512
    - 256
    - 128
    activation: elu
    obs_normalization: true
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 1.0
      std_type: scalar
    short_hist_group: short_hist
    long_hist_group: long_hist
  critic:
    class_name: MLPModel
    hidden_dims:
    - 512
    - 256
    - 128
    activation: elu
    obs_normalization: true
num_envs: 4096
max_iterations: 1500
seed: 1
device: auto
resume: null
init: docs/results/2026-12-22_h100_ft_flight/ftA/model_400.pt
init_std: null
init_freeze_actor: 20
init_hold_inputs: true
bc_coef: 10
bc_iterations: 0
bc_teacher: pronk_fwd
bc_push_weight: 4.0
save_interval: 25
log_dir: /tmp/ftD
time_limit_min: 9
allow_unfixed_hfield: false
