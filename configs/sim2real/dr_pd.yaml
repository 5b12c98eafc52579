# Sim-to-real adaptation "dr_pd" (paper Sec. IV-B, Table II; the default): gravity DR and the
# phase-triggered disturbance. Fields of dhim.envs.config.Sim2RealCfg. The base of none / dr / pd,
# each of which is this file with one or both parts switched off.
name: dr_pd
gravity:
  enabled: true
  range_mps2: [0.68, 2.56]     # 1.62 +- 0.94: the 0-1.2 kg cable-tension fluctuation on the 12.5 kg robot
disturbance:
  enabled: true
  probability: 0.5
  force_range_n: [3.0, 11.8]   # up to the measured 1.2 kg-equivalent (1.2 x 9.81 N)
  duration_range_s: [0.02, 0.1]
  on_takeoff: true
  on_landing: true
