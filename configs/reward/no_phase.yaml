# Ablation (paper Table I, "w/o Phase Reward"): the terms of reward=phase applied without the
# phase gates, i.e. w_takeoff = w_flight = w_land = 1 at every step.
gated: false      # "w/o Phase Reward": the same terms, no gates (all stage terms active every step)
g_moon_mps2: 1.62
h_stance_m: 0.28
h_thr_m: 0.36
alpha: 0.5
w_v: 1.0            # velocity tracking exp(-k_v (v_x - v_x_cmd)^2)
k_v: 4.0
w_r: 1.0            # regularization: R_reg = c_torque |tau|^2 + c_action_rate |a_t - a_t-1|^2 + c_joint_vel |qdot|^2
c_torque: 1.0e-4
c_action_rate: 0.01
c_joint_vel: 0.0
w_peak: 10.0        # R_peak = 1[|max h - h_cmd| <= delta_h], once per jump; the paper gives no weight: 10 makes a
                    # hit jump outweigh its landing penalty (-v_z^2 over a few steps), else standing wins
delta_h_m: 0.04
k_z: 4.0            # R_takeoff = exp(-k_z (v_z - v_thr)^2)
w_f: 1.0            # R_flight = -w_f (roll^2 + pitch^2)
w_h: 1.0            # R_land = -v_z^2 - w_h max_i h_foot,i
takeoff_scale: 1.0
flight_scale: 1.0
land_scale: 1.0
termination: 0.0
