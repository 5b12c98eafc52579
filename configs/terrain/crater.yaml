# Evaluation scene (d): crater-like depressions with smooth radial curvature: exponential
# craters (2 columns) and craters with the fBm texture (2) at d = 0.7: depth 0.31 m, rim
# 0.07 m, curvature coefficient 2.25 (steepest wall ~18 deg).
defaults:
  - /schema/terrain_scene@_here_  # TerrainCfg's defaults less proportions (named below)
  - _self_

kind: random
num_rows: 4
num_cols: 4
difficulty_min: 0.7
difficulty_max: 0.7
proportions: {crater: 0.5, perlin_crater: 0.5}
