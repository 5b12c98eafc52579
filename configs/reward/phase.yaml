# The Phase-Adaptive Gated Reward (paper Sec. II-C). Fields of dhim.envs.config.RewardCfg.
# R = R_global + w_takeoff R_takeoff + w_flight (R_flight + R_apex) + w_land R_land, with
# G = 1[h <= h_thr], I_up = 1[v_z > v_thr], I_down = 1[v_z < -v_thr],
# v_thr = alpha sqrt(2 g_moon (h_cmd - h_stance)); w_takeoff = G I_up, w_flight = 1 - G, w_land = G I_down.
# R is computed as sum_name scales[name] * term_name: each term is a function registered by name in
# dhim/envs/rewards.py (TERMS, gates inside); `scales` holds the outer weights, the fields above it
# the coefficients inside the paper's formulas. A term not under `scales` is off (not computed, not logged);
# a name that is no registered term is an error.
# The paper gives the formulas, not the weights. Ours are chosen so that pronking at h_cmd is the
# best-paid behaviour, shown on scripted behaviours through the real env
# (python scripts/reward_check.py; tests/test_reward_behaviours.py): stand ~50/s, pronk ~96/s.
gated: true
# g_moon is the task's gravity (task.sim.gravity_mps2). h_stance and h_thr come from the MJCF
# (dhim.envs.config.derived_heights: 0.28 and 0.36 m for our A1); a number here overrides one.
h_stance_m: null    # CoM height in the stance keyframe, to the cm
h_thr_m: null       # CoM height with the legs fully extended (0.342) + 1 cm, rounded up to the cm
alpha: 0.5
k_v: 4.0            # velocity: exp(-k_v (v_x - v_x_cmd)^2)
c_torque: 1.0e-4    # regularization: -R_reg, R_reg = c_torque |tau|^2 + c_action_rate |a_t - a_t-1|^2 + c_joint_vel |qdot|^2
c_action_rate: 0.01
c_joint_vel: 0.0
delta_h_m: 0.04     # peak: R_peak = 1[|max h - h_cmd| <= delta_h], once per jump (paid when back near the ground)
apex_sigma_m: 0.1   # apex (ours): w_flight exp(-((apex - h_cmd)/apex_sigma)^2), apex = the flight's predicted apex
k_z: 4.0            # takeoff: w_takeoff R_takeoff, R_takeoff = exp(-k_z (v_z - v_thr)^2)
w_f: 4.0            # flight: w_flight R_flight, R_flight = -w_f (roll^2 + pitch^2): 4, so that rearing up (CoM above
                    # h_thr at pitch ~1 rad) costs more than the apex term pays, and a landing inside the 0.25 rad
                    # tolerance is worth it
w_h: 1.0            # land: w_land R_land, R_land = -v_z^2 - w_h max_i h_foot,i
scales:             # outer weight of each term (override: reward.scales.peak=20)
  velocity: 1.0       # the paper's w_v: at most 50 per second, the ceiling of any ground-bound behaviour
  regularization: 1.0 # the paper's w_r
  peak: 10.0          # the one-time R_peak indicator
  apex: 2.0           # ours, dense beside R_peak: a ~1 s flight at h_cmd earns ~100
  takeoff: 1.0        # stage terms: 1 = the paper's R_t
  flight: 1.0
  land: 1.0
  termination: 0.0    # paid on a failure (not on a time-out); the paper has none
