# Sim-to-real adaptation "dr_pd" (paper Sec. IV-B, Table II; the default): gravity DR and the
# phase-triggered disturbance. Its values are the defaults of dhim.envs.config.Sim2RealCfg (the
# gravity range 1.62 +- 0.94 derived there from the 0-1.2 kg cable fluctuation: gravity_dr_range);
# this file holds only what differs from them: nothing. The base of none / dr / pd, each of which
# is this file with one or both parts switched off.
defaults:
  - /schema/sim2real@_here_
  - _self_
