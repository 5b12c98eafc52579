# Ablation: short horizon only (HIM-like): dual.yaml with one short encoder
# f_s -> v_x, v_y, v_z, h, h_s instead of the two. Everything else as dual.yaml.
defaults:
  - dual
  - _self_

variant: short_only
