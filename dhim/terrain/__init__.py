"""Procedural lunar terrain: numpy heights (noise, nine sub-terrains, grid) + torch curriculum.

The terrain types are the registry ``SUBTERRAINS`` (dhim/terrain/subterrains.py); everything
that lists types (``TERRAIN_TYPES``, ``TERRAIN_LABELS``, the names ``proportions`` takes) is
derived from it.

Knows heights, not MuJoCo: dhim/sim turns ``TerrainMap.heights_m`` into a heightfield.
``TerrainCurriculum`` (torch) is imported lazily so that the numpy side imports without torch.
"""

from dhim.terrain.config import TERRAIN_KINDS, TERRAIN_LABELS, TERRAIN_TYPES, CurriculumCfg, TerrainCfg, TerrainMap
from dhim.terrain.grid import column_types, generate_terrain, height_at, row_difficulties
from dhim.terrain.noise import fbm_2d, fbm_octaves, perlin_2d, perlin_field
from dhim.terrain.subterrains import SUBTERRAINS, crater_profile, make_patch, subterrain

__all__ = [
    "SUBTERRAINS",
    "TERRAIN_KINDS",
    "TERRAIN_LABELS",
    "TERRAIN_TYPES",
    "CurriculumCfg",
    "TerrainCfg",
    "TerrainCurriculum",
    "TerrainMap",
    "column_types",
    "crater_profile",
    "fbm_2d",
    "fbm_octaves",
    "generate_terrain",
    "height_at",
    "make_patch",
    "perlin_2d",
    "perlin_field",
    "row_difficulties",
    "subterrain",
]


def __getattr__(name: str):
    if name == "TerrainCurriculum":
        from dhim.terrain.curriculum import TerrainCurriculum

        return TerrainCurriculum
    raise AttributeError(f"module 'dhim.terrain' has no attribute {name!r}")
