# Sim-to-real adaptation "pd" (paper Sec. IV-B, Table II):
# dr_pd.yaml with gravity DR off, phase-triggered disturbance on.
defaults:
  - dr_pd
  - _self_

name: pd
gravity:
  enabled: false
