"""Wavelet PRT benchmark (issue 14): bake, storage and relight cost on the Stanford bunny.

Side by side in one run: the shadowed wavelet bake's seconds per vertex against Embree's own time for
the same rays (regenerated from the bake's seeded strata, only the occlusion calls timed, 2 threads), the two
alternated ``rounds`` times (3): the ratio of the best wall times, the median per-round ratio and the median
ratio of CPU times (user + system, all threads: the least noisy on a shared machine), and the first round's
(numba's import and first calls included when no earlier benchmark of the process loaded them);
storage bytes and non-zero fraction at 6/7/8 bits against dense float32; relight ms/frame at
K = 100/200/1000 with mono (1-channel) and colour (3-channel) transfer, best of several repeats, the
fused numba kernel against the numpy product, on the bunny (28k vertices) and on a 160k-vertex
refinement of it (Ng 2003's scene size; target >= 140 Hz mono, >= 62 Hz colour at K = 100).
``run(quick=True)`` is a smoke check (cube size 8, bunny only).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

from .bench_bake import cpu_vector_extensions, embreex_scene

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"


def _embree_same_rays(mesh, size: int, seed: int, threads: int = 2, cpu: list | None = None) -> tuple[float, int]:
    """Seconds of Embree occlusion for exactly the bake's shadow rays (generated outside the timer), and how many;
    ``cpu``, a list, gets the CPU seconds (all threads) of those calls appended."""
    from prtkit.geometry import ray_epsilon
    from prtkit.transfer.wavelet import SUB_UNSHADOWED, _Strata, strata_per_side

    sub = strata_per_side(size, None)
    strata = _Strata(size, sub, seed, SUB_UNSHADOWED)
    scene = embreex_scene(mesh.positions, mesh.faces)  # the reference: embreex itself
    eps = ray_epsilon(float(np.linalg.norm(mesh.positions.max(0) - mesh.positions.min(0))))
    origins = (mesh.positions + eps * mesh.normals).astype(np.float32)
    m = size * sub
    step = max(1, (1 << 18) // (6 * m * m))
    total, cpu_s, n_rays = 0.0, 0.0, 0
    for lo in range(0, mesh.n_vertices, step):
        hi = min(lo + step, mesh.n_vertices)
        d = strata.directions(lo, hi)
        nb = mesh.normals[lo:hi, None, None, None, :].astype(np.float64)  # the bake's fixed-order n.w
        cos = (d[..., 0] * nb[..., 0] + d[..., 1] * nb[..., 1]) + d[..., 2] * nb[..., 2]
        owner, fi, ii, jj = np.nonzero(cos > 0)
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


def _colour(t, albedo=(0.85, 0.7, 0.55)):
    """A 3-channel SparseTransfer from a 1-channel one (rows v -> 3v + c, steps scaled by the albedo)."""
    from prtkit.wavelet import SparseTransfer

    a = np.asarray(albedo, np.float32)
    rows = (t.rows.astype(np.int64)[:, None] * 3 + np.arange(3)).ravel().astype(np.int32)
    step = (t.step[:, None] * a[None, :]).ravel().astype(np.float32)
    return SparseTransfer(t.size, t.n_vertices, 3, t.bits, t.indptr * 3, rows, np.repeat(t.values, 3), step)


def _subdivided(positions, faces, target: int = 160_000):
    """A conforming refinement of a mesh with exactly ``target`` vertices, and who its vertices come from.

    Every triangle is split 4-to-1 at its edge midpoints, then as many of the new triangles as it
    takes are split 1-to-3 at their centroids.  Returns (positions (target, 3), faces, P) with P a
    (target, V) scipy CSR matrix of interpolation weights (rows sum to 1): a new vertex's transfer
    is P @ T, the interpolation a renderer does across a triangle.
    """
    from scipy import sparse as sp

    v = positions.shape[0]
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edges, inv = np.unique(e, axis=0, return_inverse=True)
    mid = v + inv.reshape(-1, 3)  # (F, 3): midpoint of edges (a,b), (b,c), (c,a)
    a, b, c = faces.T
    ab, bc, ca = mid.T
    f4 = np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    n1 = v + len(edges)
    if target < n1 or target - n1 > len(f4):
        raise ValueError(f"target {target}: a single refinement gives {n1}..{n1 + len(f4)} vertices")
    rows = [np.arange(v), np.repeat(np.arange(v, n1), 2)]
    cols = [np.arange(v), edges.ravel()]
    wts = [np.ones(v), np.full(2 * len(edges), 0.5)]
    p1 = sp.csr_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n1, v))
    k = target - n1
    split, keep = f4[:k], f4[k:]
    cen = n1 + np.arange(k)
    f3 = np.concatenate(
        [
            np.stack(t, 1)
            for t in ((split[:, 0], split[:, 1], cen), (split[:, 1], split[:, 2], cen), (split[:, 2], split[:, 0], cen))
        ]
    )
    pc = sp.csr_matrix((np.full(3 * k, 1 / 3), (np.repeat(np.arange(k), 3), split.ravel())), shape=(k, n1))
    p = sp.vstack([p1, pc @ p1]).tocsr()
    pos = p @ positions
    return pos, np.concatenate([keep, f3]).astype(np.int64), p


def _interpolated(t, p, bits: int = 7, block: int = 8192):
    """The SparseTransfer of vertices P @ T (T the 1-channel float transfer ``t``), requantised per row."""
    from scipy import sparse as sp

    from prtkit.wavelet import quantize, sparse_from_rows

    m = t.n_coefficients
    cols = np.repeat(np.arange(m), np.diff(t.indptr))
    tt = sp.csr_matrix((t.values.astype(np.float64) * t.step[t.rows], (t.rows, cols)), shape=(t.n_vertices, m))
    parts, steps = [], []
    for lo in range(0, p.shape[0], block):
        x = (p[lo : lo + block] @ tt).toarray()
        q, step = quantize(x, bits)
        r, c = np.nonzero(q)
        parts.append((r + lo, c, q[r, c]))
        steps.append(step)
    return sparse_from_rows(t.size, p.shape[0], 1, bits, parts, np.concatenate(steps))


def _best(fn, repeats=7, clock=time.perf_counter):
    fn()
    best = np.inf
    for _ in range(repeats):
        t = clock()
        fn()
        best = min(best, clock() - t)
    return best


def run(quick: bool = False, rounds: int = 3) -> dict:
    from prtkit.geometry import load_mesh
    from prtkit.kinds.wavelet.build import bake_wavelet_mesh
    from prtkit.lights import load_environment
    from prtkit.lights.wavelet import project_wavelet
    from prtkit.relight.wavelet import relight_wavelet
    from prtkit.transfer import BakeOptions
    from prtkit.wavelet import sparse_from_dense

    size = 8 if quick else 16
    mesh = load_mesh(BUNNY)
    v = mesh.n_vertices
    opt = BakeOptions(mode="shadowed", threads=2, quiet=True)
    walls, cpus, embs, emb_cpus = [], [], [], []
    for _ in range(1 if quick else rounds):  # alternated: a noisy neighbour slows both alike
        t, c = time.perf_counter(), time.process_time()
        bake = bake_wavelet_mesh(mesh, opt, cube_size=size, bits=32)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        emb, n_rays = _embree_same_rays(mesh, size, opt.seed, cpu=emb_cpus)
        embs.append(emb)
    bake_s, emb_s = min(walls), min(embs)
    per_round = [w / e for w, e in zip(walls, embs)]
    cpu_ratio = statistics.median(c / e for c, e in zip(cpus, emb_cpus))
    out: dict = {
        "bake": {
            "cube_size": size,
            "vertices": v,
            "rays": n_rays,
            "bake_seconds": bake_s,
            "seconds_per_vertex": bake_s / v,
            "embree_seconds": emb_s,
            "ratio_bake_over_embree": bake_s / emb_s,
            "ratio_per_round_median": statistics.median(per_round),
            "ratio_cpu_median": cpu_ratio,
            "ratio_cpu_first_round": cpus[0] / emb_cpus[0],
            "cpu": cpu_vector_extensions(),
        }
    }
    print(
        f"  bake N={size}: {bake_s:6.2f} s ({1e3 * bake_s / v:.3f} ms/vertex, {n_rays / v:.0f} shadow rays/vertex); "
        f"Embree alone {emb_s:6.2f} s; ratio {bake_s / emb_s:.2f} best of {len(walls)}, "
        f"{statistics.median(per_round):.2f} median, CPU time {cpu_ratio:.2f} median ({cpus[0] / emb_cpus[0]:.2f} "
        f"first round; {cpu_vector_extensions()})",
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
    meshes = [("bunny", transfers[7])]
    if not quick:
        # The 160k-vertex scene of Ng 2003: the bunny refined once (plus centroid splits), its transfer
        # interpolated from the bake and requantised at 7 bits.
        _, _, p = _subdivided(mesh.positions, mesh.faces, 160_000)
        meshes.append(("160k", _interpolated(bake.transfer, p, 7)))
    del transfers, bake
    for name, mono in meshes:
        for kind, tr in (("mono", mono), ("colour", _colour(mono))):
            _ = tr.relight_form  # built once per transfer, not per frame
            for k in (100, 200, 1000):
                kk = min(k, 6 * size * size)
                lk = light.terms(kk, "area")
                fast = 1e3 * _best(lambda: relight_wavelet(tr, lk, backend="numba"), 30)
                # One thread's CPU time: what a frame costs a free core, robust to a loaded machine.
                cpu1 = 1e3 * _best(lambda: relight_wavelet(tr, lk, backend="numba", threads=1), 15, time.thread_time)
                ref = 1e3 * _best(lambda: relight_wavelet(tr, lk, backend="numpy"), 3)
                out[f"relight {name} {kind} K={k}"] = {
                    "vertices": tr.n_vertices,
                    "terms": kk,
                    "numba_ms": fast,
                    "numba_1thread_cpu_ms": cpu1,
                    "numpy_ms": ref,
                    "speedup": ref / fast,
                }
                print(
                    f"  relight {name:5s} ({tr.n_vertices:6d} v) {kind:6s} K={kk:4d} (7 bits): fused {fast:7.2f} ms/frame "
                    f"({1e3 / fast:6.1f} Hz), 1-thread CPU {cpu1:7.2f} ms ({1e3 / cpu1:6.1f} Hz), numpy {ref:7.2f} ms "
                    f"({ref / fast:4.1f}x)",
                    flush=True,
                )
    return out
