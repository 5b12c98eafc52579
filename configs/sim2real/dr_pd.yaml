# Sim-to-real adaptation "dr_pd" (paper Sec. IV-B, Table II; the default): gravity DR and the
# phase-triggered disturbance. Its values are the defaults of dhim.envs.config.Sim2RealCfg (the
# gravity range: the task's gravity +- 0.94, from the 0-1.2 kg cable fluctuation, 1.62 +- 0.94 by
# default: gravity_dr_range of task.sim.gravity_mps2, dhim.config.DERIVED);
# this file holds only what differs from them: nothing. The base of none / dr / pd, each of which
# is this file with one or both parts switched off.
defaults:
  - /schema/sim2real@_here_
  - _self_
