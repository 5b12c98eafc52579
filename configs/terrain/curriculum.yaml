# The training terrain: 10 x 20 grid of 8 m patches, rows = difficulty d in [0, 1], columns =
# the nine types. Its values are the defaults of dhim.terrain.config.TerrainCfg (the schema,
# where each is justified; pairs [a, b] are the values at d = 0 and d = 1, linear in d); this
# file holds only what differs from them: nothing. Override any key: terrain.num_rows=5
defaults:
  - /schema/terrain@_here_
  - _self_
