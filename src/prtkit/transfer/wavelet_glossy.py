"""Glossy transfer in the Haar-wavelet cube basis with a separable BRDF (Liu, Sloan, Shum & Snyder 2004; Wang,
Tran & Luebke 2004; docs/wavelet.md, "Glossy wavelet bakes").

With the BRDF factored as F(wo, wi) ~= sum_k g_k(wo) h_k(wi) in the vertex's local frame
(:mod:`prtkit.transfer.separable_brdf`; R_x the frame, local = R_x w), the exit radiance is

    B(x, wo) = D y_0(x) + S sum_k g_k(R_x wo) y_k(x),      y_k(x) = sum_p T_kp L_p,
    T_kp = int_{texel p} V(x, w) h_k(R_x w) dw,            T_0p = 1/pi int_{texel p} V(x, w) max(n.w, 0) dw

on the global N x N x 6 cube of the wavelet light (L_p its mean texel radiance), so each y_k is the diffuse
wavelet dot product with another transfer cube.  Row 0 (the exact diffuse term) is stored when the material
has a diffuse part.  Per vertex the R = K (+1) rows are Haar-transformed per face, quantised per row and
stored sparse like the diffuse wavelet bake: one :class:`prtkit.wavelet.SparseTransfer` of V R rows of one
channel (row v R + r; the transfer is colourless, D and S are applied at relight).

Integration: each texel is cut into s x s strata (s as for the diffuse wavelet bake,
:func:`prtkit.transfer.wavelet.strata_per_side`), one ray per stratum at its centre moved by a jitter that
is a hash of (seed, vertex, stratum) -- a vertex's rays are a function of the vertex alone, not of the block
it is traced in -- weighted by the stratum's solid angle; rays with n.w <= 0 are not cast (V = 0 below the
tangent plane).  ``unshadowed``: V = 1 above it, no rays.  Every sum is elementwise or along one vertex's own
axis, so the bake does not depend on the thread count or the block size.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from .. import wavelet
from ..geometry.mesh import Mesh, combine
from ..geometry.raycast import default_threads, ray_epsilon
from ..geometry.warp_raycast import make_ray_scene
from ..progress import progress
from .options import BakeOptions
from .separable_brdf import SeparableBRDF
from .tangent_frames import local_frames, to_local
from .trace_kernels import kernels
from .tracing import run_blocks
from .wavelet import DEFAULT_BITS, DEFAULT_CUBE_SIZE, strata_per_side
from .wavelet_kernels import STRATA_BOUNDS, encode_rows, seed_key, sparse_rows

WAVELET_GLOSSY_MODES = ("unshadowed", "shadowed")
#: Strata (ray directions) per work block (one Embree call).
BLOCK_STRATA = 1 << 17


@dataclass
class WaveletGlossyTransferResult:
    """transfer: V R rows (row v R + r; r = 0 the diffuse row when ``diffuse_row``); stats: counts, timings."""

    transfer: wavelet.SparseTransfer
    rows_per_vertex: int
    diffuse_row: bool
    options: BakeOptions
    stats: dict = field(default_factory=dict)


def _hash_uniform(seed: int, vertices: np.ndarray, count: int) -> np.ndarray:
    """(len(vertices), count) uniforms in [0, 1) from splitmix64 of (seed, vertex, index): per vertex, no state."""
    with np.errstate(over="ignore"):
        v = vertices.astype(np.uint64)[:, None]
        i = np.arange(count, dtype=np.uint64)[None, :]
        z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + v * np.uint64(0xD1B54A32D192ED03)
        z = z + i * np.uint64(0x94D049BB133111EB) + np.uint64(0x5741_5647)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


class _Strata:
    """Stratified jittered directions of a vertex block on the cube (s x s strata per texel), with weights."""

    def __init__(self, size: int, sub: int, seed: int):
        self.n, self.sub, self.m = size, sub, size * sub
        self.centres = (np.arange(self.m) + 0.5) / self.m * 2.0 - 1.0
        self.omega = wavelet.grid_solid_angles(self.m)  # (M, M) per face
        self.seed = seed

    def directions(self, lo: int, hi: int) -> np.ndarray:
        m = self.m
        j = (_hash_uniform(self.seed, np.arange(lo, hi), 2 * 6 * m * m).reshape(hi - lo, 2, 6, m, m) - 0.5) * (2.0 / m)
        a = self.centres[None, None, None, :] + j[:, 0]
        b = self.centres[None, None, :, None] + j[:, 1]
        return np.stack([wavelet.face_directions(f, a[:, f], b[:, f]) for f in range(6)], axis=1)


def bake_wavelet_glossy(
    mesh: Mesh,
    brdf: SeparableBRDF,
    size: int = DEFAULT_CUBE_SIZE,
    options: BakeOptions | None = None,
    *,
    rays: int | None = None,
    bits: int = DEFAULT_BITS,
    blockers: Sequence[Mesh] = (),
    diffuse_row: bool = True,
    block_vertices: int | None = None,
) -> WaveletGlossyTransferResult:
    """Bake the K (+1) glossy wavelet transfer rows of every vertex of ``mesh`` (module docstring).

    brdf : the factored BRDF (:func:`prtkit.transfer.separable_brdf.factor_brdf`); size : cube face size N;
    rays : rays per vertex (default 12 N^2, as the diffuse wavelet bake); bits : 6, 7, 8, 16 or 32.
    From ``options``: mode (unshadowed | shadowed), seed, threads, max_distance, device, quiet.
    block_vertices : vertices per work block (default: about :data:`BLOCK_STRATA` strata); the result does not
    depend on it, nor on the threads.
    """
    with threadpool_limits(1, user_api="blas"):
        return _bake(mesh, brdf, size, options, rays, bits, blockers, diffuse_row, block_vertices, dense=False)


def glossy_transfer_cubes(
    mesh: Mesh,
    brdf: SeparableBRDF,
    size: int = DEFAULT_CUBE_SIZE,
    options: BakeOptions | None = None,
    *,
    rays: int | None = None,
    blockers: Sequence[Mesh] = (),
    diffuse_row: bool = True,
) -> np.ndarray:
    """The dense pixel-domain rows (V, R, 6 N^2) float64 before the transform (small meshes, tests)."""
    with threadpool_limits(1, user_api="blas"):
        return _bake(mesh, brdf, size, options, rays, None, blockers, diffuse_row, None, dense=True)


def _bake(mesh, brdf, size, options, rays, bits, blockers, diffuse_row, block_vertices, dense):
    opt = (options or BakeOptions()).check()
    if opt.mode not in WAVELET_GLOSSY_MODES:
        raise ValueError(
            f"mode: the glossy wavelet baker has modes {', '.join(WAVELET_GLOSSY_MODES)}, got {opt.mode!r}"
        )
    if not isinstance(brdf, SeparableBRDF):
        raise ValueError(f"brdf: expected a SeparableBRDF, got {type(brdf).__name__}")
    n = wavelet.check_cube_size(size)
    if bits is not None:
        bits = wavelet.check_bits(bits)
    sub = strata_per_side(n, rays)
    strata = _Strata(n, sub, opt.seed)
    k, d0 = brdf.terms, int(bool(diffuse_row))
    r_rows = k + d0
    v_main = mesh.n_vertices
    threads = opt.threads or default_threads()
    # The frames from the normals as a file stores them (float32), so a loaded bake relights with the same frames.
    frames = local_frames(mesh.normals.astype(np.float32).astype(np.float64))
    shadowed = opt.mode == "shadowed"
    scene = origins = None
    tfar = np.inf if opt.max_distance is None else opt.max_distance
    if shadowed:
        all_meshes = [mesh] + list(blockers)
        positions, faces, _ = combine(all_meshes)
        scene = make_ray_scene(positions, faces, opt.device)
        eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
        origins = (mesh.positions + eps * mesh.normals).astype(np.float32)
    per = 6 * strata.m * strata.m
    bins = 6 * n * n
    step = block_vertices if block_vertices is not None else max(1, BLOCK_STRATA // per)
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"block_vertices: expected a positive integer, got {block_vertices!r}")
    blocks = [(lo, min(lo + int(step), v_main)) for lo in range(0, v_main, int(step))]
    kern = kernels(v_main * per)  # compiled loops for a large bake: the same bits, a fraction of the time
    bufs = threading.local()
    fused = getattr(scene, "loops", None) if kern is not None and shadowed else None
    if kern is not None:
        s0, texels = seed_key(opt.seed), brdf.light_texels
        src = origins if shadowed else np.zeros((v_main, 3), np.float32)
        bounds = np.array(STRATA_BOUNDS)

    def encode(rows, lo, vb, cast):
        rows = rows.reshape(vb, r_rows, bins)
        if dense:
            return rows.copy(), None, cast  # fast_block's rows are a per-thread buffer
        if kern is not None:
            part, st = encode_rows(kern, rows.reshape(vb * r_rows, bins), n, bits, lo * r_rows, bufs, True)
            return part, st, cast
        coeffs = wavelet.cube_to_wavelet(rows.reshape(vb * r_rows, 6, n, n))
        q, st = wavelet.quantize(coeffs, bits)
        rr, col = np.nonzero(q)
        return (rr + lo * r_rows, col, q[rr, col]), st, cast

    def fast_block(lo, hi):
        vb = hi - lo
        cap = vb * per
        buf = getattr(bufs, "arrays", None)
        if buf is None or buf[0].shape[0] < cap:  # reused: fresh arrays cost a page fault per 4 kB each block
            buf = bufs.arrays = (
                np.empty((cap, 3), np.float32), np.empty((cap, 3), np.float32),
                np.empty((cap, 3)), np.empty(cap, np.int64), np.empty(vb * r_rows * bins), np.empty(cap, np.uint8),
            )  # fmt: skip
        o, d, loc, index = buf[:4]
        if fused is not None:  # prtkit's compiled loop makes each stratum's ray and casts it (the same bits)
            cnt = fused.glossy_strata(
                s0, lo, hi, strata.m, strata.centres, frames, src, tfar, bounds, loc, index, buf[5]
            )
            occ = buf[5][:cnt].view(np.bool_)
        else:
            cnt = kern["glossy_rays"](s0, lo, hi, strata.m, strata.centres, frames, src, o, d, loc, index)
            occ = scene.occluded(o[:cnt], d[:cnt], tfar) if shadowed else np.zeros(cnt, bool)
        rows = buf[4][: vb * r_rows * bins]
        rows.fill(0.0)  # the texel sums start from +0.0, as np.zeros
        kern["glossy_rows"](
            cnt, index, loc, occ, strata.omega, texels, brdf.resolution, strata.m, strata.sub, n, d0, k, rows
        )
        return encode(rows, lo, vb, cnt if shadowed else 0)

    def block(lo, hi):
        d = strata.directions(lo, hi)  # (vb, 6, M, M, 3) global
        loc = to_local(frames[lo:hi], d)
        lit = loc[..., 2] > 0
        w = np.where(lit, strata.omega, 0.0)
        cast = 0
        if shadowed:
            owner, fi, ii, jj = np.nonzero(lit)
            occ = scene.occluded(origins[lo + owner], d[owner, fi, ii, jj], tfar)
            w[owner[occ], fi[occ], ii[occ], jj[occ]] = 0.0
            cast = int(owner.shape[0])
        vb = hi - lo
        sel = np.nonzero(lit)
        wl = w[sel]
        # Each stratum's texel, numbered per vertex and row; bincount adds in input order, one vertex's strata
        # after another's: a texel's sum depends on that vertex's own strata only.
        texel = (sel[1] * n + sel[2] // strata.sub) * n + sel[3] // strata.sub
        base = sel[0] * (r_rows * bins) + texel
        rows = np.zeros(vb * r_rows * bins)
        if d0:
            rows += np.bincount(base, weights=wl * (loc[sel][:, 2] * (1.0 / math.pi)), minlength=rows.size)
        h = brdf.light(loc[sel])  # (n_lit, K)
        for j in range(k):
            rows += np.bincount(base + (d0 + j) * bins, weights=h[:, j] * wl, minlength=rows.size)
        return encode(rows, lo, vb, cast)

    with progress(v_main * per, "glossy wavelet rays", unit="ray", quiet=opt.quiet) as bar:
        out = run_blocks(block if kern is None else fast_block, blocks, threads, bar, per)
    stats: dict = {"vertices": v_main, "faces": mesh.n_faces, "cube_size": n, "threads": threads}
    stats.update(strata_per_side=sub, brdf_terms=k, rows_per_vertex=r_rows, block_vertices=int(step))
    stats["rays_per_vertex"] = sum(o[2] for o in out) / max(1, v_main)
    if dense:
        return np.concatenate([o[0] for o in out]) if out else np.zeros((0, r_rows, 6 * n * n))
    steps = np.concatenate([o[1] for o in out]) if out else np.zeros(0)
    parts = [o[0] for o in out]
    if kern is not None:
        t = sparse_rows(kern, n, v_main * r_rows, 1, bits, parts, steps, threads)
    else:
        t = wavelet.sparse_from_rows(n, v_main * r_rows, 1, bits, parts, steps)
    stats.update(bits=bits, nnz=t.nnz, nonzero_fraction=t.nonzero_fraction, nbytes=t.nbytes)
    return WaveletGlossyTransferResult(t, r_rows, bool(d0), opt, stats)


__all__ = [
    "BLOCK_STRATA",
    "WAVELET_GLOSSY_MODES",
    "WaveletGlossyTransferResult",
    "bake_wavelet_glossy",
    "glossy_transfer_cubes",
]
