"""Glossy PRT (issue 8): bake time and view-dependent relight time at order 5 on the bunny, uncompressed
and from CPCA-compressed transfer matrices (625 floats per vertex).

Relight = per-vertex M L (or the per-cluster products and the weights) plus the lobe at R and the clamped
cosine at n, toward a fixed eye; best of several repeats, side by side in one run.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

from .timing import best

ROOT = Path(__file__).resolve().parent.parent


def run() -> dict:
    from prtkit.compress import compress_transfer
    from prtkit.compress.matrix import relight_compressed
    from prtkit.geometry import load_mesh
    from prtkit.kinds.sh.relight import resolve_light
    from prtkit.relight import relight_glossy
    from prtkit.transfer import BakeOptions, GlossyMaterial, bake_glossy

    m = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    mat = GlossyMaterial("phong", 16, 0.4, 0.5)
    out: dict = {"vertices": m.n_vertices, "order": 5}
    bakes = {}
    for mode, rays, bounces in (("shadowed", 64, 0), ("interreflected", 32, 1)):
        t = time.perf_counter()
        r = bake_glossy(m, mat, BakeOptions(mode=mode, order=5, rays=rays, bounces=max(bounces, 1)))
        s = time.perf_counter() - t
        bakes[mode] = r.transfer
        out[f"bake_{mode}_s"] = s
        print(
            f"  bake {mode:14s} {rays:3d} rays{f', {bounces} bounce' if bounces else ''}: {s:6.2f} s "
            f"({m.n_vertices * rays / s / 1e6:.2f} Mrays/s of the first pass)",
            flush=True,
        )
    L = resolve_light(hdri_dir() / "venice_sunset_512.exr", 5).astype(np.float32)
    eye = np.array([0.0, 0.12, 0.45])
    T = bakes["shadowed"]
    full = best(lambda: relight_glossy(T, L, m.normals, m.positions, eye, mat))
    out["relight_uncompressed_s"] = full
    print(f"  relight uncompressed: {1e3 * full:6.1f} ms ({1e9 * full / m.n_vertices:.0f} ns/vertex)", flush=True)
    ref = relight_glossy(T, L, m.normals, m.positions, eye, mat)
    for K, P in ((16, 4), (64, 8)):
        t = time.perf_counter()
        ct = compress_transfer(T, K, P, bits=16, iterations=4)
        cs = time.perf_counter() - t
        relight_compressed(ct, L, m.normals, m.positions, eye, mat)  # builds the cluster grouping once
        comp = best(lambda: relight_compressed(ct, L, m.normals, m.positions, eye, mat))
        got = relight_compressed(ct, L, m.normals, m.positions, eye, mat)
        rel = float(np.sqrt(np.mean((got - ref) ** 2)) / np.sqrt(np.mean(ref**2)))
        ratio = T.astype(np.float32).nbytes / ct.nbytes()
        out[f"K={K} P={P}"] = {
            "compress_s": cs,
            "relight_s": comp,
            "speedup": full / comp,
            "bytes_ratio": ratio,
            "relative_rms_error": rel,
        }
        print(
            f"  CPCA K={K:3d} P={P}: compress {cs:5.1f} s; relight {1e3 * comp:6.1f} ms ({full / comp:4.1f}x); "
            f"data {ratio:5.1f}x smaller; exit radiance RMS error {100 * rel:.2f} %",
            flush=True,
        )
    return out
