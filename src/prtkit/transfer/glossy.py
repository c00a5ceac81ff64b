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
from ..progress import progress
from .material import GlossyMaterial
from .options import GLOSSY_ORDER, BakeOptions, TransferResult
from .sampling import uniform_hemisphere_pattern, vertex_frames
from .tracing import Tracer, ray_sums, run_blocks, vertex_albedo, vertex_blocks

#: The SH orders a glossy bake accepts.
GLOSSY_ORDERS = tuple(range(GLOSSY_ORDER.lo, GLOSSY_ORDER.hi + 1))
GLOSSY_MODES = ("unshadowed", "shadowed", "interreflected")
#: Rays per block of the direct pass and of a bounce (a bounce keeps an n^2 x n^2 outer product per hit).
BLOCK_RAYS = 1 << 16
BOUNCE_BLOCK_RAYS = 1 << 13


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
    bouncing = opt.mode == "interreflected" and opt.bounces > 0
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

    blocks = vertex_blocks(n_trace, opt.rays, BLOCK_RAYS)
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
    bblocks = vertex_blocks(n_trace, opt.rays, BOUNCE_BLOCK_RAYS)
    for b in range(1, opt.bounces + 1):

        def bounce_block(lo, hi, prev=prev):
            _, (owner, _r, prim, u, v, d) = tracer.front_hits(lo, hi)
            acc = np.zeros((hi - lo, C, n2, n2), np.float32)
            if not len(owner):
                return acc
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
            acc[owner[starts] - lo] = np.add.reduceat(outer, starts, axis=0)
            return acc * np.float32(weight)

        with progress(n_trace * opt.rays, f"bounce {b}", unit="ray", quiet=opt.quiet) as bar:
            prev = np.concatenate(run_blocks(bounce_block, bblocks, threads, bar, opt.rays))
        total += prev
    sets["interreflected"] = total[:V]
    stats["bounces"] = opt.bounces
    return TransferResult(sets["interreflected"], sets, opt, stats)


__all__ = ["GLOSSY_MODES", "GLOSSY_ORDER", "GLOSSY_ORDERS", "bake_glossy", "check_glossy_order", "hemisphere_matrix"]
