# Dual-Horizon Hybrid Internal Model (ours, paper Sec. II-B): the defaults of
# dhim.estimator.EstimatorCfg (the schema; the docstring of dhim/estimator/config.py justifies every
# default the paper leaves open); this file holds only what differs: the history lengths are the
# env's, linked, never a second value. The base of the short_only / long_only ablations (each is
# this file plus its difference). Copied into the runner dict's actor.estimator by
# dhim.algo.apply_estimator_cfg (the algorithm reads it from the actor).
defaults:
  - /schema/estimator@_here_
  - _self_

short_len: ${task.obs.short_len}   # H_s = o_{t-5..t}: the env's history
long_len: ${task.obs.long_len}     # H_l = o_{t-42}, o_{t-39}, ..., o_t (every task.obs.long_stride-th step)
