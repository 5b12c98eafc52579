# lunar_pronk (SPEC §4): the A1 pronking under lunar gravity. Fields of dhim.envs.config.EnvCfg
# (terrain, reward and sim2real come from their own groups; num_envs and seed from the top).
episode_length_s: 20.0
action_scale: 0.25              # q* = q_bar + 0.25 a (HIMLoco A1)
clip_actions: 100.0
default_joint_pos: [-0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5]   # q_bar: FR FL RR RL x hip thigh calf

sim:
  robot_xml: assets/a1/a1.xml
  timestep_s: 0.005
  decimation: 4                 # 50 Hz policy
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
  terrain_collision_classes: [trunk, thigh, calf, foot]
  terrain_friction: 0.8
  nconmax: null                 # null: sized from the model (see dhim/sim/simulator.py)
  njmax: null
  use_graph: true
  contact_dist_threshold_m: 0.002

commands:
  vx_range_mps: [0.0, 0.7]      # covers 0 and the paper's treadmill speeds 0.3 / 0.5 / 0.7
  vx_choices_mps: []            # e.g. [0.0, 0.3, 0.5, 0.7] to draw only those
  h_cmd_range_m: [0.5, 0.65]    # commanded apex CoM height (stance CoM 0.28 m)

obs:
  lin_vel_scale: 2.0
  ang_vel_scale: 0.25
  joint_pos_scale: 1.0
  joint_vel_scale: 0.05
  h_cmd_scale: 1.0
  noise: {enabled: true, level: 1.0, ang_vel: 0.2, gravity: 0.05, joint_pos: 0.01, joint_vel: 1.5}
  short_len: 6
  long_len: 15
  long_stride: 3
  scan_points: 9
  scan_spacing_m: 0.1
  clip: 100.0

termination:
  contact_classes: [trunk, thigh]
  tilt_limit_rad: 1.0
  max_speed_mps: 10.0   # faster = a physics blow-up (see TerminationCfg); may change on resume

domain_rand:
  friction_enabled: true
  friction_range: [0.5, 1.25]

spawn:
  xy_noise_m: 0.5
  random_yaw: true
  joint_noise_rad: 0.05
  height_offset_m: 0.01          # above the highest ground under the CoM and the four feet
  air_fraction: 0.25            # episodes that start at the apex of a jump to h_cmd (training only)

landing:
  min_air_steps: 5
  roll_pitch_tol_rad: 0.25
