"""Glossy PRT: per-vertex transfer matrices (Sloan, Kautz & Snyder 2002, section 6).

A transfer matrix M(x) (n^2 x n^2) maps the distant light's SH vector L to
the SH vector of the *transferred incident radiance* at x, L_in = M L, in the
**global** frame (docs/glossy.md):

* unshadowed:     M = I (the light itself arrives unchanged);
* shadowed:       M_ij = integral_{S^2} V(x, w) y_i(w) y_j(w) dw, with V = 0
                  below the tangent plane (Sloan: the surface blocks the lower
                  hemisphere of an opaque object) and for occluded rays;
* interreflected: M = M^0 + M^1 + ... + M^N, M^0 the shadowed matrix and
                  M^b_ij(x) = integral_{occluded w} y_i(w) [b(h, -w)^T M^{b-1}(h)]_j dw
                  where h is the hit point and b(h, v) the exit-radiance row of
                  the hit surface toward the gathering vertex (view direction
                  v = -w there): b_k = D_h/pi A_l y_k(n_h) + S_h a_l y_k(R_h(v)),
                  i.e. the diffuse part exactly and the glossy lobe at the
                  reflection of the actual gathering direction.

Exit radiance from L_in (prtkit.runtimes.gl.glossy):

    B(x, v) = D/pi sum_k A_l (M L)_k y_k(n) + S sum_k a_l (M L)_k y_k(R),  R = 2 (n.v) n - v

with A_l the clamped-cosine Funk-Hecke factors and a_l those of the
normalised Phong lobe ((e + 1) / 2 pi) max(cos, 0)^e (prtkit.sh.phong).

Estimation: a shared stratified pattern per vertex (diffuse baker's
Hammersley + concentric map, lifted to the *uniform* hemisphere because the
matrix integrand carries no cosine), spun per vertex; the local-frame sums are
one matrix product (V x R) @ (R x n^2(n^2+1)/2) and the move to the global
frame is M = Q M_local Q^T with Q the SH rotation of the vertex frame.

Memory: a matrix of order n is n^4 floats (625 at order 5, 10,000 = 40 KB at order 10, per vertex and
channel), so before anything is traced :func:`check_glossy_memory` compares the bake's estimated peak
(:func:`glossy_bake_bytes`) with the limit ``bake_bytes`` (docs/limits.md) and refuses in one line naming
``order`` (or ``rays``, when the shared ray pattern alone is too big); the work blocks bound their own
arrays by bytes (:data:`BLOCK_BYTES`, :data:`BOUNCE_BLOCK_BYTES`), so they shrink as n^4 grows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from .. import sh
from ..errors import ParameterError
from ..geometry.mesh import Mesh, combine
from ..geometry.raycast import default_threads, ray_epsilon
from ..geometry.warp_raycast import make_ray_scene
from ..limits import memory_problem
from ..progress import progress
from .exact_sums import ray_sums
from .material import GlossyMaterial
from .options import GLOSSY_ORDER, BakeOptions, TransferResult
from .sampling import uniform_hemisphere_pattern, vertex_frames
from .tracing import Tracer, run_blocks, vertex_albedo, vertex_blocks

#: The SH orders a glossy bake accepts.
GLOSSY_ORDERS = tuple(range(GLOSSY_ORDER.lo, GLOSSY_ORDER.hi + 1))
GLOSSY_MODES = ("unshadowed", "shadowed", "interreflected")
#: Rays per block of the direct pass and of a bounce (a bounce keeps an n^2 x n^2 outer product per hit),
#: at most: a block is also cut to :data:`BLOCK_BYTES` of float64 matrices (direct pass: a block's local sums,
#: rotations and their products, about 6 n^4 doubles a vertex) and a bounce's hits are gathered in chunks of
#: :data:`BOUNCE_BLOCK_BYTES` per (hits, C, n^2, n^2) float32 array.  A direct-pass result does not depend on
#: its block (exact sums, per-vertex rotations); up to order 6 the bounce's chunks are its blocks as before.
BLOCK_RAYS = 1 << 16
BOUNCE_BLOCK_RAYS = 1 << 13
BLOCK_BYTES = 1 << 26
BOUNCE_BLOCK_BYTES = 1 << 27
#: Doubles per vertex of a direct-pass block (vis row aside): local sums, rotation, two products, packed sums.
_DIRECT_MATRICES = 6


def _sym_products(y: np.ndarray):
    """y (R, n2) -> (R, n2(n2+1)/2) products y_i y_j for i <= j, and the triu indices."""
    iu = np.triu_indices(y.shape[1])
    return y[:, iu[0]] * y[:, iu[1]], iu


def _unpack_sym(packed: np.ndarray, iu, n2: int) -> np.ndarray:
    out = np.empty(packed.shape[:-1] + (n2, n2), packed.dtype)
    out[..., iu[0], iu[1]] = packed
    out[..., iu[1], iu[0]] = packed
    return out


def hemisphere_matrix(normals, order: int) -> np.ndarray:
    """Closed-form-quality reference (N, n2, n2): integral over the hemisphere about n of y_i y_j
    (the shadowed matrix of a convex object), by Gauss-Legendre quadrature in the +Y frame rotated to n.

    Examples
    --------
    About +Y: int_hemisphere Y_00^2 = 1/2 and int_hemisphere Y_00 Y_2 = 0.282095 x 0.488603 x pi = sqrt(3) / 4.

    >>> import numpy as np
    >>> from prtkit.transfer.glossy import hemisphere_matrix
    >>> m = hemisphere_matrix([[0.0, 1.0, 0.0]], 2)
    >>> m.shape, round(float(m[0, 0, 0]), 6), bool(np.isclose(m[0, 0, 2], np.sqrt(3) / 4))
    ((1, 4, 4), 0.5, True)
    >>> both = hemisphere_matrix([[0, 1, 0], [0, -1, 0]], 2).sum(0)  # the two halves: orthonormality
    >>> bool(np.allclose(m[0], m[0].T)), bool(np.allclose(both, np.eye(4)))
    (True, True)
    """
    # Gauss-Legendre in cos(theta) on (0, 1) (exact for the polynomial integrand) x uniform azimuths.
    x, w = np.polynomial.legendre.leggauss(4 * order + 16)
    ct = 0.5 * (x + 1.0)
    w = 0.5 * w
    nphi = 4 * order + 16
    phi = (np.arange(nphi) + 0.5) * 2 * math.pi / nphi
    c, p = np.meshgrid(ct, phi, indexing="ij")
    st = np.sqrt(1 - c * c)
    d = np.stack([st * np.sin(p), c, st * np.cos(p)], -1).reshape(-1, 3)
    wt = np.repeat(w, nphi) * 2 * math.pi / nphi
    y = sh.eval_basis(d, order)
    up = (y * wt[:, None]).T @ y  # (n2, n2) about +Y
    nrm = np.asarray(normals, dtype=float).reshape(-1, 3)
    alpha, beta, gamma = vertex_frames(nrm, 0)
    rot = sh.rotation_matrix(sh.euler_yxy_matrix(alpha, beta, np.zeros_like(gamma)), order)
    return rot @ up[None] @ np.swapaxes(rot, 1, 2)


# --------------------------------------------------------------------------- memory


def _direct_vertices(order: int, rays: int) -> int:
    """Vertices per block of the direct pass: :data:`BLOCK_RAYS` rays, cut to :data:`BLOCK_BYTES`."""
    n2 = order * order
    by_bytes = BLOCK_BYTES // (8 * (_DIRECT_MATRICES * n2 * n2 + rays))
    return max(1, min(BLOCK_RAYS // rays, by_bytes))


def _bounce_hits(order: int, channels: int) -> int:
    """Hits per chunk of a bounce: :data:`BOUNCE_BLOCK_RAYS`, cut to :data:`BOUNCE_BLOCK_BYTES`."""
    return max(1, min(BOUNCE_BLOCK_RAYS, BOUNCE_BLOCK_BYTES // (4 * channels * order**4)))


def glossy_bake_bytes(vertices: int, traced: int, options: BakeOptions, threads: int = 1) -> int:
    """Estimated peak bytes of a glossy bake of ``vertices`` vertices (``traced`` with the blockers'
    vertices, which a bounce also gathers) with ``options`` (order n, channels C, mode, bounces, rays R)
    on ``threads`` threads.

    A matrix is n^4 float32 per vertex and channel; the peak holds, in units of ``traced`` such matrices,
    max(2, 1 + C) in shadowed mode (the blocks' results while they are joined, then C copies), 5 C with
    bounces (direct, total, the last bounce, the blocks of the next and their join), C unshadowed (the
    identities, once written); plus the shared ray pattern (R x n^2(n^2+1)/2 float64 products, once and
    once more per running block for the exact sums) and each running block's arrays.

    Examples
    --------
    An order-10 matrix is 40 KB a vertex a channel: 10,000 vertices, 3 channels, shadowed, about 1.6 GB.

    >>> from prtkit.transfer.glossy import glossy_bake_bytes
    >>> from prtkit.transfer.options import BakeOptions
    >>> opt = BakeOptions(order=10, channels=3, rays=64)
    >>> round(glossy_bake_bytes(10_000, 10_000, opt) / 1e9, 1)
    1.7
    >>> glossy_bake_bytes(10_000, 10_000, BakeOptions(order=5, rays=64)) < glossy_bake_bytes(10_000, 10_000, opt) / 16
    True
    """
    n = int(options.order)
    n2, C, R = n * n, int(options.channels), int(options.rays)
    matrix = 4 * n2 * n2
    if options.mode == "unshadowed":
        return int(vertices) * C * matrix
    bouncing = options.mode == "interreflected" and options.bounces > 0
    units = 5 * C if bouncing else max(2, 1 + C)
    tri = n2 * (n2 + 1) // 2
    pattern = R * (n2 + tri) * 8 + threads * R * tri * 8
    nb = min(_direct_vertices(n, R), max(1, int(traced)))
    block = nb * 8 * (_DIRECT_MATRICES * n2 * n2 + R)
    if bouncing:
        chunk = _bounce_hits(n, C)  # every ray a front hit at worst (an enclosed scene)
        hits = min(chunk, R * min(max(1, chunk // R), max(1, int(traced))))
        block = max(block, 3 * hits * C * matrix + min(max(1, chunk // R), int(traced)) * C * matrix)
    return int(traced) * units * matrix + pattern + threads * block


def check_glossy_memory(vertices: int, traced: int, options: BakeOptions, threads: int = 1) -> None:
    """ParameterError naming ``order`` (``rays`` when the ray pattern alone is too big) when a glossy bake's
    estimated peak (:func:`glossy_bake_bytes`) is over the limit ``bake_bytes`` or what the address-space
    limit leaves (docs/limits.md); the message gives the matrix size.

    Examples
    --------
    >>> from prtkit.transfer.glossy import check_glossy_memory
    >>> from prtkit.transfer.options import BakeOptions
    >>> check_glossy_memory(1000, 1000, BakeOptions(order=10, rays=64))
    >>> check_glossy_memory(200_000, 200_000, BakeOptions(order=10, channels=3, mode="interreflected"))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: order: a glossy bake of order 10 (100 x 100 = 10,000 floats, 40 KB a vertex ...
    """
    n, C, R = int(options.order), int(options.channels), int(options.rays)
    n2 = n * n
    what = (
        f"a glossy bake of order {n} ({n2} x {n2} = {n2 * n2:,} floats, {4 * n2 * n2 / 1000:.3g} KB a vertex a "
        f"channel) of {vertices:,} vertices x {C} channel{'s' if C > 1 else ''}, {options.mode}, {R:,} rays"
    )
    problem = memory_problem(glossy_bake_bytes(vertices, traced, options, threads), what)
    if problem is None:
        return
    tri = n2 * (n2 + 1) // 2
    if memory_problem((2 + threads) * R * tri * 8, what) is not None:
        raise ParameterError("rays", f"{problem}; its ray pattern alone is too big: use fewer rays")
    raise ParameterError("order", f"{problem}; use a lower order, fewer vertices or a wavelet bake (docs/glossy.md)")


# --------------------------------------------------------------------------- baking


def check_glossy_order(order) -> int:
    """``order`` as an int; ParameterError naming ``order`` outside :data:`GLOSSY_ORDER`'s range.

    Examples
    --------
    >>> from prtkit.transfer.glossy import check_glossy_order
    >>> check_glossy_order(3)
    3
    >>> check_glossy_order(True)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: order: a glossy bake needs ... got True
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in GLOSSY_ORDERS:
        raise ParameterError(
            "order",
            f"a glossy bake needs {GLOSSY_ORDER.lo}..{GLOSSY_ORDER.hi} (transfer matrices of order**4 floats), "
            f"got {order!r}",
        )
    return int(order)


def bake_glossy(
    mesh: Mesh, material: GlossyMaterial, options: BakeOptions | None = None, *, blockers: Sequence[Mesh] = ()
) -> TransferResult:
    """Bake glossy transfer matrices for every vertex of ``mesh``.

    Returns a :class:`~prtkit.transfer.TransferResult` with transfer
    (V, C, order**2, order**2) float32 in the global frame (C = options.channels;
    the matrices are colourless except for the interreflected bounces, which
    use the material's colours, their luminance for C = 1).  ``blockers``
    occlude and, in interreflected mode, reflect diffusely with their own
    albedo (vertex/material colour, else 1) and no gloss.

    Examples
    --------
    An unoccluded triangle's shadowed matrix is the hemisphere integral of y_i y_j about its normal.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.glossy import bake_glossy, hemisphere_matrix
    >>> from prtkit.transfer.material import GlossyMaterial
    >>> from prtkit.transfer.options import BakeOptions
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> r = bake_glossy(tri, GlossyMaterial(), BakeOptions(order=3, rays=256))
    >>> r.transfer.shape, bool(np.allclose(r.transfer[0, 0], hemisphere_matrix([[0, 1, 0]], 3)[0], atol=0.05))
    ((3, 1, 9, 9), True)
    """
    opt = (options or BakeOptions(order=GLOSSY_ORDER.default)).check()
    check_glossy_order(opt.order)
    if opt.mode not in GLOSSY_MODES:
        raise ValueError(f"mode: a glossy bake takes one of {', '.join(GLOSSY_MODES)}, got {opt.mode!r}")
    if not isinstance(material, GlossyMaterial):
        raise ValueError(f"material: expected a GlossyMaterial, got {type(material).__name__}")
    with threadpool_limits(1, user_api="blas"):
        return _bake_glossy(mesh, material, opt, list(blockers))


def _bake_glossy(mesh, material, opt, blockers) -> TransferResult:
    order, n2, C = opt.order, opt.order**2, opt.channels
    threads = opt.threads or default_threads()
    V = mesh.n_vertices
    bouncing = opt.mode == "interreflected" and opt.bounces > 0
    traced = V + sum(b.n_vertices for b in blockers) if bouncing else V
    check_glossy_memory(V, traced, opt, threads)
    stats = {"vertices": V, "faces": mesh.n_faces, "threads": threads}
    sets: dict[str, np.ndarray] = {}
    eye = np.broadcast_to(np.eye(n2, dtype=np.float32), (V, C, n2, n2))
    sets["unshadowed"] = eye
    if opt.mode == "unshadowed":
        return TransferResult(eye, sets, opt, stats)

    all_meshes = [mesh] + blockers
    positions, faces, _ = combine(all_meshes)
    normals = np.vstack([m.normals for m in all_meshes])
    scene = make_ray_scene(positions, faces, opt.device)
    n_trace = positions.shape[0] if bouncing else V
    eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
    alpha, beta, gamma = vertex_frames(normals[:n_trace], opt.seed)
    frames = sh.euler_yxy_matrix(alpha, beta, gamma)
    pattern = uniform_hemisphere_pattern(opt.rays, opt.seed)
    y_local = sh.eval_basis(pattern, order)
    prods, iu = _sym_products(y_local)  # float64: ray_sums makes each vertex's sum exact, in any order
    weight = 2.0 * math.pi / opt.rays
    tracer = Tracer(scene, positions[:n_trace], normals[:n_trace], frames, pattern, eps, opt.max_distance)
    stats.update(rays_per_vertex=opt.rays, ray_epsilon=eps, traced_vertices=n_trace)

    def shadow_block(lo, hi):
        vis = tracer.visibility(lo, hi)
        local = _unpack_sym(ray_sums(vis, prods) * weight, iu, n2)
        q = sh.rotation_matrix(frames[lo:hi], order)
        return (q @ local @ np.swapaxes(q, 1, 2)).astype(np.float32)

    blocks = vertex_blocks(n_trace, 1, _direct_vertices(order, opt.rays))
    with progress(n_trace * opt.rays, "shadow rays", unit="ray", quiet=opt.quiet) as bar:
        direct = np.concatenate(run_blocks(shadow_block, blocks, threads, bar, opt.rays))  # (n_trace, n2, n2)
    direct = np.ascontiguousarray(np.broadcast_to(direct[:, None], (n_trace, C, n2, n2)))
    sets["shadowed"] = direct[:V]
    if not bouncing:
        if opt.mode == "interreflected":
            sets["interreflected"] = sets["shadowed"]
        return TransferResult(sets[opt.mode], sets, opt, stats)

    # Per-vertex materials of everything traced: the mesh's own, blockers diffuse-only.
    mat = material if C == 3 else material.grey()
    dif_rows = [np.tile(np.asarray(mat.diffuse)[:C], (V, 1))]
    spec_rows = [np.tile(np.asarray(mat.specular)[:C], (V, 1))]
    for b in blockers:
        dif_rows.append(vertex_albedo(b, C, None))
        spec_rows.append(np.zeros((b.n_vertices, C)))
    dif, spec = np.vstack(dif_rows), np.vstack(spec_rows)
    l_of_k = sh.bands(order)
    fd = GlossyMaterial.diffuse_factors(order)[l_of_k]
    fs = mat.lobe_factors(order)[l_of_k]
    total = direct.astype(np.float32).copy()
    prev = direct
    chunk = _bounce_hits(order, C)
    bblocks = vertex_blocks(n_trace, opt.rays, chunk)

    def gather(acc, lo, first, prev, owner, prim, u, v, d):
        """Add the hits' outer products y(w) [b^T M^{b-1}(h)] into acc, per owner vertex."""
        f = faces[prim]
        w = np.stack([1 - u - v, u, v], 1).astype(np.float64)  # (h, 3)
        nh = np.einsum("hk,hkx->hx", w, normals[f])
        nh /= np.maximum(np.linalg.norm(nh, axis=1, keepdims=True), 1e-30)
        view = -d  # toward the gathering vertex
        refl = 2.0 * np.einsum("hx,hx->h", nh, view)[:, None] * nh - view
        refl /= np.maximum(np.linalg.norm(refl, axis=1, keepdims=True), 1e-30)
        yn, yr = sh.eval_basis(nh, order), sh.eval_basis(refl, order)
        dh = np.einsum("hk,hkc->hc", w, dif[f])
        sph = np.einsum("hk,hkc->hc", w, spec[f])
        row = dh[:, :, None] * (fd * yn)[:, None, :] + sph[:, :, None] * (fs * yr)[:, None, :]  # (h, C, n2)
        row = row.astype(np.float32)
        out = np.zeros((len(owner), C, n2), np.float32)
        for k in range(3):
            out += w[:, k, None, None].astype(np.float32) * np.matmul(row[:, :, None, :], prev[f[:, k]])[:, :, 0, :]
        yd = sh.eval_basis(d, order).astype(np.float32)  # global y_i(w) of the gathering direction
        outer = yd[:, None, :, None] * out[:, :, None, :]  # (h, C, n2, n2)
        starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        sums = np.add.reduceat(outer, starts, axis=0)
        if first:  # one chunk (every bake up to order 6): the sums as they were, not 0 + sums
            acc[owner[starts] - lo] = sums
        else:  # a vertex may straddle chunks: add, in the fixed order of its hits
            acc[owner[starts] - lo] += sums

    for b in range(1, opt.bounces + 1):

        def bounce_block(lo, hi, prev=prev):
            _, (owner, _r, prim, u, v, d) = tracer.front_hits(lo, hi)
            acc = np.zeros((hi - lo, C, n2, n2), np.float32)
            for s in range(0, len(owner), chunk):
                e = s + chunk
                gather(acc, lo, s == 0, prev, owner[s:e], prim[s:e], u[s:e], v[s:e], d[s:e])
            return acc * np.float32(weight)

        with progress(n_trace * opt.rays, f"bounce {b}", unit="ray", quiet=opt.quiet) as bar:
            prev = np.concatenate(run_blocks(bounce_block, bblocks, threads, bar, opt.rays))
        total += prev
    sets["interreflected"] = total[:V]
    stats["bounces"] = opt.bounces
    return TransferResult(sets["interreflected"], sets, opt, stats)


__all__ = [
    "GLOSSY_MODES",
    "GLOSSY_ORDER",
    "GLOSSY_ORDERS",
    "bake_glossy",
    "check_glossy_memory",
    "check_glossy_order",
    "glossy_bake_bytes",
    "hemisphere_matrix",
]
