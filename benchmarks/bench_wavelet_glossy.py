"""Glossy wavelet PRT benchmark (issue 27): bake, storage and relight cost of separable-BRDF wavelet bakes.

Side by side in one run, on the Stanford bunny (28k vertices), Phong 50, K = 4 BRDF terms (+ the exact
diffuse row, R = 5 rows per vertex), cube 8 x 8 x 6:

* the shadowed bake's seconds against Embree's own time for the same rays (the bake's seeded strata
  regenerated, the rays below each vertex's tangent plane dropped as the bake drops them, only the occlusion
  calls timed, 2 threads), the two alternated ``rounds`` times (3; each round factors its BRDF afresh, as a
  first bake of the material does): the ratio of the best wall times, the median ratio of CPU times (user +
  system, all threads: the least noisy on a shared machine) and the first round's (numba's import and
  first calls included when no earlier benchmark of the process loaded them);
* storage per vertex: dense float32 rows, the sparse quantised rows, and after CPCA per row set
  (``prtkit compress``);
* relight ms/frame with 3 colour channels, K = 4 and the light's 100 largest wavelet terms (area weighting):
  the whole frame (R row dot products + the view-dependent BRDF sum), its two halves, and the same from the
  CPCA form; on the bunny and on a 160k-vertex refinement of it (its rows interpolated from the bake and
  requantised).  Target: >= 30 Hz at 28k vertices on 2 cores.

``run(quick=True)`` is a smoke check (the first 2000 bunny vertices, a 14k-vertex refinement).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

from .bench_bake import cpu_vector_extensions, embreex_scene
from .bench_wavelet import _best, _interpolated, _subdivided

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
LOBE, D, S, K, TERMS = "phong:50", 0.3, 0.7, 4, 100
CPCA_ITERATIONS = 4


def _head(mesh, n: int):
    """The first ``n`` vertices of a mesh and the faces among them (a smaller mesh of the same kind)."""
    from prtkit.geometry import Mesh

    f = mesh.faces[np.all(mesh.faces < n, axis=1)]
    return Mesh(mesh.positions[:n].copy(), f, mesh.normals[:n].copy())


def _head_bake(bake, n: int):
    """The bake of its first ``n`` vertices (rows below n R of the column-sparse transfer; faces among them)."""
    import dataclasses

    from prtkit.wavelet import SparseTransfer

    t, r = bake.transfer, bake.transfer.n_vertices // bake.n_vertices
    keep = t.rows < n * r
    cols = np.repeat(np.arange(t.n_coefficients), np.diff(t.indptr))[keep]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=t.n_coefficients))]).astype(t.indptr.dtype)
    sub = SparseTransfer(t.size, n * r, t.channels, t.bits, indptr, t.rows[keep], t.values[keep], t.step[: n * r])
    faces = bake.faces[np.all(bake.faces < n, axis=1)]
    return dataclasses.replace(
        bake, positions=bake.positions[:n], normals=bake.normals[:n], faces=faces, transfer=sub, stats={}
    )


def _embree_same_rays(mesh, size: int, seed: int, threads: int = 2, cpu: list | None = None) -> tuple[float, int]:
    """Seconds of Embree occlusion for exactly the glossy bake's shadow rays (generated outside the timer), and
    how many; ``cpu``, a list, gets the CPU seconds (all threads) of those calls appended."""
    from prtkit.geometry import ray_epsilon
    from prtkit.transfer.tangent_frames import local_frames, to_local
    from prtkit.transfer.wavelet import strata_per_side
    from prtkit.transfer.wavelet_glossy import BLOCK_STRATA, _Strata

    strata = _Strata(size, strata_per_side(size, None), seed)
    frames = local_frames(mesh.normals.astype(np.float32).astype(np.float64))
    scene = embreex_scene(mesh.positions, mesh.faces)  # the reference: embreex itself
    eps = ray_epsilon(float(np.linalg.norm(mesh.positions.max(0) - mesh.positions.min(0))))
    origins = (mesh.positions + eps * mesh.normals).astype(np.float32)
    step = max(1, BLOCK_STRATA // (6 * strata.m * strata.m))
    total, cpu_s, n_rays = 0.0, 0.0, 0
    for lo in range(0, mesh.n_vertices, step):
        hi = min(lo + step, mesh.n_vertices)
        d = strata.directions(lo, hi)
        owner, fi, ii, jj = np.nonzero(to_local(frames[lo:hi], d)[..., 2] > 0)
        dirs = np.ascontiguousarray(d[owner, fi, ii, jj], dtype=np.float32)
        o = np.ascontiguousarray(origins[lo + owner])
        t, c = time.perf_counter(), time.process_time()
        scene.occluded(o, dirs, None, threads=threads)
        total += time.perf_counter() - t
        cpu_s += time.process_time() - c
        n_rays += len(dirs)
    if cpu is not None:
        cpu.append(cpu_s)
    return total, n_rays


def _frame_report(out: dict, name: str, v: int, frame, rows, shade) -> None:
    """Wall ms of a frame (2 threads), and one thread's CPU ms of the frame and of its halves: on a loaded
    machine the CPU time is what a frame costs a free core."""
    full = 1e3 * _best(frame, 15)
    cpu1 = 1e3 * _best(lambda: frame(threads=1), 9, time.thread_time)
    r_ms = 1e3 * _best(lambda: rows(threads=1), 9, time.thread_time)
    s_ms = 1e3 * _best(shade, 9, time.thread_time)
    out[f"relight {name}"] = {
        "vertices": v,
        "ms_per_frame": full,
        "hz": 1e3 / full,
        "one_thread_cpu_ms": cpu1,
        "one_thread_hz": 1e3 / cpu1,
        "rows_one_thread_cpu_ms": r_ms,
        "shade_cpu_ms": s_ms,
    }
    print(
        f"  relight {name:12s} ({v:6d} v, 3 ch, K={K}, {TERMS} terms): {full:7.2f} ms/frame ({1e3 / full:6.1f} Hz); "
        f"1-thread CPU {cpu1:7.2f} ms ({1e3 / cpu1:6.1f} Hz) = rows {r_ms:6.2f} ms + shade {s_ms:6.2f} ms",
        flush=True,
    )


def run(quick: bool = False, rounds: int = 3) -> dict:
    from scipy import sparse as sp

    from prtkit.geometry import load_mesh
    from prtkit.kinds.wavelet_glossy import (
        bake_wavelet_glossy_mesh,
        compress_wavelet_glossy_bake,
        relight_wavelet_glossy_bake,
        wavelet_glossy_rows,
    )
    from prtkit.lights import load_environment
    from prtkit.lights.wavelet import project_wavelet
    from prtkit.relight.glossy import view_directions
    from prtkit.relight.wavelet_glossy import relight_wavelet_glossy, row_radiance, shade_wavelet_glossy
    from prtkit.transfer import BakeOptions

    size = 8  # the relight's cost is set by the rows and light terms, not N; N = 16 bakes for 10+ min here
    mesh = load_mesh(BUNNY)
    if quick:
        mesh = _head(mesh, 2000)
    v = mesh.n_vertices
    from prtkit.transfer import separable_brdf

    opt = BakeOptions(mode="shadowed", threads=2, quiet=True)
    walls, cpus, embs, emb_cpus = [], [], [], []
    for _ in range(1 if quick else rounds):  # alternated: a noisy neighbour slows both alike
        separable_brdf.clear_factor_cache()  # the SVD in every round: the cost of a material's first bake
        t, c = time.perf_counter(), time.process_time()
        bake = bake_wavelet_glossy_mesh(mesh, opt, lobe=LOBE, diffuse=D, specular=S, brdf_terms=K, cube_size=size)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        emb, n_rays = _embree_same_rays(mesh, size, opt.seed, cpu=emb_cpus)
        embs.append(emb)
    bake_s, emb_s = min(walls), min(embs)
    cpu_ratio = statistics.median(c / e for c, e in zip(cpus, emb_cpus))
    r_rows = bake.transfer.n_vertices // v
    out: dict = {
        "bake": {
            "cube_size": size,
            "vertices": v,
            "brdf_terms": K,
            "rows_per_vertex": r_rows,
            "rays": n_rays,
            "bake_seconds": bake_s,
            "embree_seconds": emb_s,
            "ratio_bake_over_embree": bake_s / emb_s,
            "ratio_cpu_time": cpu_ratio,
            "ratio_cpu_first_round": cpus[0] / emb_cpus[0],
            "rounds": len(cpus),
            "cpu": cpu_vector_extensions(),
        }
    }
    print(
        f"  bake N={size}, K={K}: {bake_s:6.2f} s ({1e3 * bake_s / v:.3f} ms/vertex, {n_rays / v:.0f} shadow "
        f"rays/vertex); Embree alone {emb_s:6.2f} s; ratio {bake_s / emb_s:.2f} best of {len(walls)}, CPU time "
        f"{cpu_ratio:.2f} median ({cpus[0] / emb_cpus[0]:.2f} first round; {cpu_vector_extensions()})",
        flush=True,
    )
    dense_b = r_rows * 6 * size * size * 4
    sparse_b = bake.transfer.nbytes / v
    # CPCA's iterations cost minutes at 28k vertices on 2 cores: it is measured on the first vertices' rows
    # (its bytes per vertex: the weights, plus each cluster's mean and basis shared by fewer vertices).
    clusters, pca, n_cpca = (8, 4, 1000) if quick else (16, 8, 4000)
    part = _head_bake(bake, min(n_cpca, v))
    t = time.perf_counter()
    small = compress_wavelet_glossy_bake(part, clusters, pca, iterations=CPCA_ITERATIONS)
    cpca_s = time.perf_counter() - t
    cpca_b = sum(c.nbytes() for c in small.compressed) / part.n_vertices
    out["storage per vertex"] = {
        "dense_float32_bytes": dense_b,
        "sparse_bytes": sparse_b,
        "bits": bake.transfer.bits,
        "cpca_bytes": cpca_b,
        "cpca_clusters": clusters,
        "cpca_components": pca,
        "cpca_vertices": part.n_vertices,
        "cpca_iterations": CPCA_ITERATIONS,
        "cpca_seconds": cpca_s,
    }
    print(
        f"  storage per vertex: dense float32 {dense_b} B, sparse {bake.transfer.bits} bits {sparse_b:.0f} B, "
        f"CPCA {clusters} clusters x {pca} ({part.n_vertices} v) {cpca_b:.0f} B ({sparse_b / cpca_b:.1f}x smaller; "
        f"{cpca_s:.1f} s)",
        flush=True,
    )

    light = project_wavelet(load_environment(hdri_dir() / "venice_sunset_512.exr"), size).terms(TERMS, "area")
    centre = 0.5 * (mesh.positions.max(0) + mesh.positions.min(0))
    eye = centre + np.array([0.0, 0.1, 0.4]) * float(np.ptp(mesh.positions, axis=0).max()) * 2.5
    tr, brdf, dif, spe = bake.transfer, bake.brdf, bake.diffuse, bake.specular
    _ = tr.relight_form  # built once per transfer, not per frame
    y = wavelet_glossy_rows(bake, light)
    view = view_directions(bake.positions, eye)
    _frame_report(
        out, "bunny", v,
        lambda threads=None: relight_wavelet_glossy_bake(bake, light, eye, brdf_terms=K, threads=threads),
        lambda threads=None: row_radiance(tr, light, r_rows, threads=threads),
        lambda: shade_wavelet_glossy(y, brdf, bake.normals, view, dif, spe, brdf_terms=K),
    )  # fmt: skip
    vp = part.n_vertices
    _frame_report(
        out, "CPCA part", vp,
        lambda threads=None: relight_wavelet_glossy_bake(small, light, eye, brdf_terms=K, threads=threads),
        lambda threads=None: wavelet_glossy_rows(small, light, threads=threads),
        lambda: shade_wavelet_glossy(y[:vp], brdf, part.normals, view[:vp], dif, spe, brdf_terms=K),
    )  # fmt: skip

    # A refinement of the bunny (160k vertices; 14k in quick mode), its rows interpolated from the bake: row
    # v R + r of a new vertex is sum_u P[v, u] T[u R + r].
    _, _, p = _subdivided(mesh.positions, mesh.faces, 14_000 if quick else 160_000)
    big = _interpolated(tr, sp.kron(p, sp.identity(r_rows), format="csr"), bake.transfer.bits)
    pos = p @ mesh.positions
    nrm = p @ mesh.normals
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    _ = big.relight_form
    yb = row_radiance(big, light, r_rows)
    vb = view_directions(pos, eye)
    _frame_report(
        out, "refined", len(pos),
        lambda threads=None: relight_wavelet_glossy(
            big, light, brdf, nrm, pos, eye, dif, spe, brdf_terms=K, threads=threads
        ),
        lambda threads=None: row_radiance(big, light, r_rows, threads=threads),
        lambda: shade_wavelet_glossy(yb, brdf, nrm, vb, dif, spe, brdf_terms=K),
    )  # fmt: skip
    return out
