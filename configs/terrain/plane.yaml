# No heightfield: the simulator uses a flat plane. The grid below only spreads the spawn
# points (patch centres at z = 0); levels are not used.
kind: plane
