"""Diffuse transfer in the Haar-wavelet cube basis (Ng, Ramamoorthi & Hanrahan 2003, "All-Frequency
Shadows Using Non-Linear Wavelet Lighting Approximation", sections 3-4).

For a vertex at x with normal n and albedo rho, the transfer cube holds, per
texel p of an N x N x 6 cube (:mod:`prtkit.wavelet.cube`),

    T_p = rho/pi * int_{texel p} V(x, w) max(n.w, 0) dw        (dimensionless)

so that exit radiance under a light of mean texel radiance L_p is
B = sum_p T_p L_p = sum_i That_i Lhat_i (Ng 2003 eq. 2; the texel solid
angles live here, see :mod:`prtkit.wavelet.haar`).  Then T is
Haar-transformed per face, quantised per row and stored sparse by
coefficient (:class:`prtkit.wavelet.SparseTransfer`).

* unshadowed: V = 1; each texel is integrated in closed form by a fixed
  sub x sub midpoint rule (``sub_unshadowed``, exact sub-texel solid
  angles), so a white furnace gives rho to O((N sub)^-2).
* shadowed: each texel is cut into sub x sub strata (sub = floor(sqrt(rays
  / 3 N^2)), at least 1: ``rays`` counts the rays per vertex over the upper
  hemisphere, default 4 per texel there, i.e. 12 N^2); one ray per stratum
  at its centre moved by a seeded jitter; the texel's estimate is its
  unshadowed integral U_p times the cosine-weighted visible fraction of its
  rays, U_p * sum_j V_j c_j Omega_j / sum_j c_j Omega_j (c_j = max(n.w_j, 0),
  Omega_j the stratum's solid angle), so an unoccluded vertex gets exactly
  the unshadowed transfer.  Rays with n.w <= 0 are not cast.
* interreflected: T = T^0 + ... + T^B with T^0 the shadowed transfer and
  T^b(x) = rho/pi * sum_j T^{b-1}(hit_j) max(n.w_j, 0) Omega_j over the front
  hits (Sloan 2002 section 5, the SH baker's gather; linear, so done in the
  pixel domain before the transform).  Dense in memory: V x C x 6 N^2 floats.

Hits on the back of a triangle occlude but carry no light, as in the SH baker.

Dot products and texel sums are written out in a fixed order (not BLAS, einsum or ``sum``, whose order
varies by CPU and shape): large bakes run them compiled (:mod:`.wavelet_kernels`), to the same bytes.
"""

from __future__ import annotations

import functools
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
from .options import DEFAULT_BITS, DEFAULT_CUBE_SIZE, BakeOptions
from .trace_kernels import kernels
from .tracing import run_blocks, vertex_albedo, vertex_blocks
from .wavelet_kernels import encode_rows, sparse_rows, trace_block

WAVELET_MODES = ("unshadowed", "shadowed", "interreflected")
#: Sub-texels per texel side of the unshadowed closed form.
SUB_UNSHADOWED = 4


@dataclass
class WaveletTransferResult:
    """transfer: the sparse quantised wavelet transfer of the requested mode; stats: counts and timings.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.wavelet import WaveletTransferResult, bake_wavelet
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> r = bake_wavelet(tri, 2, BakeOptions(mode="unshadowed"))
    >>> isinstance(r, WaveletTransferResult), r.options.mode, r.transfer.n_vertices
    (True, 'unshadowed', 3)
    """

    transfer: wavelet.SparseTransfer
    options: BakeOptions
    stats: dict = field(default_factory=dict)


def default_rays(size: int) -> int:
    """Default rays per vertex: 4 per upper-hemisphere texel, 12 N^2.

    Examples
    --------
    >>> from prtkit.transfer.wavelet import default_rays
    >>> default_rays(2), default_rays(16)  # 12 N^2
    (48, 3072)
    """
    return 12 * wavelet.check_cube_size(size) ** 2


def strata_per_side(size: int, rays: int | None) -> int:
    """Strata per texel side for ``rays`` rays per vertex (about 3 N^2 sub^2 fall in the upper hemisphere).

    Examples
    --------
    The default rays give 2 x 2 strata per texel (3 N^2 texels face a hemisphere).

    >>> from prtkit.transfer.wavelet import strata_per_side
    >>> strata_per_side(16, None), strata_per_side(16, 100), strata_per_side(16, 9 * 3 * 256)
    (2, 1, 3)
    >>> strata_per_side(16, 0)
    Traceback (most recent call last):
    ...
    ValueError: rays: must be a positive integer, got 0
    """
    n = wavelet.check_cube_size(size)
    r = default_rays(n) if rays is None else rays
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
        raise ValueError(f"rays: must be a positive integer, got {rays!r}")
    return max(1, math.isqrt(int(r) // (3 * n * n)))


def unshadowed_cubes(normals, size: int, sub: int = SUB_UNSHADOWED) -> np.ndarray:
    """(V, 6 N^2) float64: int_{texel p} max(n.w, 0) dw per texel (no albedo, no 1/pi), sub x sub midpoint rule.

    Examples
    --------
    Summed over the whole cube the clamped cosine integrates to pi (up to the midpoint rule).

    >>> import numpy as np
    >>> from prtkit.transfer.wavelet import unshadowed_cubes
    >>> c = unshadowed_cubes(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), 2, sub=16)
    >>> c.shape, np.round(c.sum(axis=1), 2).tolist()
    ((2, 24), [3.14, 3.14])
    """
    nrm = np.asarray(normals, dtype=np.float64)
    if nrm.ndim != 2 or nrm.shape[1] != 3:
        raise ValueError(f"normals: expected shape (V, 3), got {nrm.shape}")
    n = wavelet.check_cube_size(size)
    dirs, omega = _supersampled(n, wavelet.check_sub(sub))  # checked before the cache: 4.0 is not 4
    d, w, s2 = dirs.reshape(-1, 3), omega.reshape(-1), sub * sub
    out = np.empty((nrm.shape[0], 6 * n * n))
    kern = kernels(nrm.shape[0] * d.shape[0])
    if kern is not None:
        kern["unshadowed"](nrm, dirs.reshape(6 * n * n, s2, 3), omega.reshape(6 * n * n, s2), n, out)
        return out
    step = max(1, (1 << 22) // d.shape[0])
    for lo in range(0, nrm.shape[0], step):
        # n.d written out (not a BLAS product, whose FMAs and order vary by CPU), the S terms added in order:
        # the bits of the compiled loop (wavelet_kernels._unshadowed) on any CPU.
        nb = nrm[lo : lo + step]
        cos = (nb[:, 0:1] * d[None, :, 0] + nb[:, 1:2] * d[None, :, 1]) + nb[:, 2:3] * d[None, :, 2]
        c = (np.maximum(cos, 0.0) * w).reshape(-1, 6 * n * n, s2)
        acc = np.zeros(c.shape[:2])
        for k in range(s2):
            acc += c[:, :, k]
        out[lo : lo + step] = acc
    return out


@functools.lru_cache(maxsize=8)
def _supersampled(n: int, sub: int) -> tuple[np.ndarray, np.ndarray]:
    """wavelet.supersample(n, sub), read-only: built once, not per block (at N 16 twice the compiled sum's cost)."""
    d, w = wavelet.supersample(n, sub)
    d.flags.writeable = w.flags.writeable = False
    return d, w


class _Strata:
    """The stratified directions of a vertex block: strata centres with a seeded jitter each, weights, pooling."""

    def __init__(self, size: int, sub: int, seed: int, sub_unshadowed: int):
        self.n, self.sub, self.sub_u = size, sub, sub_unshadowed
        self.m = size * sub
        self.centres = (np.arange(self.m) + 0.5) / self.m * 2.0 - 1.0
        # Midpoint weights of the strata (M, M); M = N sub is a power of two only when sub is (--rays 7000 at
        # N = 16 gives sub 3, M 48): the grid's, not the wavelet cube's, solid angles.
        self.omega = wavelet.grid_solid_angles(self.m)
        self.seed = seed

    def generator(self, lo: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, 0x5741_5645, lo])  # the block of vertices from lo's jitter

    def uniforms(self, lo: int, hi: int) -> np.ndarray:
        """(2, vb, 6, M, M) the jitter's uniforms of the strata of vertices lo..hi: :meth:`generator` (lo)'s."""
        return self.generator(lo).random((2, hi - lo, 6, self.m, self.m))

    def directions(self, lo: int, hi: int) -> np.ndarray:
        """(vb, 6, M, M, 3) unit directions of the strata of vertices lo..hi (jitter seeded by (seed, lo))."""
        m = self.m
        j = (self.uniforms(lo, hi) - 0.5) * (2.0 / m)
        a = self.centres[None, None, None, :] + j[0]
        b = self.centres[None, None, :, None] + j[1]
        return np.stack([wavelet.face_directions(f, a[:, f], b[:, f]) for f in range(6)], axis=1)

    def pool(self, x: np.ndarray) -> np.ndarray:
        """(vb, 6, M, M) stratum values -> (vb, 6 N^2) texel sums."""
        n, s = self.n, self.sub
        y = x.reshape(x.shape[0], 6, n, s, n, s)
        acc = np.zeros((x.shape[0], 6, n, n))
        for a in range(s):  # in a fixed order (wavelet_kernels._wavelet_geo's): numpy's own varies with the shape
            for b in range(s):
                acc += y[:, :, :, a, :, b]
        return acc.reshape(x.shape[0], 6 * n * n)


def _trace_block(scene, origins, normals, strata, lo, hi, tfar, keep_hits):
    """Geometric cubes (vb, 6 N^2) and (optionally) the front hits with their weights.

    Per texel: U_p (the closed form of :func:`unshadowed_cubes`) times the cosine-weighted visible fraction of
    its strata, sum_j V_j c_j Omega_j / sum_j c_j Omega_j (c_j = n.w_j > 0); a texel none of whose rays
    leaves the surface counts as visible.  Unoccluded, this is exactly U."""
    d = strata.directions(lo, hi)  # (vb, 6, M, M, 3)
    nb = normals[lo:hi, None, None, None, :]
    cos = (d[..., 0] * nb[..., 0] + d[..., 1] * nb[..., 1]) + d[..., 2] * nb[..., 2]  # fixed order, not einsum's
    lit = cos > 0
    owner, fi, ii, jj = np.nonzero(lit)
    dirs = d[owner, fi, ii, jj]
    o = origins[lo + owner]
    if keep_hits:
        prim, u, v, _ = scene.intersect(o, dirs, tfar)
        hit = prim >= 0
    else:
        hit = scene.occluded(o, dirs, tfar)
        prim = u = v = None
    cw = np.where(lit, cos, 0.0) * strata.omega
    vis = np.zeros(cos.shape, np.float64)
    vis[owner[~hit], fi[~hit], ii[~hit], jj[~hit]] = 1.0
    den = strata.pool(cw)
    unsh = unshadowed_cubes(normals[lo:hi], strata.n, strata.sub_u)
    share = np.divide(unsh, den, out=np.zeros_like(den), where=den > 0)  # U_p / sum_j c_j Omega_j
    geo = np.where(den > 0, share * strata.pool(vis * cw), unsh)
    hits = None
    if keep_hits:
        k = np.flatnonzero(hit)
        front = np.einsum("ij,ij->i", scene.face_normal[prim[k]], dirs[k]) < 0
        k = k[front]
        texel = (fi[k] * strata.n + ii[k] // strata.sub) * strata.n + jj[k] // strata.sub
        w = cw[owner[k], fi[k], ii[k], jj[k]] * share[owner[k], texel]
        hits = (owner[k] + lo, prim[k], u[k].astype(np.float64), v[k].astype(np.float64), w)
    return geo, hits, int(owner.shape[0])


def _encode(geo_rows, rho_rows, size, bits, row0, bufs, kern=None):
    """Pixel-domain geometric rows (vb, 6N^2) x rho/pi (vb, C) -> Haar, quantise -> COO part and steps
    (bufs: a ``threading.local``, the per-thread scratch, :func:`.wavelet_kernels.encode_rows`)."""
    (vb, c), size_t = rho_rows.shape, rho_rows.size * 6 * size * size
    x = getattr(bufs, "pixels", np.empty(0))
    if x.size < size_t:
        x = bufs.pixels = np.empty(size_t)
    t = np.multiply(rho_rows[:, :, None] / math.pi, geo_rows[:, None, :], out=x[:size_t].reshape(vb, c, -1))
    if kern is not None:
        return encode_rows(kern, t.reshape(vb * c, -1), size, bits, row0 * c, bufs, compact=True)
    return _encode_dense(t, size, bits, row0)


def _encode_dense(t, size, bits, row0=0):
    """Dense pixel-domain transfer (V, C, 6N^2) of vertices row0.. -> (COO part, steps)."""
    v, c, _ = t.shape
    w = wavelet.cube_to_wavelet(t.reshape(v * c, 6, size, size))
    q, step = wavelet.quantize(w, bits)
    r, col = np.nonzero(q)
    return (r + row0 * c, col, q[r, col]), step


def bake_wavelet(
    mesh: Mesh,
    size: int = DEFAULT_CUBE_SIZE,
    options: BakeOptions | None = None,
    *,
    rays: int | None = None,
    bits: int = DEFAULT_BITS,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    sub_unshadowed: int = SUB_UNSHADOWED,
) -> WaveletTransferResult:
    """Bake wavelet transfer for every vertex of ``mesh`` (module docstring).

    size : cube face size N (a power of two); rays : rays per vertex over the
    hemisphere (default 12 N^2; ``options.rays`` and ``options.order`` are the
    SH baker's and not used); bits : 6, 7, 8, 16 or 32.  From ``options``:
    mode (unshadowed | shadowed | interreflected), bounces, channels, seed,
    threads, max_distance, quiet.  blockers / albedo as for
    :func:`prtkit.transfer.bake_diffuse`.

    Examples
    --------
    Quantised and sparse, the transfer decodes to the dense cubes' Haar transform within the quantisation step.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.wavelet import bake_wavelet, transfer_cubes
    >>> from prtkit.wavelet import cube_to_wavelet
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> t = bake_wavelet(tri, 2, BakeOptions(mode="unshadowed"), bits=16).transfer
    >>> haar = cube_to_wavelet(transfer_cubes(tri, 2, BakeOptions(mode="unshadowed"))).reshape(3, 1, 24)
    >>> t.n_vertices, t.size, t.bits, bool(np.all(np.abs(t.to_dense() - haar) <= t.step.max()))
    (3, 2, 16, True)
    """
    with threadpool_limits(1, user_api="blas"):
        return _bake(mesh, size, options, rays, bits, blockers, albedo, sub_unshadowed)


def transfer_cubes(
    mesh: Mesh,
    size: int = 16,
    options: BakeOptions | None = None,
    *,
    rays: int | None = None,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    sub_unshadowed: int = SUB_UNSHADOWED,
) -> np.ndarray:
    """The dense pixel-domain transfer cubes (V, C, 6, N, N) float64 before the transform (small meshes, tests).

    Examples
    --------
    Unshadowed with albedo 1, each vertex's cube sums to (1 / pi) x pi = 1, up to the midpoint rule.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.wavelet import transfer_cubes
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> c = transfer_cubes(tri, 2, BakeOptions(mode="unshadowed"), sub_unshadowed=16)
    >>> c.shape, np.round(c.sum(axis=(2, 3, 4)), 2).ravel().tolist()
    ((3, 1, 6, 2, 2), [1.0, 1.0, 1.0])
    """
    with threadpool_limits(1, user_api="blas"):
        dense = _bake(mesh, size, options, rays, None, blockers, albedo, sub_unshadowed)
    n = wavelet.check_cube_size(size)
    return dense.reshape(dense.shape[0], dense.shape[1], 6, n, n)


def _bake(mesh, size, options, rays, bits, blockers, albedo, sub_unshadowed):
    """bits None: return the dense pixel-domain transfer (V, C, 6N^2); else a WaveletTransferResult."""
    opt = (options or BakeOptions()).check()
    if opt.mode not in WAVELET_MODES:
        raise ValueError(f"mode: the wavelet baker has modes {', '.join(WAVELET_MODES)}, got {opt.mode!r}")
    n = wavelet.check_cube_size(size)
    bits = None if bits is None else wavelet.check_bits(bits)
    sub = strata_per_side(n, rays)
    C, threads = opt.channels, opt.threads or default_threads()
    rho = vertex_albedo(mesh, C, albedo)
    v_main = mesh.n_vertices
    stats: dict = {"vertices": v_main, "faces": mesh.n_faces, "cube_size": n, "threads": threads}

    if opt.mode == "unshadowed":
        parts, steps, scratch = [], [], threading.local()
        step = max(1, (1 << 20) // (6 * n * n * sub_unshadowed**2))
        dense = np.empty((v_main, C, 6 * n * n)) if bits is None else None
        for lo in range(0, v_main, step):
            hi = min(lo + step, v_main)
            geo = unshadowed_cubes(mesh.normals[lo:hi], n, sub_unshadowed)
            if dense is not None:
                dense[lo:hi] = (rho[lo:hi, :, None] / math.pi) * geo[:, None, :]
            else:
                part, st = _encode(geo, rho[lo:hi], n, bits, lo, scratch)
                parts.append(part)
                steps.append(st)
        if dense is not None:
            return dense
        stats["sub_unshadowed"] = sub_unshadowed
        return _result(n, v_main, C, bits, parts, steps, opt, stats)

    all_meshes = [mesh] + list(blockers)
    positions, faces, _ = combine(all_meshes)
    scene = make_ray_scene(positions, faces, opt.device)
    normals = np.vstack([m.normals for m in all_meshes])
    bouncing = opt.mode == "interreflected" and opt.bounces > 0
    n_trace = positions.shape[0] if bouncing else v_main
    rho_all = np.vstack([rho] + [vertex_albedo(b, C, albedo) for b in blockers]) if bouncing else rho
    eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
    origins = (positions[:n_trace] + eps * normals[:n_trace]).astype(np.float32)
    nrm = normals[:n_trace].astype(np.float64)
    m = n * sub
    strata = _Strata(n, sub, opt.seed, sub_unshadowed)
    tfar = np.inf if opt.max_distance is None else opt.max_distance
    est_rays = 3 * m * m
    blocks = vertex_blocks(n_trace, 6 * m * m, 1 << 18)
    stats.update(strata_per_side=sub, ray_epsilon=eps, traced_vertices=n_trace)
    dense_out = bits is None or bouncing
    kern = None if bouncing else kernels(n_trace * 6 * m * m)
    bufs = threading.local()

    def block(lo, hi):
        if kern is not None:
            unsh = unshadowed_cubes(nrm[lo:hi], n, sub_unshadowed)
            (geo, cast), hits = trace_block(kern, scene, origins, nrm, strata, lo, hi, tfar, bufs, unsh), None
        else:
            geo, hits, cast = _trace_block(scene, origins, nrm, strata, lo, hi, tfar, bouncing)
        if dense_out:
            return (rho_all[lo:hi, :, None] / math.pi) * geo[:, None, :], hits, cast
        part, st = _encode(geo, rho_all[lo:hi], n, bits, lo, bufs, kern)
        return (part, st), None, cast

    with progress(n_trace * est_rays, "shadow rays", unit="ray", quiet=opt.quiet) as bar:
        out = run_blocks(block, blocks, threads, bar, est_rays)
    cast = sum(o[2] for o in out)
    stats["rays_per_vertex"] = cast / max(1, n_trace)
    if not dense_out:
        return _result(n, v_main, C, bits, [o[0][0] for o in out], [o[0][1] for o in out], opt, stats, kern)
    direct = np.concatenate([o[0] for o in out]).astype(np.float32)  # (n_trace, C, 6N^2)
    if bouncing:
        direct = _bounces(direct, [o[1] for o in out], faces, rho_all, opt.bounces, opt.quiet)
    direct = direct[:v_main].astype(np.float64)
    if bits is None:
        return direct
    part, st = _encode_dense(direct, n, bits)
    return _result(n, v_main, C, bits, [part], [st], opt, stats)


def _bounces(direct, hits, faces, rho, bounces, quiet):
    """direct + B gathered bounces (pixel domain, float64 sum); hits per block from :func:`_trace_block`.

    The radiance reaching x along w_j is the hit point's exit radiance, sum_q T^{b-1}_q(hit) L_q, so
    T^b_q(x) = rho/pi * sum_j cos_j Omega_j T^{b-1}_q(hit_j) (barycentric interpolation on the hit
    triangle).  The gather is one sparse matrix G (vertices x vertices, the weights of every hit on
    the three corners of its triangle, duplicates summed), applied once per bounce.
    """
    n_trace, C, m = direct.shape
    owner = np.concatenate([h[0] for h in hits])
    prim = np.concatenate([h[1] for h in hits])
    u, v, w = (np.concatenate([h[k] for h in hits]) for k in (2, 3, 4))
    f = faces[prim]
    from scipy import sparse  # here, not at the top: scipy costs every bake's start-up

    g = sparse.coo_matrix(
        (np.concatenate([(1 - u - v) * w, u * w, v * w]), (np.tile(owner, 3), f.T.reshape(-1))),
        shape=(n_trace, n_trace),
    ).tocsr()
    total = direct.astype(np.float64)
    prev = direct.reshape(n_trace, C * m).astype(np.float64)
    with progress(bounces, "bounces", unit="bounce", quiet=quiet) as bar:
        for _ in range(bounces):
            acc = np.asarray(g @ prev).reshape(n_trace, C, m)
            nxt = (rho[:, :, None] / math.pi) * acc
            total += nxt
            prev = nxt.reshape(n_trace, C * m)
            bar.update(1)
    return total


def _result(n, v, c, bits, parts, steps, opt, stats, kern=None):
    st = np.concatenate(steps) if steps else np.zeros(0)
    threads = stats.get("threads", 1)  # the counting sort's parts are spread over the bake's threads
    make = (lambda *a: sparse_rows(kern, *a, threads=threads)) if kern else wavelet.sparse_from_rows
    sparse = make(n, v, c, bits, parts, st)
    stats.update(bits=bits, nnz=sparse.nnz, nonzero_fraction=sparse.nonzero_fraction, nbytes=sparse.nbytes)
    return WaveletTransferResult(sparse, opt, stats)


__all__ = ["DEFAULT_BITS", "DEFAULT_CUBE_SIZE", "WAVELET_MODES", "SUB_UNSHADOWED", "WaveletTransferResult"]
__all__ += ["default_rays", "strata_per_side", "unshadowed_cubes", "bake_wavelet", "transfer_cubes"]
