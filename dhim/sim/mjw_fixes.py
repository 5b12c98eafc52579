"""A fix for mujoco-warp's heightfield contacts (4.0.0 and 4.1.0), applied before any kernel is built.

Found with dhim-blowup-probe (docs/simulator.md; the upstream report is
docs/upstream/mujoco_warp_hfield_witness.md): when a sphere or capsule touches a heightfield
prism's side (``_inflate``) or sinks deeper than its radius (``_epa_witness``), mujoco-warp moves
the contact's witness point onto the prism's top triangle with the affine coordinates
``_tri_affine_coord(a, b, c, x)``, in the heightfield's frame, whose origin is the terrain's
centre (up to ~100 m away on our 100 m x 180 m terrain). Those coordinates are ratios of 2-D
cross products whose terms, ~|p|^2 = 1e3-1e4 m^2, cancel down to a cell's area, ~5e-3 m^2: in
float32 they come out 2-6 % off, the witness point metres off along the line from the terrain's
centre, and the contact claims 0.3-10 m of penetration with a horizontal normal; its constraint
then throws the world out at 10-150 m/s within one 5 ms substep (the C engine works in float64
and is exact). The fix: the same coordinates with the triangle's first corner as the origin
(``p - a`` etc.: terms of ~(0.1 m)^2) — the same function in exact arithmetic, computed by
mujoco-warp's own ``_tri_affine_coord`` on translated inputs.

What is rebound. ``_tri_affine_coord`` is a module global of ``mujoco_warp._src.collision_gjk``;
rebinding it changes its **4 call sites in 3 functions** of that module, all of which then use the
translated coordinates: ``_tri_point_intersect`` (1), ``_epa_witness`` (2: the EPA face's
coordinates of the origin's projection, then the heightfield prism's top triangle) and ``_inflate``
(1: the prism's top triangle). The first two of ``_epa_witness``'s and ``_tri_point_intersect``'s
work on small (Minkowski-difference) coordinates, where the translation changes nothing but
rounding; the heightfield ones are the bug. No other mujoco-warp module refers to it (checked at
apply time).

When. warp resolves a kernel's globals when it hashes and builds its module, so ``apply()`` must
run before the first mujoco-warp module is hashed or loaded in the process (importing
dhim.sim.simulator does it, through ``ensure()``); ``apply()`` raises ``FixTooLate`` otherwise.

The gate. It is applied only when the rebound function and the three functions that call it are,
source for source, those of a mujoco-warp release it was checked on (``KNOWN_SOURCES``: 4.0.0 and
4.1.0, whose ``_epa_witness`` differs by an unrelated coplanar-face fallback); otherwise, or if
the sources cannot be read, it is not applied and a warning says why — never an exception at
import. ``STATUS`` records what happened; training refuses to start with a heightfield unless the
fix is in place or the user opted out (``require()``, docs/simulator.md); evaluation and replay
say so in one line on stderr and go on (``unfixed_warning()``).

The second fault (found with it, fixed since 2026-12-20): the same two callers take a capsule's
deepest point as its support point along the *position* ``x`` in the heightfield frame, not along -z,
i.e. the end farther from the terrain's centre; a calf standing on its lower end then got a 4.5-6 cm
contact measured from its upper end, with the normal pointing down. It blew nothing up, but it glued
legs to the ground: in a push-off the hind calves held the feet down and the trunk pitched back
(the scripted pronk fell ~10x as often on a flat heightfield as on the plane). ``_inflate`` and
``_epa_witness`` are rebound too, to wrappers (``inflate_lower_end``, ``epa_witness_lower_end``) that
call mujoco-warp's functions unchanged and re-measure a heightfield-capsule contact from the capsule's
lower end when mujoco-warp measured it from the upper one; their callers (``gjk_phase``, ``_epa``)
pick them up by name as they pick up ``_tri_affine_coord``. The gate's source hashes already cover
both functions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import os
import sys
import warnings

import warp as wp
from mujoco_warp._src import collision_gjk as _gjk

#: the environment variable that leaves mujoco-warp as it is ("0"): comparisons, or an explicit
#: opt-out when training with a mujoco-warp whose sources the gate does not know
ENV_VAR = "DHIM_MJW_HFIELD_FIX"
#: what running on a heightfield without the fix risks (training's warning, evaluation's and replay's)
UNFIXED_CONSEQUENCE = "worlds far from the terrain's centre may get metres of fake penetration and blow up"
#: the function rebound
FUNCTION = "_tri_affine_coord"
#: the functions of collision_gjk that call it (4 call sites: _epa_witness has two)
CALLERS = ("_tri_point_intersect", "_epa_witness", "_inflate")

#: sha256 (first 16 hex digits) of the sources of the function replaced and of its callers (whose
#: use of it the fix assumes), per mujoco-warp release the fix was checked on
KNOWN_SOURCES: dict[str, dict[str, str]] = {
    "4.0.0": {"_tri_affine_coord": "0cc187947dd351dc", "_tri_point_intersect": "49a7773ecbe497dc",
              "_inflate": "423086fe650a73c1", "_epa_witness": "26442ae131b72543"},
    "4.1.0": {"_tri_affine_coord": "0cc187947dd351dc", "_tri_point_intersect": "49a7773ecbe497dc",
              "_inflate": "423086fe650a73c1", "_epa_witness": "e3330007a03fca4f"},
}
#: kept for code that read it: 4.0.0's hashes
ORIGINAL_SOURCES = KNOWN_SOURCES["4.0.0"]

_orig_tri_affine_coord = getattr(_gjk, FUNCTION, None)


class FixTooLate(RuntimeError):
    """mujoco-warp kernels were already hashed or built in this process: rebinding now would not
    reach them (or would make warp's kernel cache hold fixed code under an unfixed hash)."""


class UnfixedHeightfield(RuntimeError):
    """Training was asked to run on a heightfield without the fix, and the user did not opt out."""


@dataclasses.dataclass(frozen=True)
class FixStatus:
    """What happened to the fix in this process."""

    state: str  #: "applied" | "disabled" (DHIM_MJW_HFIELD_FIX=0) | "refused" (the gate said no)
    reason: str  #: one line: why (the matched release, the differing functions, ...)
    mujoco_warp_version: str
    matched_sources: str | None = None  #: the KNOWN_SOURCES release whose sources matched

    @property
    def applied(self) -> bool:
        return self.state == "applied"

    def as_dict(self) -> dict:
        return {**dataclasses.asdict(self), "applied": self.applied}

    def describe(self) -> str:
        return f"heightfield witness fix {self.state} (mujoco-warp {self.mujoco_warp_version}): {self.reason}"


#: this process's status; None until ensure() or apply() ran
STATUS: FixStatus | None = None


def mujoco_warp_version() -> str:
    try:
        from importlib.metadata import version

        return version("mujoco-warp")
    except Exception:  # an unpacked source tree
        return str(getattr(sys.modules.get("mujoco_warp"), "__version__", "unknown"))


@wp.func
def tri_affine_coord_local(v1: wp.vec3, v2: wp.vec3, v3: wp.vec3, p: wp.vec3) -> wp.vec3:
    """mujoco-warp's _tri_affine_coord on the triangle and point translated so that v1 is the origin."""
    return _orig_tri_affine_coord(wp.vec3(0.0, 0.0, 0.0), v2 - v1, v3 - v1, p - v1)


# ------------------------------------------------------------------ the capsule's end (the second fault)
# On a heightfield prism, ``_inflate`` (a contact within the margin, on a prism's side) and
# ``_epa_witness`` (a penetration) take a capsule's deepest point as its support along the witness
# *position* (in the heightfield's frame): the end of the capsule farther from the terrain's centre,
# whichever is lower. A capsule lying on the ground with its other end up then gets a contact measured
# from that upper end (4.5-6 cm for a calf 2 cm deep) with a downward normal: it glues the leg to the
# ground. The wrappers below call mujoco-warp's own functions unchanged and, when the witness they
# return on the capsule is its upper end's (that end minus the capsule's radius and margin along the
# heightfield's normal), measure the contact from the lower end instead, by mujoco-warp's rule for the
# prism's top triangle (inside it: the point of the triangle; outside: the height of the nearest
# corner). Spheres are not affected (their support is their centre there: mujoco-warp shrinks them).

_orig_inflate = getattr(_gjk, "_inflate", None)
_orig_epa_witness = getattr(_gjk, "_epa_witness", None)

try:  # a release that renamed these types: no wrappers, and apply() refuses (never an error at import)
    _Geom = _gjk.Geom
    _GJKResult = _gjk.GJKResult
    _Polytope = _gjk.Polytope
    _HFIELD = int(_gjk.GeomType.HFIELD)
    _CAPSULE = int(_gjk.GeomType.CAPSULE)

    @wp.func
    def _capsule_lower_end(geom1: _Geom, geom2: _Geom, x1: wp.vec3, x2: wp.vec3, dist: float, offset: float):
        """(x1, x2, dist) of a heightfield-capsule contact, measured from the capsule's lower end when
        mujoco-warp measured it from the upper one (``x2`` = that end - ``offset`` along +z)."""
        n = wp.vec3(0.0, 0.0, 1.0)
        axis = wp.vec3(geom2.rot[0, 2], geom2.rot[1, 2], geom2.rot[2, 2]) * geom2.size[1]
        hi = geom2.pos + axis
        lo = geom2.pos - axis
        if hi[2] < lo[2]:
            lo = geom2.pos + axis
            hi = geom2.pos - axis
        if wp.length(x2 - (hi - offset * n)) > 1.0e-5 * (1.0 + wp.length(hi)):
            return x1, x2, dist  # measured from the lower end (or not from an end): as it is
        y2 = lo - offset * n
        a = geom1.polyvert[3]
        b = geom1.polyvert[4]
        c = geom1.polyvert[5]
        w = tri_affine_coord_local(a, b, c, y2)
        y1 = w[0] * a + w[1] * b + w[2] * c
        if w[0] <= 0.0 or w[1] <= 0.0 or w[2] <= 0.0:
            corner = c
            if w[1] > 0.0:
                corner = b
            if w[0] > 0.0:
                corner = a
            y1 = y2 - wp.dot(y2 - corner, n) * n
        return y1, y2, -wp.length(y1 - y2)

    @wp.func
    def inflate_lower_end(result: _GJKResult, geom1: _Geom, geom2: _Geom, geomtype1: int, geomtype2: int,
                          margin1: float, margin2: float):
        """mujoco-warp's _inflate, a capsule on a heightfield measured from its lower end."""
        dist, x1, x2 = _orig_inflate(result, geom1, geom2, geomtype1, geomtype2, margin1, margin2)
        if geomtype1 == _HFIELD and geomtype2 == _CAPSULE:
            x1, x2, dist = _capsule_lower_end(geom1, geom2, x1, x2, dist, margin2)
        return dist, x1, x2

    @wp.func
    def epa_witness_lower_end(pt: _Polytope, geom1: _Geom, geom2: _Geom, geomtype1: int, geomtype2: int, face_idx: int):
        """mujoco-warp's _epa_witness, a capsule on a heightfield measured from its lower end."""
        x1, x2, dist = _orig_epa_witness(pt, geom1, geom2, geomtype1, geomtype2, face_idx)
        if geomtype1 == _HFIELD and geomtype2 == _CAPSULE:
            x1, x2, dist = _capsule_lower_end(geom1, geom2, x1, x2, dist, 0.5 * geom2.margin + geom2.size[0])
        return x1, x2, dist
except Exception:  # pragma: no cover
    inflate_lower_end = epa_witness_lower_end = None


def _source_hash(name: str) -> str | None:
    """The hash of collision_gjk.<name>'s source, or None when it is missing or unreadable (a
    renamed function, a release without .py sources, a non-warp object)."""
    try:
        f = getattr(_gjk, name)
        return hashlib.sha256(inspect.getsource(getattr(f, "func", f)).encode()).hexdigest()[:16]
    except Exception:
        return None


def source_hashes() -> dict[str, str | None]:
    """The hashes the gate compares, for this mujoco-warp (None: not readable)."""
    return {k: _source_hash(k) for k in (FUNCTION, *CALLERS)}


def built_mujoco_warp_modules() -> list[str] | None:
    """The mujoco-warp warp modules already hashed or loaded in this process (None: warp's module
    registry could not be read, i.e. warp changed its internals)."""
    try:
        from warp._src import context as ctx

        mods = ctx.user_modules
        return sorted(name for name, m in list(mods.items())
                      if str(name).startswith("mujoco_warp") and (m.execs or m.hashers))
    except Exception:
        return None


def _other_references() -> list[str]:
    """Names outside collision_gjk bound to an original function rebound here (they would keep it)."""
    originals = [f for f in (_orig_tri_affine_coord, _orig_inflate, _orig_epa_witness) if f is not None]
    found = []
    for name, mod in list(sys.modules.items()):
        if mod is None or mod is _gjk or not name.startswith("mujoco_warp"):
            continue
        for k, v in list(vars(mod).items()):
            if any(v is f for f in originals):
                found.append(f"{name}.{k}")
    return found


def _refuse(reason: str, version: str) -> FixStatus:
    global STATUS
    STATUS = FixStatus("refused", reason, version)
    warnings.warn(f"dhim.sim.mjw_fixes: heightfield witness fix NOT applied: {reason}. Worlds far from a "
                  "heightfield's centre may blow up; training refuses to start on a heightfield unless "
                  f"allow_unfixed_hfield=true or {ENV_VAR}=0 (docs/simulator.md)",
                  RuntimeWarning, stacklevel=3)
    return STATUS


def apply() -> bool:
    """Rebind mujoco-warp's ``_tri_affine_coord`` to the translated one, once per process.
    Returns whether it is in place: False (with a warning, ``STATUS.state == "refused"``) when
    mujoco-warp's sources are not those of a release in ``KNOWN_SOURCES`` or cannot be read.
    Raises ``FixTooLate`` when mujoco-warp kernels were already hashed or built in this process."""
    global STATUS
    version = mujoco_warp_version()
    if STATUS is not None and STATUS.applied and getattr(_gjk, FUNCTION, None) is tri_affine_coord_local:
        return True
    built = built_mujoco_warp_modules()
    if built:
        raise FixTooLate(
            f"mujoco-warp {version}'s kernels were already built in this process ({', '.join(built[:3])}"
            f"{', ...' if len(built) > 3 else ''}): the heightfield witness fix must be applied before the "
            "first mujoco-warp launch. Import dhim.sim.simulator (or call dhim.sim.mjw_fixes.apply()) before "
            "making or stepping any mujoco_warp Model/Data.")
    if built is None:
        warnings.warn("dhim.sim.mjw_fixes: cannot read warp's module registry (warp changed its internals?): "
                      "not checked whether mujoco-warp kernels were built before the fix", RuntimeWarning,
                      stacklevel=2)
    hashes = source_hashes()
    unreadable = [k for k, h in hashes.items() if h is None]
    if unreadable or _orig_tri_affine_coord is None or inflate_lower_end is None:
        _refuse(f"cannot read mujoco-warp's {', '.join(unreadable) or FUNCTION} (missing, renamed or "
                "shipped without sources)", version)
        return False
    matched = next((rel for rel, known in KNOWN_SOURCES.items() if known == hashes), None)
    if matched is None:
        closest = min(KNOWN_SOURCES, key=lambda rel: sum(KNOWN_SOURCES[rel][k] != hashes[k] for k in hashes))
        changed = [k for k in hashes if KNOWN_SOURCES[closest][k] != hashes[k]]
        _refuse(f"mujoco-warp {version}'s {', '.join(changed)} differ from the sources of the releases the fix "
                f"was checked on ({', '.join(KNOWN_SOURCES)}); check whether this release fixed the bug "
                "(DHIM_MJW_HFIELD_FIX=0 pytest tests/test_hfield_witness.py, docs/upstream/hfield_witness_repro.py)",
                version)
        return False
    others = _other_references()
    if others:
        _refuse(f"mujoco-warp {version} binds a function the fix rebinds outside collision_gjk too ({', '.join(others)})",
                version)
        return False
    _gjk._tri_affine_coord = tri_affine_coord_local
    _gjk._inflate = inflate_lower_end
    _gjk._epa_witness = epa_witness_lower_end
    STATUS = FixStatus("applied", f"{FUNCTION} rebound at its 4 call sites in {', '.join(CALLERS)}, "
                       f"_inflate and _epa_witness measure a capsule from its lower end "
                       f"(sources of mujoco-warp {matched})", version, matched)
    return True


def ensure(environ=None) -> FixStatus:
    """What importing dhim.sim.simulator does: apply the fix unless ``DHIM_MJW_HFIELD_FIX=0``.
    Never raises: a refusal (or kernels built too early) is a warning and ``STATUS``."""
    global STATUS
    environ = os.environ if environ is None else environ
    if STATUS is not None:
        return STATUS
    version = mujoco_warp_version()
    if environ.get(ENV_VAR, "1") == "0":
        STATUS = FixStatus("disabled", f"{ENV_VAR}=0: mujoco-warp left as it is", version)
        return STATUS
    try:
        apply()
    except FixTooLate as e:
        _refuse(str(e), version)
    return STATUS


def require(allow_unfixed: bool, has_heightfield: bool = True, status: FixStatus | None = None) -> FixStatus:
    """Training's check: the fix is in place, or there is no heightfield, or the user opted out
    (``allow_unfixed_hfield=true``, or ``DHIM_MJW_HFIELD_FIX=0``, which gives state "disabled").
    Raises ``UnfixedHeightfield`` with what to do otherwise; warns when running unfixed."""
    st = status or STATUS or ensure()
    if st.applied or not has_heightfield:
        return st
    if st.state == "disabled" or allow_unfixed:
        warnings.warn(f"training on a heightfield WITHOUT dhim's mujoco-warp fix ({st.describe()}; opted out by "
                      f"{'DHIM_MJW_HFIELD_FIX=0' if st.state == 'disabled' else 'allow_unfixed_hfield=true'}): "
                      f"{UNFIXED_CONSEQUENCE}. Recorded in the checkpoint, config.yaml and TensorBoard "
                      "(Sim/mjw_hfield_fix).", RuntimeWarning, stacklevel=2)
        return st
    raise UnfixedHeightfield(
        f"refusing to train on a heightfield: {st.describe()}.\n"
        "Without it, worlds far from the terrain's centre get metres of fake penetration and are thrown out at "
        "10-150 m/s (dhim/sim/mjw_fixes.py, docs/upstream/mujoco_warp_hfield_witness.md).\n"
        f"What to do: install a mujoco-warp the fix was checked on ({', '.join(KNOWN_SOURCES)}: "
        "pip install 'mujoco-warp>=4.0,<4.2'); or, if this release fixed the bug (check with "
        f"{ENV_VAR}=0 python -m pytest tests/test_hfield_witness.py), opt out with allow_unfixed_hfield=true "
        f"(or {ENV_VAR}=0); or train on terrain=plane.")


def unfixed_warning(has_heightfield: bool = True, status: FixStatus | None = None) -> str | None:
    """The one line evaluation and replay (dhim-evaluate, dhim-play) print on stderr when they
    simulate a heightfield without the fix: its state (``FixStatus.describe``, as training reports
    it) and why their numbers cannot be trusted. None when the fix is in place or there is no
    heightfield. They do not refuse (unlike training, ``require``): one may evaluate unfixed on
    purpose, e.g. to compare, or with a mujoco-warp that fixed the bug."""
    st = status or STATUS or ensure()
    if st.applied or not has_heightfield:
        return None
    return (f"[dhim] WARNING: {st.describe()}. On a heightfield {UNFIXED_CONSEQUENCE}: falls, survival and "
            "landing numbers of this run cannot be trusted (dhim/sim/mjw_fixes.py)")
