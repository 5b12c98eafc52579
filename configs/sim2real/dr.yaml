# Sim-to-real adaptation "dr" (paper Sec. IV-B, Table II):
# dr_pd.yaml with gravity DR on, phase-triggered disturbance off.
defaults:
  - dr_pd
  - _self_

name: dr
disturbance:
  enabled: false
