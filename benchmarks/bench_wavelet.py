"""Wavelet PRT benchmark (issue 14): bake, storage and relight cost on the Stanford bunny.

Side by side in one run: the shadowed wavelet bake's seconds per vertex against Embree's own time for
the same rays (regenerated from the bake's seeded strata, only the occlusion calls timed, 2 threads);
storage bytes and non-zero fraction at 6/7/8 bits against dense float32; relight ms/frame at
K = 100/200/1000 with mono (1-channel) and colour (3-channel) transfer, best of several repeats.
``run(quick=True)`` is a smoke check (cube size 8).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"


def _embree_same_rays(mesh, size: int, seed: int, threads: int = 2) -> tuple[float, int]:
    """Seconds of Embree occlusion for exactly the bake's shadow rays (generated outside the timer)."""
    from prtkit.geometry import RayScene, ray_epsilon
    from prtkit.transfer.wavelet import SUB_UNSHADOWED, _Strata, strata_per_side

    sub = strata_per_side(size, None)
    strata = _Strata(size, sub, seed, SUB_UNSHADOWED)
    scene = RayScene(mesh.positions, mesh.faces)
    eps = ray_epsilon(float(np.linalg.norm(mesh.positions.max(0) - mesh.positions.min(0))))
    origins = (mesh.positions + eps * mesh.normals).astype(np.float32)
    m = size * sub
    step = max(1, (1 << 18) // (6 * m * m))
    total, n_rays = 0.0, 0
    for lo in range(0, mesh.n_vertices, step):
        hi = min(lo + step, mesh.n_vertices)
        d = strata.directions(lo, hi)
        cos = np.einsum("vfijk,vk->vfij", d, mesh.normals[lo:hi])
        owner, fi, ii, jj = np.nonzero(cos > 0)
        dirs = np.ascontiguousarray(d[owner, fi, ii, jj], dtype=np.float32)
        o = np.ascontiguousarray(origins[lo + owner])
        t = time.perf_counter()
        scene.occluded(o, dirs, None, threads=threads)
        total += time.perf_counter() - t
        n_rays += len(dirs)
    return total, n_rays


def _colour(t, albedo=(0.85, 0.7, 0.55)):
    """A 3-channel SparseTransfer from a 1-channel one (rows v -> 3v + c, steps scaled by the albedo)."""
    from prtkit.wavelet import SparseTransfer

    a = np.asarray(albedo, np.float32)
    rows = (t.rows.astype(np.int64)[:, None] * 3 + np.arange(3)).ravel().astype(np.int32)
    step = (t.step[:, None] * a[None, :]).ravel().astype(np.float32)
    return SparseTransfer(t.size, t.n_vertices, 3, t.bits, t.indptr * 3, rows, np.repeat(t.values, 3), step)


def _best(fn, repeats=7):
    fn()
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def run(quick: bool = False) -> dict:
    from prtkit.bakes import bake_wavelet_mesh
    from prtkit.geometry import load_mesh
    from prtkit.lights import load_environment
    from prtkit.lights.wavelet import project_wavelet
    from prtkit.relight.wavelet import relight_wavelet
    from prtkit.transfer import BakeOptions
    from prtkit.wavelet import sparse_from_dense

    size = 8 if quick else 16
    mesh = load_mesh(BUNNY)
    v = mesh.n_vertices
    opt = BakeOptions(mode="shadowed", threads=2, quiet=True)
    t = time.perf_counter()
    bake = bake_wavelet_mesh(mesh, opt, cube_size=size, bits=32)
    bake_s = time.perf_counter() - t
    emb_s, n_rays = _embree_same_rays(mesh, size, opt.seed)
    out: dict = {
        "bake": {
            "cube_size": size,
            "vertices": v,
            "rays": n_rays,
            "bake_seconds": bake_s,
            "seconds_per_vertex": bake_s / v,
            "embree_seconds": emb_s,
            "ratio_bake_over_embree": bake_s / emb_s,
        }
    }
    print(
        f"  bake N={size}: {bake_s:6.2f} s ({1e3 * bake_s / v:.3f} ms/vertex, {n_rays / v:.0f} shadow rays/vertex); "
        f"Embree alone {emb_s:6.2f} s; ratio {bake_s / emb_s:.2f}",
        flush=True,
    )
    dense = bake.transfer.to_dense()
    dense_bytes = dense.size * 4
    transfers = {}
    for bits in (6, 7, 8):
        st = sparse_from_dense(dense, bits)
        transfers[bits] = st
        out[f"storage {bits} bits"] = {
            "bytes": st.nbytes,
            "nonzero_fraction": st.nonzero_fraction,
            "dense_float32_bytes": dense_bytes,
            "ratio": dense_bytes / st.nbytes,
        }
        print(
            f"  {bits} bits: {st.nbytes / 1e6:7.1f} MB, non-zero {100 * st.nonzero_fraction:5.1f} %, "
            f"dense float32 {dense_bytes / 1e6:7.1f} MB ({dense_bytes / st.nbytes:.1f}x smaller)",
            flush=True,
        )
    del dense
    light = project_wavelet(load_environment(hdri_dir() / "venice_sunset_512.exr"), size)
    mono, colour = transfers[7], _colour(transfers[7])
    for k in (100, 200, 1000):
        kk = min(k, 6 * size * size)
        lk = light.terms(kk, "area")
        ms_mono = 1e3 * _best(lambda: relight_wavelet(mono, lk))
        ms_col = 1e3 * _best(lambda: relight_wavelet(colour, lk))
        out[f"relight K={k}"] = {"terms": kk, "mono_ms": ms_mono, "colour_ms": ms_col}
        print(
            f"  relight K={kk:4d} (7 bits): mono {ms_mono:7.2f} ms/frame ({1e3 / ms_mono:6.1f} Hz), "
            f"colour {ms_col:7.2f} ms/frame ({1e3 / ms_col:6.1f} Hz)",
            flush=True,
        )
    return out
