# Ablation (paper Table I, "w/o Phase Reward"): every term and weight of reward=phase, applied
# without the phase gates (w_takeoff = w_flight = w_land = 1 at every step).
defaults:
  - phase
  - _self_

gated: false
