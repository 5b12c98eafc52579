# Ablation (paper Table I, "w/o Phase Reward"): the default reward (reward=phase) with the paper's
# phase gates off (w_takeoff = w_flight = w_land = 1 at every step), nothing else. R_apex keeps its
# own condition (paid only airborne, dhim/envs/jumps.py): that belongs to the term, not to the gates.
# The paper's own reward, without any term of ours: reward=paper.
defaults:
  - phase
  - _self_

gated: false
