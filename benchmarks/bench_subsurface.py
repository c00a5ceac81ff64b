"""Subsurface pass time (issue 9): the bunny, and scaling with vertex count (10k, 30k, 100k).

Only the spreading pass (scatter_transfer) is timed; the shadowed input is synthetic for the
scaling runs (the ray-casting cost is bench_bake's).  Meshes of the same physical size get finer, so
a linear cost means time / vertices stays flat.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _plane(n: int, size: float = 4.0):
    from prtkit.geometry import finish_mesh

    t = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return finish_mesh("plane", v, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]))


def run() -> dict:
    from prtkit.geometry import load_mesh
    from prtkit.transfer import BakeOptions, Dipole, bake_diffuse, scatter_transfer

    out = {}
    d = Dipole.preset("marble")
    m = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    sh = bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=64)).transfer
    t = time.perf_counter()
    _, st = scatter_transfer(m.positions, m.faces, sh, d, length_scale=100.0)
    dt = time.perf_counter() - t
    out["bunny"] = {"vertices": m.n_vertices, "seconds": dt, "cutoff_mm": st["cutoff_mm"]}
    print(
        f"  bunny ({m.n_vertices} vertices, marble, 100 mm/unit, order 4): {dt:.2f} s; cut-off "
        f"{st['cutoff_mm']:.1f} mm (ignores 0.1% of R_d's energy)"
    )
    rng = np.random.default_rng(0)
    for n in (99, 172, 315):  # 10k, 30k, 100k vertices
        p = _plane(n)
        tin = rng.random((p.n_vertices, 1, 16))
        t = time.perf_counter()
        _, st = scatter_transfer(p.positions, p.faces, tin, d, length_scale=25.0)
        dt = time.perf_counter() - t
        out[f"plane_{p.n_vertices}"] = {
            "vertices": p.n_vertices,
            "seconds": dt,
            "us_per_vertex": 1e6 * dt / p.n_vertices,
            "exact_pairs": st["exact_pairs"],
            "aggregate_pairs": st["aggregate_pairs"],
        }
        print(
            f"  plane {p.n_vertices:6d} vertices: {dt:6.2f} s, {1e6 * dt / p.n_vertices:6.1f} us/vertex "
            f"({st['exact_pairs'] / p.n_vertices:.0f} exact + {st['aggregate_pairs'] / p.n_vertices:.0f} "
            f"aggregate pairs per vertex)",
            flush=True,
        )
    return out
