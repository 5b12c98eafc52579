"""A fix for mujoco-warp 4.0.0's heightfield contacts, applied before any kernel is built.

Found with dhim-blowup-probe (README "Non-finite worlds"): when a sphere or capsule touches a
heightfield prism's side (``_inflate``) or sinks deeper than its radius (``_epa_witness``),
mujoco-warp moves the contact's witness point onto the prism's top triangle with the affine
coordinates ``_tri_affine_coord(a, b, c, x)``, in the heightfield's frame, whose origin is the
terrain's centre (up to ~100 m away on our 100 m x 180 m terrain). Those coordinates are ratios of
2-D cross products whose terms, ~|p|^2 = 1e3-1e4 m^2, cancel down to a cell's area, ~5e-3 m^2:
in float32 they come out 2-6 % off, the witness point metres off along the line from the
terrain's centre, and the contact claims 0.3-10 m of penetration with a horizontal normal; its
constraint then throws the world out at 10-65 m/s within one 5 ms substep (the C engine works
in float64 and is exact). The fix: the same coordinates with the triangle's first corner as the
origin (``p - a`` etc.: terms of ~(0.1 m)^2) — the same function in exact arithmetic, computed
by mujoco-warp's own ``_tri_affine_coord`` on translated inputs. ``_tri_affine_coord`` is a
module global of ``mujoco_warp._src.collision_gjk`` that its kernels call; warp resolves globals
when it hashes and builds a kernel, so ``apply()`` must run before the first mujoco-warp launch
(importing dhim.sim.simulator does it). It is applied only when the function and its two
callers are, source for source, mujoco-warp 4.0.0's; otherwise a warning says it is off.

Not fixed here (found with it): the same two callers take a capsule's deepest point as its
support point along the *position* ``x`` in the heightfield frame, not along -z, i.e. the end
farther from the terrain's centre; a calf standing on its lower end then gets a 5-7 cm contact
measured from its upper end, with the normal pointing down. It does not blow worlds up (the
policy probe counts none with this fix alone); fixing it means changing mujoco-warp's functions
themselves, which belongs upstream (see README).
"""

from __future__ import annotations

import hashlib
import inspect
import warnings

import warp as wp
from mujoco_warp._src import collision_gjk as _gjk

#: sha256 (first 16 hex digits) of mujoco-warp 4.0.0's sources of the function replaced and of
#: its two callers (whose use of it the fix assumes)
ORIGINAL_SOURCES = {
    "_tri_affine_coord": "0cc187947dd351dc",
    "_inflate": "423086fe650a73c1",
    "_epa_witness": "26442ae131b72543",
}

_orig_tri_affine_coord = _gjk._tri_affine_coord
_applied = False


@wp.func
def tri_affine_coord_local(v1: wp.vec3, v2: wp.vec3, v3: wp.vec3, p: wp.vec3) -> wp.vec3:
    """mujoco-warp's _tri_affine_coord on the triangle and point translated so that v1 is the origin."""
    return _orig_tri_affine_coord(wp.vec3(0.0, 0.0, 0.0), v2 - v1, v3 - v1, p - v1)


def _source_hash(f) -> str:
    return hashlib.sha256(inspect.getsource(f.func).encode()).hexdigest()[:16]


def apply() -> bool:
    """Rebind mujoco-warp's ``_tri_affine_coord`` to the translated one, once per process.
    Returns whether it is in place; warns and changes nothing when mujoco-warp's sources differ
    from the 4.0.0 ones this was written for."""
    global _applied
    if _applied:
        return True
    changed = [k for k, h in ORIGINAL_SOURCES.items() if _source_hash(getattr(_gjk, k)) != h]
    if changed:
        warnings.warn(f"dhim.sim.mjw_fixes: mujoco-warp's {', '.join(changed)} differ from the 4.0.0 sources "
                      "these fixes were written for; heightfield witness fix NOT applied (check whether "
                      "mujoco-warp fixed them: dhim-blowup-probe)", RuntimeWarning, stacklevel=2)
        return False
    _gjk._tri_affine_coord = tri_affine_coord_local
    _applied = True
    return True
