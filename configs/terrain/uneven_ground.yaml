# Evaluation scene (b): irregular uneven ground with multi-scale surface perturbations:
# fBm texture (2 columns, amplitude 9 cm), fine uniform roughness (1 column, +-4.5 cm) and
# scattered blocks and holes up to 15.5 cm (1 column), at d = 0.7.
defaults:
  - /schema/terrain_scene@_here_  # TerrainCfg's defaults less proportions (named below)
  - _self_

kind: random
num_rows: 4
num_cols: 4
difficulty_min: 0.7
difficulty_max: 0.7
proportions: {flat: 0.25, perlin_flat: 0.5, discrete_obstacles: 0.25}
