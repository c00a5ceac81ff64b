"""The far proxy of rasterised self-shadow (issue 28): error and seconds per frame of no proxy, the vertex-
clustered proxy and the full rasterisation, side by side in one run.

The bending tube of ``prtkit.kinds.ldprt.skin_files`` (121 x 48 = 5808 vertices, 11520 triangles; quick:
61 x 32) skinned to its full 100 degree bend.  Reference: an Embree shadowed bake of the pose with 4096 rays
(quick: 2048), every triangle.  Rows: R = 0.1 with no proxy (far geometry casts no shadow), R = 0.1 with the
proxy of ``prtkit relight/animate --raster-proxy mesh`` (``proxy_faces_of``, 250 and 1000 triangles, posed
with the mesh), the proxy's default radius (about one proxy triangle), and every triangle for every vertex
(no radius: O(V x F)).  Error: RMS of the transfer minus the reference, relative to the reference's RMS.
Only the ratios of seconds within one run mean anything on a loaded machine.
"""

from __future__ import annotations

import time

import numpy as np

ORDER = 3
RADIUS = 0.1


def _posed(rings: int, around: int):
    import tempfile
    from pathlib import Path

    from prtkit.geometry import finish_mesh
    from prtkit.kinds.ldprt.animate_raster import skin_frames
    from prtkit.kinds.ldprt.glb import save_ldprt_glb
    from prtkit.kinds.ldprt.model import fit_ldprt
    from prtkit.kinds.ldprt.skin import load_animated_ldprt
    from prtkit.kinds.ldprt.skin_files import bending_tube
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions

    pos, faces, skin = bending_tube(rings=rings, around=around)
    sh = bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=ORDER, rays=16, quiet=True))
    with tempfile.TemporaryDirectory() as d:
        save_ldprt_glb(Path(d) / "tube.glb", fit_ldprt(sh, 1, iterations=0), skin)
        anim = load_animated_ldprt(Path(d) / "tube.glb")
    p, n, _ = skin_frames(anim, [anim.duration / 2])  # the full bend
    return anim.bake, p[0], n[0], anim.bake.faces.astype(np.int64)


def run(quick: bool = False) -> dict:
    from prtkit.geometry import Mesh
    from prtkit.kinds.ldprt.raster_shadow import proxy_faces_of, proxy_radius
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions
    from prtkit.transfer.hemi_raster import raster_transfer

    bake, p, n, faces = _posed(*((60, 32) if quick else (120, 48)))
    opt = BakeOptions(mode="shadowed", order=ORDER, rays=2048 if quick else 4096, seed=7, quiet=True)
    ref = bake_mesh(Mesh(p, faces, n), opt).transfer.astype(np.float64)
    scale = float(np.sqrt(np.mean(ref**2)))
    raster_transfer(p[:8], n[:8], faces[:1] * 0, ORDER, radius=RADIUS, proxy_mesh=(p, faces[:1]))  # compile

    def row(name: str, radius, coarse) -> dict:
        t0 = time.perf_counter()
        mesh = None if coarse is None else (p, coarse)
        got = raster_transfer(p, n, faces, ORDER, radius=radius, proxy_mesh=mesh).astype(np.float64)
        sec = time.perf_counter() - t0
        err = float(np.sqrt(np.mean((got - ref) ** 2))) / scale
        return {"case": name, "radius": radius, "proxy_triangles": 0 if coarse is None else len(coarse),
                "error": err, "seconds": sec}  # fmt: skip

    rows = [row(f"R={RADIUS}, no proxy", RADIUS, None)]
    for budget in (250, 1000):
        coarse = proxy_faces_of(bake, "mesh", budget)
        rows.append(row(f"R={RADIUS}, proxy {budget}", RADIUS, coarse))
    coarse = proxy_faces_of(bake, "mesh", 1000)
    r_auto = proxy_radius(bake, None, coarse)
    rows.append(row(f"R={r_auto:.3f} (default), proxy 1000", r_auto, coarse))
    rows.append(row("full (no radius)", None, None))
    full = rows[-1]["seconds"]
    print(f"bent tube, {len(p)} vertices, {len(faces)} triangles; error vs Embree {opt.rays} rays:")
    for r in rows:
        r["full_over_this"] = full / r["seconds"]
        print(f"  {r['case']:32s} error {r['error']:.4f}, {r['seconds']:.3f} s ({r['full_over_this']:.1f}x faster "
              "than full)")  # fmt: skip
    return {"vertices": len(p), "triangles": len(faces), "rows": rows}


if __name__ == "__main__":
    import sys

    run(quick="--quick" in sys.argv)
