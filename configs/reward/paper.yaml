# @package _global_
# The paper's reward (Sec. II-C) and nothing of ours: R = R_global + w_takeoff R_takeoff
# + w_flight R_flight + w_land R_land with unit weights, R_peak unweighted (the indicator alone),
# w_f = 1 (the paper gives no value), no R_apex, and every episode starting on the ground (no
# air spawns). The paper states no weights; with unit weights shuffling at the commanded speed
# out-earns jumping (docs/task.md, "Deviations from the paper"). This file sets a task key too
# (task.spawn.air_fraction), hence the global package. The coefficients are RewardCfg's defaults
# (schema/reward_coefficients: RewardCfg without its scales, which this file names in full).
defaults:
  - /schema/reward_coefficients@reward
  - _self_
reward:
  w_f: 1.0
  scales:
    velocity: 1.0
    regularization: 1.0
    peak: 1.0
    takeoff: 1.0
    flight: 1.0
    land: 1.0
task:
  spawn:
    air_fraction: 0.0
