# No heightfield: the simulator uses a flat plane. The grid (TerrainCfg's defaults, from the
# schema) only spreads the spawn points (patch centres at z = 0); levels are not used.
defaults:
  - /schema/terrain@_here_
  - _self_

kind: plane
