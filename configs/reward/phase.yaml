# The Phase-Adaptive Gated Reward (paper Sec. II-C): the defaults of dhim.envs.config.RewardCfg
# (the schema, where each coefficient and weight is justified); this file holds only what differs
# from them: nothing.
# R = R_global + w_takeoff R_takeoff + w_flight (R_flight + R_apex) + w_land R_land, with
# G = 1[h <= h_thr], I_up = 1[v_z > v_thr], I_down = 1[v_z < -v_thr],
# v_thr = alpha sqrt(2 g_moon (h_cmd - h_stance)); w_takeoff = G I_up, w_flight = 1 - G, w_land = G I_down.
# R is computed as sum_name scales[name] * term_name: each term is a function registered by name in
# dhim/envs/rewards.py (TERMS, gates inside); `scales` holds the outer weights, the other fields
# the coefficients inside the paper's formulas. A term not under `scales` is off (not computed, not
# logged); a name that is no registered term is an error. Override: reward.scales.peak=20 reward.k_v=2
# The paper gives the formulas, not the weights. Ours are chosen so that pronking at h_cmd is the
# best-paid behaviour, shown on scripted behaviours through the real env
# (python scripts/reward_check.py; tests/test_reward_behaviours.py): stand ~50/s, pronk ~96/s.
# g_moon is the task's gravity (task.sim.gravity_mps2); h_stance and h_thr come from the MJCF
# (dhim.envs.config.derived_heights: 0.28 and 0.36 m for our A1) unless set (h_stance_m, h_thr_m).
defaults:
  - /schema/reward@_here_
  - _self_
