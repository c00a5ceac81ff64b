"""Probe-grid benchmark (issue 26): probes per second against Embree's own time for the same rays.

The Stanford bunny, a grid of probes over its box (quick: 10 x 10 x 10; ``PRTKIT_BENCH_PROBES=full``:
20 x 20 x 20), order 4, 1024 rays a probe, 2 threads.  Side by side in this run:

* the probe tracer's first pass (:meth:`prtkit.transfer.probes.ProbeJob.trace_all`: the rays, the exact
  sums of M, the depth maps) against a plain embreex script tracing the very same rays (closest hits,
  ``INTERSECT`` with barycentrics, as the tracer asks) in blocks of the same size on as many threads:
  the ratio is the tracer's overhead over Embree;
* the whole shadowed bake (with the relocation of the probes inside the bunny) and an interreflected one
  (1 bounce, 128 cosine rays a scene vertex for the surfaces' transfer), in probes per second;
* memory per probe: the bytes of M (n^2 x n^2 float32) and of the depth map (S^2 x 2 float32) as stored;
* shading cost: :func:`prtkit.kinds.probes.probe_irradiance` per point (100k random points and normals
  in the grid), Chebyshev leak test on and off.

``python -m benchmarks probes`` (results in out/bench/results.json) or ``python -m benchmarks.bench_probes``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
SIZES = {"quick": 10, "full": 20}
ORDER, RAYS, THREADS = 4, 1024, 2

# A plain embreex script: the same rays, the same blocks, the same threads; nothing of prtkit.
_EMBREE = r"""
import json, sys, time
from concurrent.futures import ThreadPoolExecutor
import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
z = np.load(sys.argv[1])
scene = rtcore_scene.EmbreeScene()
TriangleMesh(scene, np.ascontiguousarray(z["positions"], np.float32), np.ascontiguousarray(z["faces"], np.int32))
points, dirs, block = z["points"].astype(np.float32), z["dirs"].astype(np.float32), int(z["block"])
threads = int(sys.argv[2])
def trace(lo):
    p = points[lo : lo + block]
    o, d = np.repeat(p, len(dirs), axis=0), np.tile(dirs, (len(p), 1))
    r = scene.run(o, d, dists=np.full(len(o), np.inf, np.float32), query="INTERSECT", output=1)
    return int((r["primID"] >= 0).sum())
best = float("inf")
for _ in range(5):
    t = time.perf_counter()
    with ThreadPoolExecutor(threads) as ex:
        hits = sum(ex.map(trace, range(0, len(points), block)))
    best = min(best, time.perf_counter() - t)
print(json.dumps({"seconds": best, "hits": hits}))
"""


def _embree_seconds(mesh, points, dirs, block: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "rays.npz")
        np.savez(path, positions=mesh.positions, faces=mesh.faces, points=points, dirs=dirs, block=block)
        out = subprocess.run(
            [sys.executable, "-c", _EMBREE, path, str(THREADS)], check=True, capture_output=True, text=True
        )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _best(fn, repeats=3):
    best, value = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t)
    return best, value


def run(size: str | None = None) -> dict:
    from prtkit.geometry import load_mesh
    from prtkit.geometry.warp_raycast import make_ray_scene
    from prtkit.kinds.probes import bake_probes, probe_irradiance, relight_probes
    from prtkit.kinds.probes.bake import probe_setup
    from prtkit.lights import load_environment, project_environment
    from prtkit.resources import hdri_dir
    from prtkit.transfer.probes import ProbeJob

    size = size or os.environ.get("PRTKIT_BENCH_PROBES", "quick")
    k = SIZES[size]
    mesh = load_mesh(BUNNY)
    lo, hi = mesh.positions.min(0), mesh.positions.max(0)
    pad = 0.1 * (hi - lo)
    grid = dict(bounds=(lo - pad, hi + pad), order=ORDER, rays=RAYS, threads=THREADS)
    setup = probe_setup(mesh, (k, k, k), **grid)
    job = ProbeJob(make_ray_scene(setup.positions, setup.faces), setup.points, **setup.job_args)
    block = max(1, job.block_rays // job.rays)  # probes a block (vertex_blocks' rule)
    trace_s, _ = _best(job.trace_all, 5)  # best of 5, as the embreex script: 0.1 s runs swing with the load
    embree = _embree_seconds(mesh, setup.points, job.tracer.dirs, block)
    n = len(setup.points)
    bake_s, bake = _best(lambda: bake_probes(mesh, (k, k, k), **grid), 2)
    inter_s, _ = _best(
        lambda: bake_probes(mesh, (k, k, k), mode="interreflected", bounces=1, surface_rays=128, **grid), 1
    )
    light = project_environment(load_environment(sorted(hdri_dir().glob("*.exr"))[0]), ORDER)
    incident = relight_probes(bake, light)
    rng = np.random.default_rng(0)
    pts = setup.bounds[0] + rng.random((100_000, 3)) * (setup.bounds[1] - setup.bounds[0])
    nrm = rng.normal(size=pts.shape)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    shade = {leak: _best(lambda leak=leak: probe_irradiance(bake, incident, pts, nrm, leak=leak))[0] / len(pts)
             for leak in ("chebyshev", "none")}  # fmt: skip
    s2 = bake.depth.shape[1]
    report = {
        "size": size,
        "probes": n,
        "rays_per_probe": job.rays,
        "threads": THREADS,
        "trace_seconds": trace_s,
        "embree_seconds": embree["seconds"],
        "trace_over_embree": trace_s / embree["seconds"],
        "rays_per_second": n * job.rays / trace_s,
        "bake_seconds": bake_s,
        "probes_per_second": n / bake_s,
        "moved": int(bake.moved.sum()),
        "interreflected_seconds": inter_s,
        "interreflected_probes_per_second": n / inter_s,
        "bytes_per_probe": {"transfer": ORDER**4 * 4, "depth": s2 * 2 * 4, "total": ORDER**4 * 4 + s2 * 2 * 4},
        "shade_us_per_point": {k2: v * 1e6 for k2, v in shade.items()},
    }
    print(
        f"{n} probes x {job.rays} rays ({THREADS} threads): trace {trace_s:.3f} s, embreex {embree['seconds']:.3f} s "
        f"({report['trace_over_embree']:.2f}x); shadowed bake {report['probes_per_second']:.0f} probes/s, "
        f"interreflected {report['interreflected_probes_per_second']:.0f} probes/s; "
        f"{report['bytes_per_probe']['total']} B/probe; shading {report['shade_us_per_point']['chebyshev']:.2f} us "
        f"(chebyshev), {report['shade_us_per_point']['none']:.2f} us (none) per point"
    )
    return report


if __name__ == "__main__":
    print(json.dumps(run(sys.argv[1] if len(sys.argv) > 1 else None), indent=2))
