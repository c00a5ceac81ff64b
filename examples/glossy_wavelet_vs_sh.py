"""Glossy PRT accuracy: SH glossy matrices against separable-BRDF wavelets near a sun's highlight (issue 27).

    python examples/glossy_wavelet_vs_sh.py [--out out/glossy_wavelet] [--quick]

The scene of examples/wavelet_vs_sh.py: a sphere over a plane (one mesh, so the sphere shadows the plane)
under a blue sky with a 2.5 degree sun, resampled area-weighted to an N x N x 6 cube
(:func:`prtkit.lights.wavelet.environment_cube`).  The material is prtkit's glossy one, D = 0.3 diffuse plus
S = 0.7 times the Phong lobe (E + 1)/(2 pi) max(R.w, 0)^E about the reflected view direction R (Sloan 2002's
convention, no further cosine), at E = 50 and 200, seen from three eye points.

The reference is written here, not through prtkit's product code: per vertex, a direct sum over 2 x 2
sub-texels of every cube texel of light x visibility (its own shadow rays through the Embree scene) x
(D/pi max(n.w, 0) + S lobe) x solid angle.  Against it, the relative RMS error of the exit radiance (all
channels) over every vertex ("overall") and over the highlight (the vertices where the reference's
channel mean exceeds half its maximum, per lobe and view) of

* SH glossy, orders 5..10, twice: "SH glossy order N", the shadowed transfer matrices
  M_ij = sum_w y_i(w) V(w) y_j(w) dw integrated here over the reference's own directions and visibility (the
  SH truncation alone, as examples/wavelet_vs_sh.py measures it for diffuse), and "SH glossy bake (R rays)
  order N", prtkit's own Monte Carlo bake at that order (:func:`prtkit.transfer.bake_glossy`, R rays a
  vertex; the baker goes to order 10, docs/glossy.md), the truncation plus the bake's sampling; both with
  the light projected to SH from the same cube and relit with prtkit's :func:`prtkit.relight.relight_glossy`;
* separable wavelets: a glossy wavelet bake with K = 8 BRDF terms per lobe (``prtkit bake --basis wavelet
  --material glossy``), relit with its first K' = 1, 2, 4, 8 terms and the light's 50, 200 and 1000 largest
  wavelet terms (area weighting);
* triple products (Ng 2004; :func:`prtkit.kinds.wavelet.triple.relight_triple_bake`): one shadowed diffuse
  wavelet bake shaded with the lobe chosen at relight, light, visibility and BRDF each cut to T = 50 and 200
  terms.

Writes glossy_wavelet_vs_sh.md (the table), .json (the same numbers, the timings), .npz (the mesh, the
light cube, every reference and relit radiance: ref_E_VIEW, sh_ORDER_E_VIEW, sh_bake_ORDER_E_VIEW,
wavelet_K_TERMS_E_VIEW, triple_T_E_VIEW) and
glossy_wavelet_vs_sh_highlight.png (per lobe: reference | best SH | best wavelet, drawn with
prtkit.runtimes.gl from the per-vertex radiance toward the first eye); prints the table.  ``--quick`` (the
tests' small mode: cube 8, 163 vertices, 512 rays a vertex) lists the same methods and orders.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from prtkit import sh  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from wavelet_vs_sh import scene, sky_sun  # noqa: E402

D, S = 0.3, 0.7
EXPONENTS = (50.0, 200.0)
EYES = ((0.0, 2.5, 5.0), (4.0, 2.0, 3.0), (-3.0, 3.5, 3.5))
SH_ORDERS = tuple(range(5, 11))
WAVELET_KS = (1, 2, 4, 8)  # 16 and 32 (docs/wavelet.md) double and quadruple the bake
WAVELET_TERMS = (50, 200, 1000)
TRIPLE_TERMS = (50, 200)  # 1000 measures as 200 (docs/wavelet.md) at twice the time


def visibility(mesh, dirs):
    """(V, P) bool: the direction is above the tangent plane and unoccluded (Embree, its own rays)."""
    from prtkit.geometry.raycast import RayScene, ray_epsilon

    rs = RayScene(mesh.positions, mesh.faces)
    eps = ray_epsilon(float(np.linalg.norm(np.ptp(mesh.positions, axis=0))))
    vis = np.zeros((mesh.n_vertices, len(dirs)), bool)
    for v in range(mesh.n_vertices):
        n, p = mesh.normals[v], mesh.positions[v]
        up = np.nonzero(dirs @ n > 0)[0]
        o = np.repeat((p + eps * n)[None], len(up), 0).astype(np.float32)
        vis[v, up] = ~rs.occluded(o, dirs[up].astype(np.float32))
    return vis


def sh_matrices(vis, dirs, omega, order):
    """Shadowed glossy transfer matrices (V, 1, n^2, n^2) float32 by quadrature over the visible directions."""
    from threadpoolctl import threadpool_limits

    y = sh.eval_basis(dirs, order).astype(np.float32)
    yw = y * omega[:, None].astype(np.float32)
    with threadpool_limits(1, user_api="blas"):  # small products: threads cost more than they give here
        return np.stack([(yw[v].T @ y[v])[None] for v in vis])


def reference(mesh, vis, dirs, omega, radiance, eye, exponent):
    """Exit radiance (V, 3) toward ``eye``: sum over directions of L x V x (D/pi cos + S Phong lobe) x dw."""
    out = np.zeros((mesh.n_vertices, 3))
    for v in range(mesh.n_vertices):
        n, p = mesh.normals[v], mesh.positions[v]
        view = (np.asarray(eye) - p) / np.linalg.norm(np.asarray(eye) - p)
        r = 2 * np.dot(n, view) * n - view
        idx = np.nonzero(vis[v])[0]
        d = dirs[idx]
        f = D / math.pi * (d @ n) + S * (exponent + 1) / (2 * math.pi) * np.maximum(d @ r, 0.0) ** exponent
        out[v] = (f * omega[idx]) @ radiance[idx]
    return out


def rel(b, ref, mask) -> float:
    return float(np.sqrt(np.sum((b[mask] - ref[mask]) ** 2) / np.sum(ref[mask] ** 2)))


def render_panels(mesh, rows, eye, path, px: int) -> None:
    """Rows of pictures side by side, each drawn from per-vertex radiance with prtkit.runtimes.gl."""
    from prtkit.runtimes import gl as render

    cam = render.Camera(tuple(eye), (0.0, 0.7, 0.0), px, px, 40.0, 0.1, 20.0)
    fig, axes = plt.subplots(len(rows), 3, figsize=(12, 4.3 * len(rows)), squeeze=False)
    with render.OffscreenRenderer(px, px) as r:
        gm = render.ColorMesh(r, mesh.positions, mesh.faces)
        for ax_row, panels in zip(axes, rows):
            p99 = float(np.percentile(panels[0][1], 99.5))
            ev = -math.log2(max(p99, 1e-6))
            for ax, (title, rad) in zip(ax_row, panels):
                ax.imshow(r.render(gm, rad.astype(np.float32), cam, exposure=ev, background=(0.1, 0.1, 0.1)))
                ax.set_title(title, fontsize=9)
                ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def markdown(rows, meta) -> str:
    lines = [
        f"Glossy PRT error against a direct sum ({meta['vertices']} vertices, cube {meta['cube']}^2 x 6, "
        f"sky + 2.5 deg sun, D = {D}, S = {S}, {len(EYES)} views).  Relative RMS, mean over the views; "
        "highlight: vertices where the reference exceeds half its maximum.",
        "",
        "| method | terms | Phong 50 highlight | Phong 50 overall | Phong 200 highlight | Phong 200 overall |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        cells = [f"{r['err'][f'{e:g}'][k]:.3f}" for e in EXPONENTS for k in ("highlight", "overall")]
        lines.append(f"| {r['method']} | {r['terms']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    from prtkit import wavelet
    from prtkit.kinds.wavelet.build import bake_wavelet_mesh
    from prtkit.kinds.wavelet.triple import relight_triple_bake, triple_material
    from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh, relight_wavelet_glossy_bake
    from prtkit.lights.wavelet import cube_light, environment_cube
    from prtkit.relight.glossy import relight_glossy
    from prtkit.transfer import BakeOptions, GlossyMaterial, bake_glossy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "glossy_wavelet")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (tests)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        n, grid, rings, sh_rays, orders, px, sky_h = 8, 7, 8, 512, SH_ORDERS, 160, 128
    else:
        n, grid, rings, sh_rays, orders, px, sky_h = 32, 9, 14, 2048, SH_ORDERS, 320, 256
    terms = [t for t in WAVELET_TERMS if t <= 6 * n * n]
    t0 = time.perf_counter()
    mesh = scene(grid, rings)
    cube = environment_cube(sky_sun(sky_h), n)
    dirs, omega = wavelet.supersample(n, 2)
    dirs, omega = dirs.reshape(-1, 3), omega.reshape(-1)
    radiance = np.repeat(cube.reshape(-1, 3), 4, axis=0)  # the cube's texel radiance on its sub-texels
    vis = visibility(mesh, dirs)
    refs = {
        (e, i): reference(mesh, vis, dirs, omega, radiance, eye, e) for e in EXPONENTS for i, eye in enumerate(EYES)
    }
    timings = {"reference_s": time.perf_counter() - t0}

    t = time.perf_counter()
    m_all = sh_matrices(vis, dirs, omega, max(orders))
    timings["sh_quadrature_s"] = time.perf_counter() - t
    m_bake = {}
    for o in orders:  # one bake per order, as `prtkit bake --material glossy --order N` makes it
        t = time.perf_counter()
        m_bake[o] = bake_glossy(
            mesh, GlossyMaterial("phong", EXPONENTS[0], (D,) * 3, (S,) * 3),
            BakeOptions(mode="shadowed", order=o, rays=sh_rays, quiet=True),
        ).transfer  # fmt: skip
        timings[f"sh_bake_{o}_s"] = time.perf_counter() - t
    lsh = sh.eval_basis(dirs, max(orders)).T @ (radiance * omega[:, None])
    t = time.perf_counter()
    light = cube_light(cube)
    bakes = {
        e: bake_wavelet_glossy_mesh(
            mesh,
            BakeOptions(mode="shadowed", quiet=True),
            lobe=f"phong:{e:g}",
            diffuse=D,
            specular=S,
            brdf_terms=max(WAVELET_KS),
            cube_size=n,
            bits=16,
        )  # fmt: skip
        for e in EXPONENTS
    }
    timings["wavelet_bake_s"] = time.perf_counter() - t

    def table_row(method, nterms, relit):
        err: dict = {}
        for e in EXPONENTS:
            hl, al = [], []
            for i in range(len(EYES)):
                ref = refs[(e, i)]
                mask = ref.mean(1) > 0.5 * ref.mean(1).max()
                b = relit(e, i)
                hl.append(rel(b, ref, mask))
                al.append(rel(b, ref, np.ones(len(ref), bool)))
            err[f"{e:g}"] = {"highlight": float(np.mean(hl)), "overall": float(np.mean(al))}
        return {"method": method, "terms": nterms, "err": err}

    rows, relit_sh, relit_wav = [], {}, {}
    for order, m in [(o, m_all[:, :, : o * o, : o * o]) for o in orders] + [(-o, m_bake[o]) for o in orders]:

        def sh_relit(e, i, m=m, order=order):
            mat = GlossyMaterial("phong", e, (D,) * 3, (S,) * 3)
            b = relight_glossy(m, lsh[: order * order], mesh.normals, mesh.positions, EYES[i], mat)
            relit_sh[(order, e, i)] = b
            return b

        name = f"SH glossy order {order}" if order > 0 else f"SH glossy bake ({sh_rays} rays) order {-order}"
        rows.append(table_row(name, order * order, sh_relit))
    for k in WAVELET_KS:
        for nt in terms:
            lt = light.terms(nt, "area")

            def wav_relit(e, i, k=k, nt=nt, lt=lt):
                b = relight_wavelet_glossy_bake(bakes[e], lt, EYES[i], brdf_terms=k)
                relit_wav[(k, nt, e, i)] = b
                return b

            rows.append(table_row(f"separable wavelet K = {k}", f"{nt} x {k}", wav_relit))
    t = time.perf_counter()
    diffuse_bake = bake_wavelet_mesh(mesh, BakeOptions(mode="shadowed", quiet=True), cube_size=n, bits=16)
    relit_tri: dict = {}
    for nt in [x for x in TRIPLE_TERMS if x <= 6 * n * n]:
        lt = light.terms(nt, "area")

        def tri_relit(e, i, nt=nt, lt=lt):
            mat = triple_material("glossy", f"phong:{e:g}", specular=S, diffuse=D)
            b = relight_triple_bake(diffuse_bake, lt, mat, EYES[i], terms=nt)
            relit_tri[(nt, e, i)] = b
            return b

        rows.append(table_row("triple product", nt, tri_relit))
    timings["triple_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    meta = {"vertices": int(mesh.n_vertices), "cube": n, "eyes": [list(e) for e in EYES], "sh_rays": sh_rays}
    table = markdown(rows, meta)
    (args.out / "glossy_wavelet_vs_sh.md").write_text(table, encoding="utf-8")
    (args.out / "glossy_wavelet_vs_sh.json").write_text(
        json.dumps({"meta": meta, "timings": timings, "rows": rows}, indent=1), encoding="utf-8"
    )
    print(table)
    arrays = {"positions": mesh.positions, "normals": mesh.normals, "faces": mesh.faces, "cube": cube}
    arrays.update({f"ref_{e:g}_{i}": r for (e, i), r in refs.items()})
    arrays.update({f"sh_{o}_{e:g}_{i}" if o > 0 else f"sh_bake_{-o}_{e:g}_{i}": b for (o, e, i), b in relit_sh.items()})
    arrays.update({f"triple_{nt}_{e:g}_{i}": b for (nt, e, i), b in relit_tri.items()})
    arrays.update({f"wavelet_{k}_{nt}_{e:g}_{i}": b for (k, nt, e, i), b in relit_wav.items()})
    np.savez_compressed(args.out / "glossy_wavelet_vs_sh.npz", **arrays)

    panels = []
    for e in EXPONENTS:
        key = f"{e:g}"
        best_sh = min(
            (r for r in rows if r["method"].startswith("SH glossy order")), key=lambda r: r["err"][key]["highlight"]
        )
        best_w = min((r for r in rows if r["method"].startswith("sep")), key=lambda r: r["err"][key]["highlight"])
        o = int(best_sh["method"].split()[-1])
        k, nt = int(best_w["method"].split()[-1]), int(best_w["terms"].split()[0])
        panels.append(
            [
                (f"Phong {key}: reference (direct sum)", refs[(e, 0)]),
                (f"SH order {o}, highlight err {best_sh['err'][key]['highlight']:.3f}", relit_sh[(o, e, 0)]),
                (f"wavelet K={k}, {nt} terms, err {best_w['err'][key]['highlight']:.3f}", relit_wav[(k, nt, e, 0)]),
            ]
        )
    render_panels(mesh, panels, EYES[0], args.out / "glossy_wavelet_vs_sh_highlight.png", px)
    print("timings: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
    print(f"wrote {args.out / 'glossy_wavelet_vs_sh.md'}, .json, .npz, glossy_wavelet_vs_sh_highlight.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
