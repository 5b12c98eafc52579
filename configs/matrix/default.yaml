# The emulated MATRIX testbed (paper Sec. III, IV-D; SPEC §7). Fields of
# dhim.matrix.config.MatrixCfg, where each value is justified. Override from the CLI with
# scripts/matrix_eval.py --set suspension.pulley_friction_n=0 ...

suspension:                       # cable from the trunk harness over a 2:1 pulley to a counterweight
  target_gravity_mps2: null       # null: the policy's task gravity (task.sim.gravity_mps2, the Moon's 1.62)
  earth_gravity_mps2: 9.81        # the lab
  counterweight_kg: null          # null: m (1 - g/g_earth) / 2 for the MJCF's mass (12.45 kg -> 5.20 kg)
  pulley_height_m: 2.5            # ceiling pulley above the belt surface
  counterweight_offset_y_m: 1.0   # the counterweight hangs beside the platform
  counterweight_rest_height_m: 1.25
  counterweight_travel_m: 1.1     # +- travel before the end stops
  harness_pos: [0.0, 0.0, 0.06]   # on top of the trunk (trunk frame)
  cable_timeconst_s: 0.02         # cable elasticity: tendon-limit softness (solref)
  cable_dampratio: 1.0
  pulley_friction_n: 1.5          # dry friction on the counterweight branch (~3 % of the 51 N tension)
  pulley_inertia_kg: 0.1          # sheave inertia referred to the counterweight

platform:                         # roll/pitch motion platform with a treadmill on top
  max_tilt_deg: 25.0
  max_rate_dps: 60.0
  deck_length_m: 2.0              # usable belt; leaving it ends the trial
  deck_width_m: 0.8
  belt_thickness_m: 0.04
  belt_wrap_m: 1.0                # the belt box extends this far beyond the deck (endless-belt wrap)
  belt_inertia_kg: 1000.0         # heavy belt = ideal speed servo (re-set every policy step)
  belt_friction: null             # null: the sim's terrain_friction

treadmill:
  mode: fixed                     # fixed: belt at the trial speed (the paper's protocol) | twin: follows the avatar
  time_constant_s: 0.5            # twin mode: avatar velocity low-pass
  centering_gain: 0.5             # twin mode: 1/s, pulls the robot back to the deck centre
  max_speed_mps: 1.5

twin:                             # F/B/L/R rays around the footprint centre
  ray_dx_m: 0.3
  ray_dy_m: 0.2

protocol:                         # paper Sec. IV-D
  speeds_mps: [0.3, 0.5, 0.7]
  scenes: [mare_plains, uneven_ground, hilly, crater]
  table2_scene: mare_plains
  trials: 10
  duration_s: 20.0
  h_cmd_m: null                   # null: the middle of the checkpoint's training range
  start_rows: [0, 1]
  start_xy_noise_m: 1.0
  start_yaw_noise_deg: 0.0
  obs_noise: true
  seed: 0
