# Evaluation scene (paper Fig. "representative lunar terrains" a): relatively flat mare
# plains with low surface roughness. 4 x 4 patches at one fixed difficulty, random levels,
# no curriculum: 1 column of Flat (uniform roughness +-2.5 cm), 3 of Perlin Flat
# (fBm octave-0 amplitude 5 cm).
defaults:
  - /schema/terrain_scene@_here_  # TerrainCfg's defaults less proportions (named below)
  - _self_

kind: random
num_rows: 4
num_cols: 4
difficulty_min: 0.3
difficulty_max: 0.3
proportions: {flat: 0.25, perlin_flat: 0.75}
