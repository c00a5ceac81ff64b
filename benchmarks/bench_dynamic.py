"""Dynamic scenes benchmark (issue 16): SH exponentiation against the product chain, and the demo's frame time.

Side by side in one run:

* visibility of V = 4096 receivers from k = 1, 4, 16, 32 blocker spheres at order 4: OL and hybrid
  exponentiation (Ren et al. 2006) against the chain of k - 1 triple products, ms and the ratio
  (Ren reports >= 10x; the target is >= 10x at 16 blockers, order 4);
* accuracy table: for random blocker sets around a receiver, the relative L2 error of the SH
  visibility and the error of the shaded value (white diffuse, normal +Y, constant light) against
  ray tracing (exact ray-sphere tests on 18k directions, projected by quadrature);
* the bunny's sphere sets (K = 1, 4, 8, 16): union volume against the mesh, and the floor's shadow against
  an Embree bake with the bunny mesh as blocker;
* the demo scene (tools/make_demo_scene.py: three balls and the bunny, K = 6 spheres each, a point light):
  ms per frame with OL, hybrid and the product chain.

``run(quick=True)`` is a smoke check (fewer receivers, k up to 16, no demo scene).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from .timing import best

ROOT = Path(__file__).resolve().parent.parent


def _blockers(k: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    d = rng.normal(size=(k, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return d * rng.uniform(1.2, 3.0, (k, 1)), rng.uniform(0.3, 1.0, k)


def _ray_traced(centers: np.ndarray, radii: np.ndarray, order: int) -> tuple[np.ndarray, float]:
    """SH visibility at the origin by exact ray-sphere tests, and the shaded value (1/pi) int_{y>0} V cos."""
    from prtkit.sh import gauss_legendre, project

    q = gauss_legendre(96)
    t = q.dirs @ centers.T
    hit = (t > 0) & (np.sum(centers**2, axis=1)[None] - t * t < radii[None] ** 2)
    vis = (~hit.any(axis=1)).astype(float)
    cos = np.clip(q.dirs[:, 1], 0.0, None)
    return project(vis, q.dirs, q.weights, order), float(np.sum(q.weights * vis * cos) / math.pi)


def _shade_sh(vis: np.ndarray, order: int) -> float:
    from prtkit.sh import rotate_zonal

    a = np.array([math.pi, 2 * math.pi / 3, math.pi / 4, 0.0, -math.pi / 24, 0.0, math.pi / 64, 0.0])[:order]
    cosine = rotate_zonal(a / np.sqrt(4 * math.pi / (2 * np.arange(order) + 1)), np.array([0.0, 1.0, 0.0]))
    return float(cosine @ vis / math.pi)


def run(quick: bool = False) -> dict:
    from prtkit.sh import sphere_visibility, sphere_visibility_product

    order = 4
    rng = np.random.default_rng(0)
    n_recv = 512 if quick else 4096
    ks = (1, 4, 16) if quick else (1, 4, 16, 32)
    timing = {}
    pts = rng.normal(size=(n_recv, 3)) * 0.2
    for k in ks:
        c, r = _blockers(k, rng)
        t_ol = best(lambda: sphere_visibility(pts, c, r, order, "ol"))
        t_hy = best(lambda: sphere_visibility(pts, c, r, order, "hybrid"))
        t_ch = best(lambda: sphere_visibility_product(pts, c, r, order), 3)
        timing[k] = {
            "ol_ms": 1e3 * t_ol,
            "hybrid_ms": 1e3 * t_hy,
            "chain_ms": 1e3 * t_ch,
            "chain/ol": t_ch / t_ol,
            "chain/hybrid": t_ch / t_hy,
        }
    print(f"visibility of {n_recv} receivers, order {order} (ms; ratio = product chain / exponentiation)")
    print("   k      OL   hybrid    chain  chain/OL  chain/hyb")
    for k, v in timing.items():
        print(
            f"{k:4d} {v['ol_ms']:7.1f} {v['hybrid_ms']:8.1f} {v['chain_ms']:8.1f} {v['chain/ol']:9.1f} "
            f"{v['chain/hybrid']:10.1f}"
        )

    accuracy = {}
    trials = 4 if quick else 12
    for k in ks:
        errs: dict[str, list[float]] = {"ol": [], "hybrid": [], "chain": []}
        shade: dict[str, list[float]] = {"ol": [], "hybrid": [], "chain": []}
        for _ in range(trials):
            c, r = _blockers(k, rng)
            ref, ref_b = _ray_traced(c, r, order)
            for name in errs:
                if name == "chain":
                    v = sphere_visibility_product(np.zeros((1, 3)), c, r, order)[0]
                else:
                    v = sphere_visibility(np.zeros((1, 3)), c, r, order, name)[0]
                errs[name].append(float(np.linalg.norm(v - ref) / np.linalg.norm(ref)))
                shade[name].append(abs(_shade_sh(v, order) - ref_b))
        accuracy[k] = {f"{n}_vis_l2": float(np.mean(e)) for n, e in errs.items()}
        accuracy[k].update({f"{n}_shade_abs": float(np.mean(e)) for n, e in shade.items()})
    print("accuracy against ray tracing (mean of trials): relative L2 of SH visibility | |shade error|")
    print("   k      OL  hybrid   chain |     OL  hybrid   chain")
    for k, a in accuracy.items():
        print(
            f"{k:4d} {a['ol_vis_l2']:7.3f} {a['hybrid_vis_l2']:7.3f} {a['chain_vis_l2']:7.3f} | "
            f"{a['ol_shade_abs']:6.3f} {a['hybrid_shade_abs']:7.3f} {a['chain_shade_abs']:7.3f}"
        )

    result = {"order": order, "receivers": n_recv, "timing": timing, "accuracy": accuracy}
    if not quick:
        result["bunny_spheres"] = _bunny_spheres()
        result["demo"] = _demo_scene()
    return result


def _bunny_spheres() -> dict:
    """Sphere sets of the bunny (K = 1, 4, 8, 16): volume outside the mesh, and the floor's shadow error.

    The floor under the bunny is shaded with the bunny's spheres as the only blockers (OL, order 4,
    constant light) and compared with an Embree bake of the floor with the bunny mesh as blocker.
    """
    from prtkit.geometry import RayScene, finish_mesh, load_mesh
    from prtkit.geometry.spheres import fit_spheres
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.relight.dynamic import shade_shadowed
    from prtkit.sh import sphere_visibility
    from prtkit.transfer import BakeOptions

    bunny = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    lo, hi = bunny.positions.min(0), bunny.positions.max(0)
    n = 24
    t = np.linspace(-0.3, 0.9, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")
    fv = np.stack([x.ravel(), np.full(x.size, lo[1] - 0.01), z.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    floor = finish_mesh("floor", fv, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]))
    light = np.zeros((16, 3))
    light[0] = np.sqrt(4 * np.pi)  # constant radiance 1
    ref = bake_mesh(floor, BakeOptions(mode="shadowed", order=4, rays=2048), blockers=[bunny]).transfer[:, 0] @ light
    own = bake_mesh(floor, BakeOptions(mode="shadowed", order=4, rays=2048)).transfer
    rng = np.random.default_rng(0)
    probe = lo + rng.random((20000, 3)) * (hi - lo)
    scene = RayScene(bunny.positions, bunny.faces)
    dirs = rng.normal(size=(len(probe), 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    prim, _, _, _ = scene.intersect(probe, dirs)
    inside = np.zeros(len(probe), bool)
    hit = prim >= 0
    inside[hit] = np.einsum("ij,ij->i", scene.face_normal[prim[hit]], dirs[hit]) > 0
    out = {}
    print("bunny sphere sets: union volume / mesh volume, shadow on the floor against Embree (max, mean abs)")
    for k in (1, 4, 8, 16):
        s = fit_spheres(bunny, k, seed=0)
        # Union volume by Monte Carlo in the spheres' bounding box; mesh volume from the probes.
        blo, bhi = (s.centers - s.radii[:, None]).min(0), (s.centers + s.radii[:, None]).max(0)
        pts = blo + rng.random((200000, 3)) * (bhi - blo)
        union = s.contains(pts).mean() * np.prod(bhi - blo)
        mesh_volume = inside.mean() * np.prod(hi - lo)
        vis = sphere_visibility(floor.positions, s.centers, s.radii, 4)
        err = np.abs(shade_shadowed(own, vis, light)[:, 0] - ref[:, 0])
        out[k] = {
            "union_over_mesh": float(union / mesh_volume),
            "shadow_max": float(err.max()),
            "shadow_mean": float(err.mean()),
        }
        print(f"  K={k:2d}: {union / mesh_volume:5.2f}x volume, shadow error max {err.max():.3f} mean {err.mean():.4f}")
    return out


def _demo_scene() -> dict:
    import sys

    sys.path.insert(0, str(ROOT / "tools"))
    from make_demo_scene import build
    from prtkit.kinds.dynamic.scene import prepare_scene, shade_frame
    from prtkit.lights import hemisphere
    from prtkit.transfer import BakeOptions

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "demo.glb"
        path.write_bytes(build(4.0, 24))
        ps = prepare_scene(path, BakeOptions(mode="shadowed", order=4, rays=32), spheres=6, cache=False)
    light = hemisphere(1.0, 0.2, order=4)
    out = {"vertices": ps.n_vertices, "spheres": sum(len(o.spheres) for o in ps.objects if o.spheres)}
    for name, kw in (("ol", {"method": "ol"}), ("hybrid", {"method": "hybrid"}), ("chain", {"exact": True})):
        out[f"{name}_ms"] = 1e3 * best(lambda kw=kw: shade_frame(ps, light, 1.0, **kw), 2)
    out["chain/ol"] = out["chain_ms"] / out["ol_ms"]
    print(
        f"demo scene ({out['vertices']} vertices, {out['spheres']} spheres, point light): "
        f"OL {out['ol_ms']:.0f} ms/frame, hybrid {out['hybrid_ms']:.0f}, product chain {out['chain_ms']:.0f} "
        f"({out['chain/ol']:.1f}x)"
    )
    return out


if __name__ == "__main__":
    run()
