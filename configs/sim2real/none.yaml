# Sim-to-real adaptation "none" (paper Sec. IV-B, Table II): gravity DR false, phase-triggered disturbance false.
name: none
gravity:
  enabled: false
  range_mps2: [0.68, 2.56]     # 1.62 +- 0.94: the 0-1.2 kg cable-tension fluctuation on the 12.5 kg robot
disturbance:
  enabled: false
  probability: 0.5
  force_range_n: [3.0, 11.8]   # up to the measured 1.2 kg-equivalent (1.2 x 9.81 N)
  duration_range_s: [0.02, 0.1]
  on_takeoff: true
  on_landing: true
