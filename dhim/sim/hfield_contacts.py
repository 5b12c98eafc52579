"""A sphere or capsule on a heightfield touches its surface, not its prisms' sides (the feet and
calves on the terrain).

MuJoCo (the C engine and mujoco-warp alike) collides a geom with a heightfield as with a set of
triangular prisms, one under each of the surface's triangles, and keeps up to four of the prisms'
contacts per pair. A sphere near a prism's edge overlaps the neighbouring prism through its side, and
that prism's deepest-penetration direction is then out of its side wall: a contact with a horizontal
or slanted normal on ground that is level. Measured with the scripted pronk (32 worlds x 8 s): on the
plane every foot contact is vertical; on the exactly level ``pure_flat`` heightfield 36 % of them
lean more than 25 degrees and 11 % more than 60 degrees, and there are 1.6 times as many
(docs/simulator.md). In a push-off the slanted ones push the feet fore and aft, the trunk gains pitch
over a few pronks, and the scripted pronk falls five times as often on ``pure_flat`` as on the plane.

What this does, after mujoco-warp's collision and before its constraints are made (a kernel over the
contact pool, launched from a wrapper around ``collision_driver.collision``, captured in the step's
graph like the rest): for every sphere-heightfield pair, its first contact (mujoco-warp's deepest,
``geomcollisionid`` 0) is measured again against the surface itself — the deepest of the sphere's
contacts with the surface triangles around its centre (the closest point of each triangle; a centre
below a triangle's plane, over that triangle, is pushed out along its normal) — and the pair's other
contacts are dropped (not constraints, and their distance set far away, so no contact query counts
them). A capsule's first two contacts become its two end spheres' (the deeper first), as MuJoCo's
capsule-plane contact; its others are dropped. On a level heightfield a foot then gets exactly the
plane's contact: one, vertical, as deep. On a slope the normal is the slope's; at a step's edge it
points from the edge to the centre (a real corner). Where the surface finds no contact for a pair's
first one (outside the grid; a capsule touching with its middle, a trunk across a bump),
mujoco-warp's contact stays.

Which models. Only those a ``Simulator`` registers (``enable(m)``; ``SimCfg.hfield_surface_contacts``,
default on); a model without a heightfield is not touched (the plane runs the same kernels as before).
Other geom types keep mujoco-warp's prism contacts (the robot has none on the terrain).
"""

from __future__ import annotations

import warp as wp
from mujoco_warp._src import collision_driver as _driver
from mujoco_warp._src.math import make_frame, quat_to_mat
from mujoco_warp._src.types import ContactType, GeomType

_HFIELD = int(GeomType.HFIELD)
_SPHERE = int(GeomType.SPHERE)
_CAPSULE = int(GeomType.CAPSULE)
_CONSTRAINT = int(ContactType.CONSTRAINT)
#: the distance given to a dropped contact [m]: beyond any margin and any contact query's threshold
DROPPED_DIST_M = 1.0

_orig_collision = _driver.collision
_enabled: set[int] = set()


@wp.func
def closest_on_triangle(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """The point of triangle abc closest to p (by the Voronoi regions of its corners and edges)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


@wp.func
def sphere_triangle(p: wp.vec3, r: float, a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """(signed distance, normal, valid) of a sphere (centre p, radius r) and the surface triangle abc,
    the normal pointing from the surface to the sphere. A centre below the triangle's plane counts only
    over the triangle (pushed out along the upward normal); elsewhere the closest point decides."""
    n = wp.cross(b - a, c - a)
    if n[2] < 0.0:
        n = -n
    nn = wp.length(n)
    if nn < 1.0e-12:
        return float(1.0e10), wp.vec3(0.0, 0.0, 1.0), False
    n = n / nn
    q = closest_on_triangle(p, a, b, c)
    v = p - q
    s = wp.length(v)
    h = wp.dot(p - a, n)
    if h <= 0.0:
        if s > 1.0e-9 + wp.abs(h) * 1.0001:  # below the plane but not over the triangle
            return float(1.0e10), n, False
        return h - r, n, True
    if s < 1.0e-9:
        return -r, n, True
    return s - r, v / s, True


@wp.func
def _vertex(hdata: wp.array(dtype=float), adr: int, ncol: int, row: int, col: int, size: wp.vec4, dx: float, dy: float):
    return wp.vec3(dx * float(col) - size[0], dy * float(row) - size[1], hdata[adr + row * ncol + col] * size[2])


@wp.func
def sphere_surface(p: wp.vec3, r: float, hdata: wp.array(dtype=float), adr: int, nrow: int, ncol: int, size: wp.vec4):
    """(signed distance, normal, found) of a sphere (centre p in the heightfield's frame) and the
    heightfield's surface: the deepest of its contacts with the triangles of the cells its footprint
    overlaps (mujoco's two triangles per cell, split along the diagonal (row, col)-(row+1, col+1):
    (row+1, col) (row, col) (row+1, col+1), then (row, col) (row+1, col+1) (row, col+1); rows along y,
    columns along x)."""
    dx = 2.0 * size[0] / float(ncol - 1)
    dy = 2.0 * size[1] / float(nrow - 1)
    c0 = wp.max(0, int(wp.floor((p[0] - r + size[0]) / dx)))
    c1 = wp.min(ncol - 2, int(wp.floor((p[0] + r + size[0]) / dx)))
    r0 = wp.max(0, int(wp.floor((p[1] - r + size[1]) / dy)))
    r1 = wp.min(nrow - 2, int(wp.floor((p[1] + r + size[1]) / dy)))
    best = float(1.0e10)
    bn = wp.vec3(0.0, 0.0, 1.0)
    found = bool(False)
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            v00 = _vertex(hdata, adr, ncol, row, col, size, dx, dy)
            v10 = _vertex(hdata, adr, ncol, row + 1, col, size, dx, dy)
            v01 = _vertex(hdata, adr, ncol, row, col + 1, size, dx, dy)
            v11 = _vertex(hdata, adr, ncol, row + 1, col + 1, size, dx, dy)
            d, n, ok = sphere_triangle(p, r, v10, v00, v11)
            if ok and d < best:
                best = d
                bn = n
                found = True
            d, n, ok = sphere_triangle(p, r, v00, v11, v01)
            if ok and d < best:
                best = d
                bn = n
                found = True
    return best, bn, found


@wp.kernel
def _surface_contacts(
    naconmax: int,
    nacon: wp.array(dtype=int),
    geom_type: wp.array(dtype=int),
    geom_dataid: wp.array2d(dtype=int),
    geom_size: wp.array2d(dtype=wp.vec3),
    hfield_size: wp.array(dtype=wp.vec4),
    hfield_nrow: wp.array(dtype=int),
    hfield_ncol: wp.array(dtype=int),
    hfield_adr: wp.array(dtype=int),
    hfield_data: wp.array(dtype=float),
    geom_xpos: wp.array2d(dtype=wp.vec3),
    geom_xquat: wp.array2d(dtype=wp.quat),
    contact_geom: wp.array(dtype=wp.vec2i),
    contact_worldid: wp.array(dtype=int),
    contact_geomcollisionid: wp.array(dtype=int),
    contact_includemargin: wp.array(dtype=float),
    contact_dist: wp.array(dtype=float),
    contact_pos: wp.array(dtype=wp.vec3),
    contact_frame: wp.array(dtype=wp.mat33),
    contact_type: wp.array(dtype=int),
):
    cid = wp.tid()
    if cid >= wp.min(nacon[0], naconmax):
        return
    g = contact_geom[cid]
    gh = g[0]
    gs = g[1]
    sign = 1.0  # MuJoCo's normal points from geom[0] to geom[1]
    if geom_type[g[1]] == _HFIELD:
        gh = g[1]
        gs = g[0]
        sign = -1.0
    elif geom_type[g[0]] != _HFIELD:
        return
    gtype = geom_type[gs]
    if gtype != _SPHERE and gtype != _CAPSULE:
        return
    k = contact_geomcollisionid[cid]  # the pair's k-th contact (0: mujoco-warp's deepest)
    keep = k == 0 or (gtype == _CAPSULE and k == 1)
    w = contact_worldid[cid]
    hid = geom_dataid[w % geom_dataid.shape[0], gh]
    sz = geom_size[w % geom_size.shape[0], gs]
    hpos = geom_xpos[w, gh]
    hmat = quat_to_mat(geom_xquat[w, gh])
    gmat = quat_to_mat(geom_xquat[w, gs])
    centre = geom_xpos[w, gs]
    size = hfield_size[hid]
    nrow = hfield_nrow[hid]
    ncol = hfield_ncol[hid]
    adr = hfield_adr[hid]
    dist = float(1.0e10)
    nrm = wp.vec3(0.0, 0.0, 1.0)
    found = bool(False)
    if keep:
        if gtype == _SPHERE:
            dist, nrm, found = sphere_surface(wp.transpose(hmat) @ (centre - hpos), sz[0], hfield_data, adr, nrow,
                                              ncol, size)
        else:
            # a capsule: its two end spheres, as MuJoCo's capsule-plane contact; contact 0 the deeper,
            # contact 1 the other
            axis = wp.vec3(gmat[0, 2], gmat[1, 2], gmat[2, 2]) * sz[1]
            pa = centre + axis
            pb = centre - axis
            da, na, fa = sphere_surface(wp.transpose(hmat) @ (pa - hpos), sz[0], hfield_data, adr, nrow, ncol, size)
            db, nb, fb = sphere_surface(wp.transpose(hmat) @ (pb - hpos), sz[0], hfield_data, adr, nrow, ncol, size)
            a_first = fa and (not fb or da <= db)
            if (k == 0) == a_first:
                dist = da
                nrm = na
                found = fa
                centre = pa
            else:
                dist = db
                nrm = nb
                found = fb
                centre = pb
    if not found or dist >= contact_includemargin[cid]:
        if k == 0:
            # the surface says no contact where mujoco-warp found one: outside the grid, or a capsule
            # touching with its middle (a trunk across a bump); mujoco-warp's contact stays
            return
        t = contact_type[cid]
        contact_type[cid] = t - (t & _CONSTRAINT)
        contact_dist[cid] = DROPPED_DIST_M
        return
    nw = hmat @ nrm
    contact_dist[cid] = dist
    contact_pos[cid] = centre - nw * (sz[0] + 0.5 * dist)
    contact_frame[cid] = make_frame(nw * sign)


def correct(m, d) -> None:
    """Re-measure the sphere-heightfield contacts of ``d``'s contact pool (see the module's doc)."""
    wp.launch(
        _surface_contacts,
        dim=d.naconmax,
        inputs=[d.naconmax, d.nacon, m.geom_type, m.geom_dataid, m.geom_size, m.hfield_size, m.hfield_nrow,
                m.hfield_ncol, m.hfield_adr, m.hfield_data, d.geom_xpos, d.geom_xquat, d.contact.geom,
                d.contact.worldid, d.contact.geomcollisionid, d.contact.includemargin, d.contact.dist, d.contact.pos, d.contact.frame,
                d.contact.type],
        device=d.nacon.device,
    )


def _collision(m, d, *args, **kwargs):
    """mujoco-warp's collision, then ``correct`` for the models registered with ``enable``."""
    out = _orig_collision(m, d, *args, **kwargs)
    if id(m) in _enabled:
        correct(m, d)
    return out


def enable(m) -> bool:
    """Measure ``m``'s sphere-heightfield contacts against the surface from now on (in every
    ``collision`` call, graph captures included). Returns whether anything changes: False for a model
    without a heightfield or without spheres."""
    import numpy as np

    types = m.geom_type.numpy() if hasattr(m.geom_type, "numpy") else np.asarray(m.geom_type)
    if not ((types == _HFIELD).any() and ((types == _SPHERE) | (types == _CAPSULE)).any()):
        return False
    _driver.collision = _collision
    _enabled.add(id(m))
    return True
