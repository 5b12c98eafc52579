# Evaluation scene (c): undulating hilly terrain with moderate inclination: pyramids and
# pits of 10 deg (d = 0.5), smooth (1 column), rough (1) and with the fBm texture (2).
defaults:
  - /schema/terrain_scene@_here_  # TerrainCfg's defaults less proportions (named below)
  - _self_

kind: random
num_rows: 4
num_cols: 4
difficulty_min: 0.5
difficulty_max: 0.5
proportions: {smooth_slope: 0.25, rough_slope: 0.25, perlin_slope: 0.5}
