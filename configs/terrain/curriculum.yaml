# The training terrain: 10 x 20 grid of 8 m patches, rows = difficulty d in [0, 1], columns =
# the nine types; every key is a field of dhim.terrain.config.TerrainCfg (documented there).
# Pairs [a, b] are the values at d = 0 and d = 1, linear in d.
kind: curriculum            # plane | curriculum | random
num_rows: 10                # difficulty levels, along world x
num_cols: 20                # columns, along world y
patch_size_m: 8.0
cell_size_m: 0.1            # legged_gym resolution
border_m: 10.0              # 4 m + 10 m = 20 s at 0.7 m/s from an edge patch's centre
proportions:                # share of the columns by terrain type (a type left out gets none)
  pure_flat: 0.05           # 20 columns -> 1
  flat: 0.10                # 2
  perlin_flat: 0.15         # 3
  smooth_slope: 0.10        # 2
  rough_slope: 0.10         # 2
  perlin_slope: 0.15        # 3
  discrete_obstacles: 0.10  # 2
  crater: 0.10              # 2
  perlin_crater: 0.15       # 3
difficulty_min: 0.0
difficulty_max: 1.0
seed: 0
edge_blend_m: 0.5           # features fade to level 0 along each patch edge: no cliffs
platform_size_m: 2.0        # flat spawn square at the centre of slopes and obstacle fields
roughness_m: [0.01, 0.06]   # Flat / Rough Slope: uniform roughness half-range
roughness_lattice_m: 0.2
slope_deg: [0.0, 20.0]      # Smooth / Rough / Perlin Slope: pyramid inclination
slope_down_prob: 0.5        # share of slope patches that are pits
perlin_f0_per_patch: 10.0   # fBm: lattice periods per 8 m patch (not per metre)
perlin_lacunarity: 2.0
perlin_gain: 0.25
perlin_octaves: 2
perlin_z_scale_m: [0.02, 0.12]
obstacle_height_m: [0.05, 0.20]
obstacle_count: [4, 30]
obstacle_side_min_m: 0.4
obstacle_side_max_m: 1.2
crater_rim_radius_m: 3.0
crater_depth_m: [0.05, 0.42]
crater_rim_height_m: [0.01, 0.10]
crater_curvature: [0.5, 3.0]
crater_rim_falloff_m: 0.35
curriculum:
  max_init_level: 3         # initial levels uniform in [0, 3]
  promote_survival_frac: 0.9
  promote_landing_success: 0.8
  promote_min_jumps: 8      # landed jumps an episode needs to promote (none: demoted)
  demote_survival_frac: 0.5
  demote_landing_success: 0.5
