"""Bake benchmark (issue 4): the whole shadowed bake against Embree's own time for the same rays.

Stanford bunny (28k vertices), shadowed, order 4, 1024 rays per vertex, 2 threads.  Both timings are
taken in this run, side by side; the target is bake time <= 1.05 x Embree's time (issue 30).  Also: how the error
against a 16k-ray reference bake falls with rays per vertex.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"

_CHILD = r"""
import json, resource, sys, time
from prtkit.geometry import load_mesh
from prtkit.transfer import BakeOptions, bake_diffuse
m = load_mesh(sys.argv[1])
t = time.perf_counter()
bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=int(sys.argv[2]), threads=2))
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _embree_only(rays: int, threads: int = 2) -> float:
    """Seconds Embree needs for exactly the bake's rays, generated beforehand (no SH work at all)."""
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits

    from prtkit import sh
    from prtkit.geometry import RayScene, load_mesh, ray_epsilon
    from prtkit.transfer import Tracer, hemisphere_pattern, vertex_blocks, vertex_frames

    m = load_mesh(BUNNY)
    scene = RayScene(m.positions, m.faces)
    a, b, g = vertex_frames(m.normals, 0)
    tracer = Tracer(
        scene,
        m.positions,
        m.normals,
        sh.euler_yxy_matrix(a, b, g),
        hemisphere_pattern(rays),
        ray_epsilon(m.bounds_diagonal()),
        None,
    )
    with threadpool_limits(1, user_api="blas"):
        batches = [tracer.rays(lo, hi) for lo, hi in vertex_blocks(m.n_vertices, rays)]
    tf = [np.full(len(o), np.inf, np.float32) for o, _ in batches]
    t = time.perf_counter()
    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(lambda i: scene._occluded(batches[i][0], batches[i][1], tf[i]), range(len(batches))))
    return time.perf_counter() - t


def _bake_child(rays: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(BUNNY), str(rays)], check=True, capture_output=True, text=True, cwd=ROOT
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _convergence() -> dict:
    from prtkit.geometry import load_mesh
    from prtkit.lights import load_environment, project_environment
    from prtkit.relight import relight
    from prtkit.transfer import BakeOptions, bake_diffuse

    m = load_mesh(BUNNY)
    hdri = sorted(hdri_dir().glob("*.exr"))[0]
    L = project_environment(load_environment(hdri), 4)
    ref = bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=16384, seed=99)).transfer
    ref_b = relight(ref, L)
    rows = {}
    for rays in (256, 1024, 4096):
        t = bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=rays)).transfer
        rows[rays] = {
            "transfer_rms": float(np.sqrt(np.mean((t - ref) ** 2))),
            "radiance_rms_rel": float(np.sqrt(np.mean((relight(t, L) - ref_b) ** 2)) / np.mean(ref_b)),
        }
    return {"light": hdri.name, "rows": rows}


def run() -> dict:
    rays = 1024
    n_rays = 28088 * rays
    # Interleaved, best of 3 each, so a noisy neighbour affects both sides alike.
    embs, bakes = [], []
    for _ in range(3):
        embs.append(_embree_only(rays))
        bakes.append(_bake_child(rays))
    emb = min(embs)
    bake = min(b["seconds"] for b in bakes)
    ratio = bake / emb
    print(f"bunny shadowed order 4, {rays} rays/vertex, 2 threads ({n_rays / 1e6:.1f} M rays), best of 3:")
    print(
        f"  whole bake   {bake:6.2f} s  {n_rays / bake / 1e6:6.2f} Mrays/s   peak RSS "
        f"{max(b['peak_rss_mb'] for b in bakes):.0f} MB"
    )
    print(f"  Embree only  {emb:6.2f} s  {n_rays / emb / 1e6:6.2f} Mrays/s")
    print(f"  ratio bake / Embree = {ratio:.3f}  (target <= 1.05: {'met' if ratio <= 1.05 else 'NOT met'})")
    conv = _convergence()
    print(f"  error against a 16384-ray bake (relit under {conv['light']}):")
    for r, row in conv["rows"].items():
        print(
            f"    {r:5d} rays: transfer RMS {row['transfer_rms']:.2e}, radiance RMS {100 * row['radiance_rms_rel']:.2f}% of mean"
        )
    return {
        "bake_seconds": bake,
        "embree_seconds": emb,
        "ratio": ratio,
        "mrays_per_s": n_rays / bake / 1e6,
        "peak_rss_mb": max(b["peak_rss_mb"] for b in bakes),
        "convergence": conv,
    }
