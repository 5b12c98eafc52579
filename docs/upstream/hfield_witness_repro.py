"""Standalone repro: mujoco-warp's heightfield witness point is wrong far from the heightfield's
centre (float32 cancellation in ``collision_gjk._tri_affine_coord``, evaluated in the
heightfield's frame). Needs only mujoco, mujoco_warp (and warp, its dependency).

    python hfield_witness_repro.py [--device cpu|cuda:0] [--with-fix]

A flat 120 m x 120 m heightfield (0.1 m cells, prisms 0.5 m tall), centred at the world origin.
Free spheres of radius 2 cm, each sunk 3 cm deep (centre 1 cm below the surface: the EPA path,
``_epa_witness``), at growing distances from the heightfield's centre. One mujoco-warp step
(and, for reference, one C MuJoCo step from the same state). Printed per distance from the
centre, the worst of its spheres: the contact distance (should be -0.03 m) and the speed after
the step (C MuJoCo: ~0.4 m/s), and how many left faster than 5 m/s; then the deepest wrong
contacts with their normals; then ``_tri_affine_coord`` itself on a 0.1 m triangle at the same
distances, against float64.

``--with-fix`` rebinds ``_tri_affine_coord`` to the same function evaluated on the triangle and
point translated to the triangle's first corner (the proposed fix) before any kernel is built.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
import warp as wp

import mujoco_warp as mjw
from mujoco_warp._src import collision_gjk

RADIUS, DEPTH, HALF, CELL, PRISM = 0.02, 0.03, 60.0, 0.1, 0.5
# distances from the centre; PER_DISTANCE spheres at each, in directions 38-52 degrees and at
# random places inside their cells (where the witness point falls decides whether it goes wrong)
DISTANCES = [0.05, 10.0, 30.0, 50.0, 70.0, 81.0]
PER_DISTANCE = 16


def sphere_positions() -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(0)
    out = []
    for r in DISTANCES:
        for k in range(PER_DISTANCE):
            ang = np.deg2rad(38.0 + 14.0 * k / (PER_DISTANCE - 1))  # 81 m stays inside the 60 m half-size
            dx, dy = rng.uniform(0.0, CELL, 2)
            z = RADIUS - DEPTH  # the sphere's centre 1 cm below the surface z = 0
            out.append((r * np.cos(ang) + dx, r * np.sin(ang) + dy, z))
    return out


def model() -> mujoco.MjModel:
    n = int(round(2 * HALF / CELL)) + 1
    bodies = []
    for i, (x, y, z) in enumerate(sphere_positions()):
        bodies.append(f'<body name="b{i}" pos="{x:.4f} {y:.4f} {z:.4f}"><freejoint/>'
                      f'<geom type="sphere" size="{RADIUS}" mass="1" contype="0" conaffinity="1"/></body>')
    xml = f"""
<mujoco>
  <option timestep="0.005"/>
  <asset><hfield name="hf" nrow="{n}" ncol="{n}" size="{HALF} {HALF} {PRISM} 1.0"/></asset>
  <worldbody>
    <geom type="hfield" hfield="hf" pos="0 0 {-PRISM}" contype="1" conaffinity="0"/>
    {''.join(bodies)}
  </worldbody>
</mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    m.hfield_data[:] = 1.0  # the top at z = 0 everywhere ...
    m.hfield_data[0] = 0.0  # ... but one corner vertex, so the prisms are 0.5 m tall (a terrain's relief)
    return m


@wp.func
def _tri_affine_coord_local(v1: wp.vec3, v2: wp.vec3, v3: wp.vec3, p: wp.vec3) -> wp.vec3:
    return _ORIG(wp.vec3(0.0, 0.0, 0.0), v2 - v1, v3 - v1, p - v1)


_ORIG = collision_gjk._tri_affine_coord


@wp.kernel
def _affine(tri: wp.array(dtype=wp.vec3), p: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    out[i] = collision_gjk._tri_affine_coord(tri[3 * i], tri[3 * i + 1], tri[3 * i + 2], p[i])


def affine_errors(device: str) -> np.ndarray:
    tris, pts = [], []
    lam = np.array([0.2, 0.3, 0.5])
    for r in DISTANCES:
        a = np.array([r * np.cos(0.77), r * np.sin(0.77), 0.0])
        b, c = a + [CELL, 0.0, 0.004], a + [0.0, CELL, -0.003]
        tris += [a, b, c]
        pts.append(lam[0] * a + lam[1] * b + lam[2] * c + [0.0, 0.0, -0.012])
    tri = wp.array(np.array(tris, np.float32), dtype=wp.vec3, device=device)
    p = wp.array(np.array(pts, np.float32), dtype=wp.vec3, device=device)
    out = wp.zeros(len(pts), dtype=wp.vec3, device=device)
    wp.launch(_affine, dim=len(pts), inputs=[tri, p, out], device=device)
    return np.abs(out.numpy() - lam).max(-1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--with-fix", action="store_true")
    args = ap.parse_args()
    if args.with_fix:  # before any kernel is built: warp resolves the global at build time
        collision_gjk._tri_affine_coord = _tri_affine_coord_local
    from importlib.metadata import version

    print(f"mujoco {mujoco.__version__}, mujoco_warp {version('mujoco-warp')}, warp {wp.config.version}, "
          f"device {args.device}, fix {'ON' if args.with_fix else 'off'}")
    mjm = model()
    mjd = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, mjd)
    with wp.ScopedDevice(args.device):
        m = mjw.put_model(mjm)
        d = mjw.put_data(mjm, mjd, nworld=1, nconmax=1024, njmax=4096)
        mjw.step(m, d)
        wp.synchronize()
        qvel = d.qvel.numpy()[0]
        nc = int(d.nacon.numpy()[0])
        geom = d.contact.geom.numpy()[:nc]
        dist = d.contact.dist.numpy()[:nc]
        frame = d.contact.frame.numpy()[:nc]
        cpos = d.contact.pos.numpy()[:nc]
    mujoco.mj_step(mjm, mjd)  # the C engine (float64), same state
    print(f"{PER_DISTANCE} spheres per distance, each 3 cm deep; worst of them (C MuJoCo: same state, float64)")
    print(f"{'from centre [m]':>16} {'mjw min dist [m]':>17} {'mjw max speed [m/s]':>20} {'mjw > 5 m/s':>12} "
          f"{'C min dist [m]':>15} {'C max speed [m/s]':>18}")
    for j, r in enumerate(DISTANCES):
        dmin, smax, nbad, cmin, csmax = np.inf, 0.0, 0, np.inf, 0.0
        for i in range(j * PER_DISTANCE, (j + 1) * PER_DISTANCE):
            gid = int(mjm.body_geomadr[mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, f"b{i}")])
            dmin = min([dmin] + [float(dist[k]) for k in range(nc) if gid in geom[k]])
            cmin = min([cmin] + [mjd.contact[k].dist for k in range(mjd.ncon) if gid in mjd.contact[k].geom])
            speed = float(np.linalg.norm(qvel[6 * i:6 * i + 3]))
            smax, nbad = max(smax, speed), nbad + (speed > 5.0)
            csmax = max(csmax, float(np.linalg.norm(mjd.qvel[6 * i:6 * i + 3])))
        print(f"{r:16.2f} {dmin:17.4f} {smax:20.3f} {nbad:>9d}/{PER_DISTANCE} {cmin:15.4f} {csmax:18.3f}")
    bad = [k for k in range(nc) if dist[k] < -0.1]  # true depth: 3 cm
    print(f"mjw contacts deeper than 0.1 m: {len(bad)} of {nc}")
    for k in sorted(bad, key=lambda k: dist[k])[:3]:
        radial = np.append(cpos[k, :2] / np.linalg.norm(cpos[k, :2]), 0.0)
        print(f"  dist {dist[k]:8.4f} m at {np.linalg.norm(cpos[k, :2]):5.1f} m from the centre, normal "
              f"{np.round(frame[k, 0], 3)}, |cos(normal, radial line)| = {abs(np.dot(frame[k, 0], radial)):.3f}")
    err = affine_errors(args.device)
    print("_tri_affine_coord max abs error of the coordinates (0.1 m triangle, float64 reference):")
    for r, e in zip(DISTANCES, err):
        print(f"{r:16.2f} m from the centre: {e:.2e}")


if __name__ == "__main__":
    main()
