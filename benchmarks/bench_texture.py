"""Texture-space bake benchmark (issue 17): atlas time, texel rasterisation, texels per second against Embree.

Side by side in one run on the Stanford bunny: xatlas's atlas (seconds, charts), the conservative
rasterisation of the texels, and the shadowed texel bake's texels per second against Embree's own
time for exactly the same rays (regenerated outside the timer and cast by embreex itself; only the
``intersect`` calls the baker makes are timed, 2 threads), plus a plain ``occluded`` pass over the
same rays for reference (what a bake without the buried-texel test would need).
``run(quick=True)`` is a smoke check on an icosphere.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from .bench_bake import cpu_vector_extensions, embreex_scene

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"


def _embree_same_rays(mesh, texels, opt, threads: int = 2) -> dict:
    """Seconds (wall, and CPU of all threads) of Embree intersect and occluded for the bake's rays (generated
    outside the timer)."""
    from prtkit import sh
    from prtkit.geometry import ray_epsilon
    from prtkit.transfer import Tracer, hemisphere_pattern, vertex_blocks, vertex_frames
    from prtkit.transfer.texels import texel_origins

    scene = embreex_scene(mesh.positions, mesh.faces)  # the reference: embreex itself
    eps = ray_epsilon(mesh.bounds_diagonal())
    a, b, g = vertex_frames(texels.normals, opt.seed)
    tracer = Tracer(
        scene,
        texel_origins(mesh, texels, eps),
        texels.normals,
        sh.euler_yxy_matrix(a, b, g),
        hemisphere_pattern(opt.rays, opt.seed),
        eps,
        None,
    )
    t_int = t_occ = c_int = 0.0
    n = 0
    for lo, hi in vertex_blocks(texels.n, opt.rays):
        o, d = tracer.rays(lo, hi)
        t0, c0 = time.perf_counter(), time.process_time()
        scene.intersect(o, d, None, threads=threads)
        t_int += time.perf_counter() - t0
        c_int += time.process_time() - c0
        t0 = time.perf_counter()
        scene.occluded(o, d, None, threads=threads)
        t_occ += time.perf_counter() - t0
        n += len(o)
    return {"intersect_s": t_int, "intersect_cpu_s": c_int, "occluded_s": t_occ, "rays": n}


def run(quick: bool = False, rounds: int = 3) -> dict:
    from prtkit.geometry import load_mesh
    from prtkit.geometry.atlas import make_atlas
    from prtkit.geometry.texels import rasterize_texels
    from prtkit.transfer import BakeOptions
    from prtkit.transfer.texels import bake_texels

    if quick:
        import trimesh

        from prtkit.geometry import finish_mesh

        s = trimesh.creation.icosphere(subdivisions=3)
        mesh = finish_mesh("ico", np.asarray(s.vertices), np.asarray(s.faces))
        size, rays = 128, 32
    else:
        mesh = load_mesh(BUNNY)
        size, rays = 512, 64
    t0 = time.perf_counter()
    atlas = make_atlas(mesh, size, "auto", 4)
    atlas_s = time.perf_counter() - t0
    m = atlas.mesh
    t0 = time.perf_counter()
    texels = rasterize_texels(m.positions, m.normals, m.faces, m.uvs, atlas.size)
    raster_s = time.perf_counter() - t0
    opt = BakeOptions(mode="shadowed", order=4, rays=rays, seed=0, threads=2)
    bakes, embs = [], []
    for _ in range(1 if quick else rounds):  # alternated: a noisy neighbour slows both alike
        t0, c0 = time.perf_counter(), time.process_time()
        res = bake_texels(m, texels, opt)
        bakes.append((time.perf_counter() - t0, time.process_time() - c0))
        embs.append(_embree_same_rays(m, texels, opt))
    bake_s = min(b[0] for b in bakes)
    embree = min(embs, key=lambda e: e["intersect_s"])
    per_round = [b[0] / max(e["intersect_s"], 1e-9) for b, e in zip(bakes, embs)]
    cpu_ratio = statistics.median(b[1] / max(e["intersect_cpu_s"], 1e-9) for b, e in zip(bakes, embs))
    out = {
        "mesh": "icosphere(3)" if quick else "bunny",
        "faces": mesh.n_faces,
        "texture": size,
        "texels": texels.n,
        "coverage": round(texels.n / size**2, 4),
        "charts": atlas.charts,
        "atlas_s": round(atlas_s, 3),
        "raster_s": round(raster_s, 3),
        "rays_per_texel": rays,
        "bake_s": round(bake_s, 3),
        "texels_per_s": round(texels.n / bake_s, 1),
        "embree_intersect_s": round(embree["intersect_s"], 3),
        "embree_occluded_s": round(embree["occluded_s"], 3),
        "bake_over_embree_intersect": round(bake_s / max(embree["intersect_s"], 1e-9), 3),
        "per_round_median": round(statistics.median(per_round), 3),
        "per_round_range": [round(min(per_round), 3), round(max(per_round), 3)],
        "cpu_time_ratio_median": round(cpu_ratio, 3),
        "buried": int(res.stats["buried"]),
        "cpu": cpu_vector_extensions(),
    }
    for k, v in out.items():
        print(f"  {k:>26}: {v}")
    return out


if __name__ == "__main__":
    import sys

    run(quick="--quick" in sys.argv)
