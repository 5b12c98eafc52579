"""Two fixes for mujoco-warp 4.0.0's heightfield contacts, applied before any kernel is built.

Found with dev/blowup_probe.py (README "Non-finite worlds"). Both are in the step that puts a
contact's witness point on a heightfield prism's top triangle when a sphere or capsule touches a
prism side (``_inflate``, shallow) or sinks deeper than its radius (``_epa_witness``, EPA). All
points there are in the heightfield's frame, whose origin is the centre of the terrain (up to
~100 m away on our 100 m x 180 m heightfield).

1. **float32 cancellation** (the blow-ups). The witness point is ``sum(l_i * v_i)`` over the
   triangle's corners ``v_i``, with the affine coordinates ``l = _tri_affine_coord(a, b, c, x2)``:
   ratios of 2-D cross products whose terms, ~|p|^2 = 1e3-1e4 m^2, cancel down to a cell's
   area, ~5e-3 m^2. In float32 (7 digits) the coordinates come out off by 1e-2 to 1e-1, and the
   witness point by that times ~100 m: metres, along the direction from the terrain's centre.
   The contact then claims 0.3-10 m of penetration with a horizontal normal, its constraint asks
   for k * dist (2500 s^-2 * metres) of acceleration and the world leaves at 10-65 m/s within
   one 5 ms substep. (The C engine works in float64 and is exact there.) Fix: the same
   coordinates computed relative to the first corner (``p - a`` etc.: terms of ~(0.1 m)^2), the
   same function in exact arithmetic.

2. **the capsule's wrong end.** The geom's deepest point is taken as
   ``support(geom, x2)``: the support point in the *direction of the position* ``x2`` in the
   heightfield frame, i.e. away from the terrain's centre, not downwards. For a sphere (shrunk
   to its centre) it does not matter; for a capsule it picks whichever end lies farther from the
   terrain's centre. When that is the upper end, the contact measures from it: a calf capsule
   (7 cm segment, 1 cm radius) standing on its lower end got a contact of 5-6 cm "penetration"
   with the normal pointing *down*, which pushed the leg into the ground. Fix: the support point
   along -n (n = +z of the heightfield, the normal this correction assumes), i.e. the lowest point.

The fixed functions replace the module globals of ``mujoco_warp._src.collision_gjk`` that its
kernels call; warp resolves globals when it hashes and builds a kernel, so ``apply()`` must run
before the first mujoco-warp launch (importing dhim.sim.simulator does it). Applied only when
the three originals are, source for source, the ones fixed here (mujoco-warp 4.0.0); otherwise
a warning says the fix is off. The two functions below are mujoco-warp's own (Apache-2.0,
Copyright 2025 The Newton Developers) with the changes marked ``dhim:``. Tested by
tests/test_hfield_witness.py.
"""

from __future__ import annotations

import hashlib
import inspect
import warnings
from typing import Tuple  # noqa: UP035  (warp's wp.func return annotations, as in mujoco-warp)

import warp as wp
from mujoco_warp._src import collision_gjk as _gjk
from mujoco_warp._src.collision_core import Geom
from mujoco_warp._src.collision_gjk import GJKResult, Polytope, _get_face_verts, support
from mujoco_warp._src.types import GeomType

#: sha256 (first 16 hex digits) of the sources of the functions replaced, as in mujoco-warp 4.0.0
ORIGINAL_SOURCES = {
    "_tri_affine_coord": "0cc187947dd351dc",
    "_inflate": "423086fe650a73c1",
    "_epa_witness": "26442ae131b72543",
}

_orig_tri_affine_coord = _gjk._tri_affine_coord
_applied = False


@wp.func
def tri_affine_coord_local(v1: wp.vec3, v2: wp.vec3, v3: wp.vec3, p: wp.vec3) -> wp.vec3:
    """mujoco-warp's _tri_affine_coord, translated so that v1 is the origin (fix 1)."""
    return _orig_tri_affine_coord(wp.vec3(0.0, 0.0, 0.0), v2 - v1, v3 - v1, p - v1)


@wp.func
def inflate(
    result: GJKResult, geom1: Geom, geom2: Geom, geomtype1: int, geomtype2: int, margin1: float, margin2: float
) -> Tuple[float, wp.vec3, wp.vec3]:  # noqa: UP006
    dist = result.dist
    x1 = result.x1
    x2 = result.x2

    if geomtype1 == GeomType.HFIELD:
        v = result.simplex_index1[0]
        is_side = bool(False)  # noqa: UP018  (a warp dynamic variable, not a constant)
        for i in range(result.dim):
            if result.simplex_index1[i] != v:
                is_side = True
                break

        if is_side:
            n = wp.vec3(0.0, 0.0, 1.0)
            # dhim: the lowest point of the (shrunk) geom, not the support along the position x2 (fix 2)
            sp = support(geom2, geomtype2, -n)
            x2 = sp.point - margin2 * n

            # height field prism vertices
            a = geom1.polyvert[3]
            b = geom1.polyvert[4]
            c = geom1.polyvert[5]

            coordinates = tri_affine_coord_local(a, b, c, x2)  # dhim: fix 1
            if coordinates[0] > 0.0 and coordinates[1] > 0.0 and coordinates[2] > 0.0:
                x1 = coordinates[0] * a + coordinates[1] * b + coordinates[2] * c
            else:
                p = c
                p = wp.where(coordinates[1] > 0.0, b, p)
                p = wp.where(coordinates[0] > 0.0, a, p)
                x1 = x2 - wp.dot(x2 - p, n) * n
            dist = -wp.norm_l2(x1 - x2)
            return dist, x1, x2

    n = wp.normalize(x2 - x1)
    if margin1 > 0.0:
        x1 += margin1 * n

    if margin2 > 0.0:
        x2 -= margin2 * n
    dist -= margin1 + margin2
    return dist, x1, x2


@wp.func
def epa_witness(
    pt: Polytope, geom1: Geom, geom2: Geom, geomtype1: int, geomtype2: int, face_idx: int
) -> Tuple[wp.vec3, wp.vec3, float]:  # noqa: UP006
    face = _get_face_verts(pt.face[face_idx])
    # compute affine coordinates for witness points on plane defined by face
    v1 = pt.vert[2 * face[0]] - pt.vert[2 * face[0] + 1]
    v2 = pt.vert[2 * face[1]] - pt.vert[2 * face[1] + 1]
    v3 = pt.vert[2 * face[2]] - pt.vert[2 * face[2] + 1]

    coordinates = tri_affine_coord_local(v1, v2, v3, pt.face_pr[face_idx])  # dhim: fix 1 (harmless here)
    l1 = coordinates[0]
    l2 = coordinates[1]
    l3 = coordinates[2]

    # face on geom 2
    v1 = pt.vert[2 * face[0] + 1]
    v2 = pt.vert[2 * face[1] + 1]
    v3 = pt.vert[2 * face[2] + 1]
    x2 = wp.vec3()
    x2[0] = v1[0] * l1 + v2[0] * l2 + v3[0] * l3
    x2[1] = v1[1] * l1 + v2[1] * l2 + v3[1] * l3
    x2[2] = v1[2] * l1 + v2[2] * l2 + v3[2] * l3

    # correct witness points for hfield geoms
    i1 = pt.vert_index[2 * face[0]]
    i2 = pt.vert_index[2 * face[1]]
    i3 = pt.vert_index[2 * face[2]]
    if geomtype1 == GeomType.HFIELD and (i1 != i2 or i1 != i3):
        n = wp.vec3(0.0, 0.0, 1.0)

        # height field prism vertices
        a = geom1.polyvert[3]
        b = geom1.polyvert[4]
        c = geom1.polyvert[5]

        if geomtype2 == GeomType.CAPSULE or geomtype2 == GeomType.SPHERE:
            radius = geom2.size[0]
            margin = geom2.margin
            geom2.margin = 0.0
            geom2.size = wp.vec3(0.0, geom2.size[1], geom2.size[2])
            # dhim: the lowest point of the segment, not the support along the position x2 (fix 2)
            sp = support(geom2, geomtype2, -n)
            x2 = sp.point - (0.5 * margin + radius) * n
            geom2.size[0] = radius
            geom2.margin = margin
        else:
            x2 = wp.normalize(x2)
            sp = support(geom2, geomtype2, x2)
            x2 = sp.point

        coordinates2 = tri_affine_coord_local(a, b, c, x2)  # dhim: fix 1
        if coordinates2[0] > 0.0 and coordinates2[1] > 0.0 and coordinates2[2] > 0.0:
            x1 = coordinates2[0] * a + coordinates2[1] * b + coordinates2[2] * c
        else:
            p = c
            p = wp.where(coordinates2[1] > 0, b, p)
            p = wp.where(coordinates2[0] > 0, a, p)
            x1 = x2 - wp.dot(x2 - p, n) * n
        return x1, x2, -wp.norm_l2(x1 - x2)

    # face on geom 1
    v1 = pt.vert[2 * face[0]]
    v2 = pt.vert[2 * face[1]]
    v3 = pt.vert[2 * face[2]]
    x1 = wp.vec3()
    x1[0] = v1[0] * l1 + v2[0] * l2 + v3[0] * l3
    x1[1] = v1[1] * l1 + v2[1] * l2 + v3[1] * l3
    x1[2] = v1[2] * l1 + v2[2] * l2 + v3[2] * l3

    return x1, x2, -wp.sqrt(pt.face_norm2[face_idx])


def _source_hash(f) -> str:
    return hashlib.sha256(inspect.getsource(f.func).encode()).hexdigest()[:16]


def apply(which: str = "all") -> bool:
    """Rebind mujoco-warp's functions to the fixed ones, once per process: ``which`` = "all"
    (fixes 1 and 2), "precision" (fix 1 only; for measurements). Returns whether they are in
    place; warns and changes nothing when the originals differ from the ones fixed here."""
    global _applied
    if _applied:
        return True
    changed = [k for k, h in ORIGINAL_SOURCES.items() if _source_hash(getattr(_gjk, k)) != h]
    if changed:
        warnings.warn(f"dhim.sim.mjw_fixes: mujoco-warp's {', '.join(changed)} differ from the 4.0.0 sources "
                      "these fixes were written for; heightfield witness fixes NOT applied (check whether "
                      "mujoco-warp fixed them: dev/blowup_probe.py)", RuntimeWarning, stacklevel=2)
        return False
    _gjk._tri_affine_coord = tri_affine_coord_local
    if which == "all":
        _gjk._inflate = inflate
        _gjk._epa_witness = epa_witness
    elif which != "precision":
        raise ValueError(f"which must be 'all' or 'precision', got {which!r}")
    _applied = True
    return True
