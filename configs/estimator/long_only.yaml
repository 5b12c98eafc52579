# Ablation: long horizon only: dual.yaml with one long encoder f_l -> v_x, v_y, v_z, h, h_l
# instead of the two. Everything else as dual.yaml.
defaults:
  - dual
  - _self_

variant: long_only
