"""GPU tracer (issue 19): Warp's Mrays/s against Embree on the same machine, incoherent occlusion rays.

Scene: the bunny subdivided (midpoint, 4 triangles per triangle per level) to about 1M triangles.
Rays: ambient-occlusion rays -- origins at random points on random triangles, offset by the bake's
epsilon along the face normal, cosine-distributed directions about it (incoherent: neighbouring rays
share neither origin nor direction), unbounded ``tfar``.

* With CUDA: 1e8 rays (``--rays``), in launches of 2^22.  Warp is timed twice: the traversal alone
  (rays made on the host once, uploaded before timing, results left on the GPU) and through
  ``WarpScene.occluded`` (numpy in and out, what a bake sees: the copies over PCIe included).
  Embree on all of the machine's cores traces the same rays.
* Without CUDA: Warp's CPU backend (one core) against Embree (one core and all cores), 2e6 rays.

Embree runs twice: through embreex itself (:func:`benchmarks.bench_bake.embreex_scene`) and through its
C API with the compact BVH (``compact=True``, :mod:`prtkit.geometry.embree_compact`, what RayScene picks
from 2^22 faces), each with its build time and its agreement with the other.

The first Warp launch compiles the kernels (a few seconds, then cached by Warp on disk); it is
timed apart.  Results go to out/bench/results.json under ``bench_gpu_tracer`` (``python -m
benchmarks gpu_tracer``) or are printed (``python -m benchmarks.bench_gpu_tracer``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from .bench_bake import embreex_scene

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
CHUNK = 1 << 22


def subdivide(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One midpoint subdivision: every triangle into 4 (shared edge midpoints)."""
    f = np.asarray(faces, np.int64)
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(edges, axis=0, return_inverse=True)
    mid = len(positions) + inv.reshape(3, -1).T  # (F, 3): midpoints of edges 01, 12, 20
    p = np.vstack([positions, 0.5 * (positions[uniq[:, 0]] + positions[uniq[:, 1]])])
    a, b, c = f.T
    ab, bc, ca = mid.T
    nf = np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return p, nf


def scene_of(triangles: int):
    from prtkit.geometry import load_mesh

    m = load_mesh(BUNNY)
    p, f = m.positions, m.faces
    while len(f) * 4 <= triangles * 1.5:
        p, f = subdivide(p, f)
    return p, f


def occlusion_rays(positions, faces, n: int, seed: int):
    """n AO rays (origins (n, 3), dirs (n, 3) float32) from random surface points, cosine about the face normal."""
    from prtkit.geometry import face_normals, ray_epsilon

    rng = np.random.default_rng(seed)
    fn, _ = face_normals(positions, faces)
    tri = rng.integers(0, len(faces), n)
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    w = np.stack([1 - s, s * (1 - r2), s * r2], 1)  # uniform on the triangle
    p = np.einsum("nk,nkd->nd", w, positions[faces[tri]])
    eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
    z = rng.normal(size=(n, 3))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    d = fn[tri] + z  # normal + uniform sphere point: cosine-distributed about the normal
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    return (p + eps * fn[tri]).astype(np.float32), d.astype(np.float32)


def _time(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def run(rays: int | None = None, triangles: int = 1_000_000) -> dict:
    import warp as wp

    from prtkit.geometry import RayScene, default_threads
    from prtkit.geometry.warp_raycast import WarpScene, make_ray_scene

    make_ray_scene(np.eye(3), np.array([[0, 1, 2]]), "warp-cpu")  # initialises Warp quietly
    cuda = wp.is_cuda_available()
    if not cuda:
        triangles = min(triangles, 250_000)
    n_rays = int(rays or (100_000_000 if cuda else 2_000_000))
    positions, faces = scene_of(triangles)
    threads = default_threads()
    out: dict = {"triangles": int(len(faces)), "rays": n_rays, "cuda": bool(cuda), "cpu_threads": threads}
    t_build = time.perf_counter()
    embree = embreex_scene(positions, faces)  # embreex
    out["embree_build_s"] = time.perf_counter() - t_build
    t_build = time.perf_counter()
    compact = RayScene(positions, faces, compact=True)  # Embree's compact BVH through its C API
    out["compact_build_s"] = time.perf_counter() - t_build
    device = "cuda" if cuda else "cpu"
    t_build = time.perf_counter()
    warp_scene = WarpScene(positions, faces, device)
    out["warp_build_s"] = time.perf_counter() - t_build
    out["warp_device"] = str(warp_scene.device) + (f" ({wp.get_device(device).name})" if cuda else "")

    # One fixed chunk of rays, traced n_rays / CHUNK times (making 1e8 rays on the host would be the bottleneck).
    chunk = min(CHUNK, n_rays)
    reps = max(1, n_rays // chunk)
    o, d = occlusion_rays(positions, faces, chunk, 0)
    t = np.full(chunk, np.finfo(np.float32).max, np.float32)
    out["warp_first_call_s"] = _time(lambda: warp_scene.occluded(o[:1024], d[:1024]))  # compile or cache load
    agree = float(np.mean(warp_scene.occluded(o, d) == embree.occluded(o, d, threads=threads)))
    out["agreement"] = agree
    compact.occluded(o[:1024], d[:1024])  # numba compiles the loop once per process
    out["compact_agreement"] = float(
        np.mean(compact.occluded(o, d, threads=threads) == embree.occluded(o, d, threads=threads))
    )
    total = reps * chunk

    emb_all = sum(_time(lambda: embree.occluded(o, d, threads=threads)) for _ in range(reps))
    out["embree_all_cores_Mrays"] = total / emb_all / 1e6
    out["compact_all_cores_Mrays"] = (
        total / sum(_time(lambda: compact.occluded(o, d, threads=threads)) for _ in range(reps)) / 1e6
    )
    if cuda:
        do, dd, dt = (
            wp.array(x, dtype=ty, device=warp_scene.device) for x, ty in ((o, wp.vec3), (d, wp.vec3), (t, float))
        )
        wp.synchronize_device(warp_scene.device)

        def traverse():
            warp_scene.occluded_on_device(do, dd, dt)
            wp.synchronize_device(warp_scene.device)

        traverse()
        out["warp_traversal_Mrays"] = total / sum(_time(traverse) for _ in range(reps)) / 1e6
        out["warp_with_copies_Mrays"] = total / sum(_time(lambda: warp_scene.occluded(o, d)) for _ in range(reps)) / 1e6
    else:
        out["embree_one_core_Mrays"] = (
            total / sum(_time(lambda: embree.occluded(o, d, threads=1)) for _ in range(reps)) / 1e6
        )
        out["compact_one_core_Mrays"] = (
            total / sum(_time(lambda: compact.occluded(o, d, threads=1)) for _ in range(reps)) / 1e6
        )
        out["warp_with_copies_Mrays"] = total / sum(_time(lambda: warp_scene.occluded(o, d)) for _ in range(reps)) / 1e6
    out.update(cpu_scenes())
    parts = [f"{k} {v:.1f}" for k, v in out.items() if k.endswith("_Mrays")]
    print(
        f"  {out['triangles']:,} triangles, {total:.2g} incoherent occlusion rays, Warp on {out['warp_device']}, "
        f"Embree on {threads} threads: " + ", ".join(parts) + f" Mrays/s; Warp's first call "
        f"{out['warp_first_call_s']:.1f} s; visibility agrees on {100 * agree:.3f} % of the rays",
        flush=True,
    )
    return out


def cpu_scenes(triangles: int = 3_600_000, n_rays: int = 1 << 21) -> dict:
    """embreex against the compact scene on a large mesh (where RayScene switches), surface AO rays,
    all cores, best of two interleaved runs each."""
    from prtkit.geometry import RayScene, default_threads

    positions, faces = scene_of(triangles)
    o, d = occlusion_rays(positions, faces, n_rays, 1)
    a, b = embreex_scene(positions, faces), RayScene(positions, faces, compact=True)
    b.occluded(o[:1024], d[:1024])  # numba compiles the loop once per process
    threads = default_threads()
    best = {"embreex": float("inf"), "compact": float("inf")}
    for _ in range(2):
        for name, s in (("embreex", a), ("compact", b)):
            best[name] = min(best[name], _time(lambda s=s: s.occluded(o, d, threads=threads)))
    out = {"large_triangles": int(len(faces))}
    out["large_embreex_Mrays"] = n_rays / best["embreex"] / 1e6
    out["large_compact_Mrays"] = n_rays / best["compact"] / 1e6
    print(
        f"  {len(faces):,} triangles, {n_rays:.2g} AO rays on {threads} threads: embreex "
        f"{out['large_embreex_Mrays']:.2f}, compact {out['large_compact_Mrays']:.2f} Mrays/s "
        f"({best['embreex'] / best['compact']:.2f}x)",
        flush=True,
    )
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=float, default=None, help="rays to trace (default 1e8 with CUDA, 2e6 without)")
    ap.add_argument("--triangles", type=int, default=1_000_000)
    a = ap.parse_args()
    run(int(a.rays) if a.rays else None, a.triangles)
