"""Bake benchmark (issue 4): the whole shadowed bake against Embree's own time for the same rays.

Stanford bunny (28k vertices), shadowed, order 4, 1024 rays per vertex, 2 threads.  Both timings are
taken in this run, side by side, in alternating child processes (5 rounds): the ratio of the best wall times,
the median of the per-round wall ratios, and the median ratio of the CPU times (user + system of all threads
in the timed window: on a machine shared with other jobs the least noisy of the three, and what the bake
costs beyond Embree's own work).  The target is bake time <= 1.05 x Embree's time (issue 30).  The CPU's
vector extensions are printed (AVX2 or AVX-512): the bytes must not depend on them, the speed may.  Also:
one thread's CPU per stage of the bake's blocks (ray making, Embree, exact sums; :func:`stages`), and how
the error against a 16k-ray reference bake falls with rays per vertex.
"""

from __future__ import annotations

import json
import statistics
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
t, c = time.perf_counter(), time.process_time()
bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=int(sys.argv[2]), threads=2))
dt, dc = time.perf_counter() - t, time.process_time() - c
print(json.dumps({"seconds": dt, "cpu_seconds": dc, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

_EMBREE_CHILD = r"""
import json, sys
sys.path.insert(0, sys.argv[2])
from benchmarks.bench_bake import _embree_only
print(json.dumps(_embree_only(int(sys.argv[1]))))
"""


def cpu_vector_extensions() -> str:
    """The widest x86 vector extension /proc/cpuinfo lists (Linux): "AVX-512", "AVX2" or "neither"."""
    try:
        flags = next((ln for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("flags")), "")
    except OSError:
        return "unknown"
    words = set(flags.split())
    return "AVX-512" if "avx512f" in words else "AVX2" if "avx2" in words else "neither"


def side_by_side(first, second, rounds: int) -> dict:
    """Alternate ``first()`` and ``second()`` (each returning {"seconds", "cpu_seconds"}) ``rounds`` times:
    the ratios second / first of the best wall times, the median per-round wall ratio, the median CPU ratio."""
    a, b = [], []
    for _ in range(rounds):
        a.append(first())
        b.append(second())
    wall = [y["seconds"] / x["seconds"] for x, y in zip(a, b)]
    cpu = [y["cpu_seconds"] / x["cpu_seconds"] for x, y in zip(a, b)]
    return {
        "first": a,
        "second": b,
        "ratio_best": min(y["seconds"] for y in b) / min(x["seconds"] for x in a),
        "ratio_median": statistics.median(wall),
        "ratio_range": (min(wall), max(wall)),
        "cpu_ratio_median": statistics.median(cpu),
    }


def embreex_scene(positions, faces):
    """A :class:`prtkit.geometry.RayScene` that casts through embreex itself (built with ``PRTKIT_NATIVE=0``):
    the benchmarks' reference, "Embree alone", whatever backend the bakes use."""
    import os

    from prtkit.geometry import RayScene

    before = os.environ.get("PRTKIT_NATIVE")
    os.environ["PRTKIT_NATIVE"] = "0"
    try:
        scene = RayScene(positions, faces)
    finally:
        if before is None:
            del os.environ["PRTKIT_NATIVE"]
        else:
            os.environ["PRTKIT_NATIVE"] = before
    assert scene.loops is None and not scene.compact
    return scene


def _embree_only(rays: int, threads: int = 2) -> dict:
    """Wall and CPU seconds Embree needs for exactly the bake's rays, generated beforehand (no SH work at all)."""
    from concurrent.futures import ThreadPoolExecutor

    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh
    from threadpoolctl import threadpool_limits

    from prtkit import sh
    from prtkit.geometry import RayScene, load_mesh, ray_epsilon
    from prtkit.transfer import Tracer, hemisphere_pattern, vertex_blocks, vertex_frames

    m = load_mesh(BUNNY)
    scene = RayScene(m.positions, m.faces)
    # The reference is embreex itself (a plain script's EmbreeScene), whatever backend RayScene picked.
    plain = rtcore_scene.EmbreeScene()
    TriangleMesh(plain, np.ascontiguousarray(m.positions, np.float32), np.ascontiguousarray(m.faces, np.int32))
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
    t, c = time.perf_counter(), time.process_time()
    with ThreadPoolExecutor(threads) as ex:
        list(
            ex.map(
                lambda i: plain.run(batches[i][0], batches[i][1], dists=tf[i], query="OCCLUDED"), range(len(batches))
            )
        )
    return {"seconds": time.perf_counter() - t, "cpu_seconds": time.process_time() - c}


def stages(rays: int = 1024) -> dict:
    """One thread's CPU seconds per stage of the shadowed bunny bake's blocks, as the baker runs them: the ray
    making (``Tracer._block_rays``: planar buffers where the scene reads strided rays), Embree's occluded calls,
    the exact ray sums; each also as a fraction of Embree's time (what the bake adds per ray beyond Embree)."""
    from threadpoolctl import threadpool_limits

    from prtkit import sh
    from prtkit.geometry import RayScene, load_mesh, ray_epsilon
    from prtkit.transfer import Tracer, hemisphere_pattern, vertex_blocks, vertex_frames
    from prtkit.transfer.exact_sums import exact_terms, ray_sums
    from prtkit.transfer.tracing import SHADOW_BLOCK_RAYS

    m = load_mesh(BUNNY)
    scene = RayScene(m.positions, m.faces)
    a, b, g = vertex_frames(m.normals, 0)
    pattern = hemisphere_pattern(rays)
    eps = ray_epsilon(m.bounds_diagonal())
    tracer = Tracer(scene, m.positions, m.normals, sh.euler_yxy_matrix(a, b, g), pattern, eps, None)
    grid = exact_terms(sh.eval_basis(pattern, 4), rays)
    cpu = dict.fromkeys(("rays", "embree", "sums"), 0.0)
    with threadpool_limits(1, user_api="blas"):
        for lo, hi in vertex_blocks(m.n_vertices, rays, SHADOW_BLOCK_RAYS):  # the baker's blocks
            c0 = time.thread_time()
            if tracer._loops is None:
                o, d = tracer._block_rays(lo, hi)
                c1 = time.thread_time()
                vis = ~scene.occluded(o, d, tracer.tfar).reshape(hi - lo, rays)
            else:  # prtkit's compiled loop makes each ray as it casts it: no separate ray making
                c1 = time.thread_time()
                vis = tracer.visibility(lo, hi)
            c2 = time.thread_time()
            ray_sums(vis, grid, on_grid=True)
            c3 = time.thread_time()
            cpu["rays"] += c1 - c0
            cpu["embree"] += c2 - c1
            cpu["sums"] += c3 - c2
    out = {k: {"cpu_s": round(v, 3), "of_embree": round(v / cpu["embree"], 4)} for k, v in cpu.items()}
    how = "compiled loops (rays made as cast)" if tracer._loops is not None else f"planar rays {bool(tracer._planar)}"
    print(f"  one thread's block stages, CPU s (fraction of Embree's): {how}")
    for k, v in out.items():
        print(f"    {k:>7}: {v['cpu_s']:6.3f} s  ({v['of_embree']:.3f})")
    return out


def _embree_child(rays: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _EMBREE_CHILD, str(rays), str(ROOT)],
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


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


def run(rounds: int = 5) -> dict:
    rays = 1024
    n_rays = 28088 * rays
    # Interleaved child processes, so a noisy neighbour affects both sides alike.
    sb = side_by_side(lambda: _embree_child(rays), lambda: _bake_child(rays), rounds)
    emb = min(e["seconds"] for e in sb["first"])
    bake = min(b["seconds"] for b in sb["second"])
    ratio = sb["ratio_best"]
    lo, hi = sb["ratio_range"]
    print(
        f"bunny shadowed order 4, {rays} rays/vertex, 2 threads ({n_rays / 1e6:.1f} M rays), {rounds} rounds, "
        f"{cpu_vector_extensions()}:"
    )
    print(
        f"  whole bake   {bake:6.2f} s  {n_rays / bake / 1e6:6.2f} Mrays/s   peak RSS "
        f"{max(b['peak_rss_mb'] for b in sb['second']):.0f} MB"
    )
    print(f"  Embree only  {emb:6.2f} s  {n_rays / emb / 1e6:6.2f} Mrays/s")
    print(
        f"  ratio bake / Embree = {ratio:.3f} best, {sb['ratio_median']:.3f} median ({lo:.2f}-{hi:.2f} per round), "
        f"CPU time {sb['cpu_ratio_median']:.3f}  (target <= 1.05: {'met' if ratio <= 1.05 else 'NOT met'})"
    )
    split = stages(rays)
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
        "ratio_median": sb["ratio_median"],
        "cpu_ratio_median": sb["cpu_ratio_median"],
        "cpu": cpu_vector_extensions(),
        "mrays_per_s": n_rays / bake / 1e6,
        "peak_rss_mb": max(b["peak_rss_mb"] for b in sb["second"]),
        "stages": split,
        "convergence": conv,
    }
