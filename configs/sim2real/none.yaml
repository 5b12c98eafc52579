# Sim-to-real adaptation "none" (paper Sec. IV-B, Table II):
# dr_pd.yaml with gravity DR off, phase-triggered disturbance off.
defaults:
  - dr_pd
  - _self_

name: none
gravity:
  enabled: false
disturbance:
  enabled: false
