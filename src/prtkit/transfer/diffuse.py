"""Diffuse PRT transfer vectors (Sloan, Kautz & Snyder 2002, "Precomputed Radiance
Transfer for Real-Time Rendering in Dynamic, Low-Frequency Lighting
Environments", sections 4-5).

For a vertex at x with normal n and albedo rho, the transfer vector T maps the
distant light's SH coefficients L to exit radiance B = T . L:

* unshadowed:     T_k = rho/pi * integral max(n.w, 0) Y_k(w) dw
                      = rho/pi * A_l Y_k(n)           (Funk-Hecke, closed form)
* shadowed:       T_k = rho/pi * integral V(x, w) max(n.w, 0) Y_k(w) dw
* interreflected: T = T^0 + T^1 + ... + T^N with T^0 the shadowed transfer and
                  T^b(x) = rho/pi * integral_{occluded w} T^{b-1}(hit(x, w)) max(n.w, 0) dw
                  (Sloan 2002 section 5: each bounce gathers the previous one).

Estimation: R cosine-distributed directions per vertex (pdf cos/pi), so the
estimators are simply rho/R * sum V Y_k(w) and rho/R * sum T^{b-1}(hit).
The same stratified pattern (a Cranley-Patterson-shifted Hammersley set
mapped by Shirley & Chiu's concentric disk and Malley's method) is used for
every vertex in its local frame, and each vertex's frame gets its own random
rotation about the normal, so banding becomes noise.  Because the pattern is
shared, the local-frame SH sums are one matrix product (V x R) @ (R x n^2),
made exact (:func:`.exact_sums.ray_sums`: a fixed-point basis, float64 sums that never
round) so that no summation order, which BLAS picks by the block's shape and the CPU,
can change the bytes; the rotation to the global frame is :func:`prtkit.sh.rotate_euler_yxy`.

Hits on the back of a triangle (inside a closed object, or the unlit side of
an open sheet) occlude but carry no light.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from .. import sh
from ..geometry.mesh import Mesh, combine
from ..geometry.raycast import default_threads, ray_epsilon
from ..geometry.warp_raycast import make_ray_scene
from ..progress import progress
from .exact_sums import exact_terms, ray_sums
from .options import BakeOptions, TransferResult
from .sampling import hemisphere_pattern, vertex_frames
from .tracing import SHADOW_BLOCK_RAYS, Tracer, run_blocks, vertex_albedo, vertex_blocks

#: Memory allowed for caching shadow-ray hits between bounces; beyond it rays are traced again.
HIT_CACHE_BYTES = 2 << 30


def unshadowed_transfer(normals: np.ndarray, order: int) -> np.ndarray:
    """(V, order**2): (1/pi) * integral max(n.w,0) Y_k(w) dw = A_l Y_k(n) / pi, in closed form.

    Examples
    --------
    A normal along +Y: T = A_l Y_k(+Y) / pi, so T_0 = Y_00 = 0.282095 and the band-1 y term is
    (2 pi / 3) 0.488603 / pi = 0.325735.

    >>> import numpy as np
    >>> from prtkit.transfer.diffuse import unshadowed_transfer
    >>> np.round(unshadowed_transfer(np.array([[0.0, 1.0, 0.0]]), 2), 6).tolist()
    [[0.282095, 0.0, 0.325735, 0.0]]
    """
    zonal = sh.zonal_from_factors(sh.clamped_cosine(order))
    return sh.rotate_zonal(zonal, normals) / math.pi


def _bounce_passes(tracer, blocks, hit_cache, faces, direct, rho, bounces, threads, quiet):
    """Sum direct + all bounces (float64).  Each bounce gathers the previous one at every
    front hit (barycentric interpolation on the hit triangle) times albedo / R."""
    n_trace, C, n2 = direct.shape
    rays = tracer.R
    block_index = {lo: i for i, (lo, _) in enumerate(blocks)}
    total = direct.astype(np.float64)
    prev = direct.astype(np.float32)
    for b in range(1, bounces + 1):
        flat_prev = prev.reshape(n_trace, C * n2)

        def bounce_block(lo, hi, flat_prev=flat_prev):
            hits = hit_cache[block_index[lo]] if hit_cache is not None else None
            if hits is None:
                hits = tracer.hits(lo, hi)[1]  # same rays again: deterministic
            owner, prim, u, v = hits
            acc = np.zeros((hi - lo, C * n2))
            if len(owner):
                f = faces[prim]
                val = (
                    (1 - u - v)[:, None] * flat_prev[f[:, 0]]
                    + u[:, None] * flat_prev[f[:, 1]]
                    + v[:, None] * flat_prev[f[:, 2]]
                )
                # Hits are grouped by owner vertex, so a segmented sum replaces a slow np.add.at.
                starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
                acc[owner[starts] - lo] = np.add.reduceat(val.astype(np.float64), starts, axis=0)
            return acc

        with progress(n_trace * rays, f"bounce {b}", unit="ray", quiet=quiet) as bar:
            parts = run_blocks(bounce_block, blocks, threads, bar, rays)
        gathered = np.vstack(parts).reshape(n_trace, C, n2) / rays
        prev = (rho[:, :, None] * gathered).astype(np.float32)
        total += prev
    return total


def interreflect(
    mesh: Mesh,
    direct,
    bounces: int,
    *,
    rays: int = 256,
    seed: int = 0,
    threads: int | None = None,
    albedo=None,
    max_distance: float | None = None,
    quiet: bool = True,
    device: str = "cpu",
) -> np.ndarray:
    """Add ``bounces`` diffuse interreflection bounces to a given direct transfer.

    direct : (V, C, n^2) transfer of ``mesh``'s vertices (any source: a shadowed
    bake, a subsurface pass, an emission-like test input).  Returns direct +
    bounce 1 + ... + bounce N, (V, C, n^2) float64.  Lets other transfer
    passes reuse the interreflection gather (Sloan 2002 section 5).

    Examples
    --------
    A lone triangle sees nothing of itself: the bounces add nothing.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.diffuse import interreflect
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> direct = np.ones((3, 1, 4))
    >>> bool(np.array_equal(interreflect(tri, direct, 2, rays=16), direct))
    True
    >>> interreflect(tri, np.ones((3, 1, 5)), 1)
    Traceback (most recent call last):
    ...
    ValueError: direct: expected shape (3, 1|3, order**2), got (3, 1, 5)
    """
    d = np.asarray(direct, dtype=np.float32)
    try:
        order = sh.order_of(d.shape[2]) if d.ndim == 3 and d.shape[0] == mesh.n_vertices and d.shape[1] in (1, 3) else 0
    except ValueError:
        order = 0
    if not order:
        raise ValueError(f"direct: expected shape ({mesh.n_vertices}, 1|3, order**2), got {d.shape}")
    opt = BakeOptions(
        mode="interreflected",
        order=order,
        rays=rays,
        bounces=bounces,
        channels=d.shape[1],
        seed=seed,
        threads=threads,
        max_distance=max_distance,
        device=device,
    ).check()
    rho = vertex_albedo(mesh, d.shape[1], albedo)
    scene = make_ray_scene(mesh.positions, mesh.faces, opt.device)
    alpha, beta, gamma = vertex_frames(mesh.normals, seed)
    tracer = Tracer(
        scene,
        mesh.positions,
        mesh.normals,
        sh.euler_yxy_matrix(alpha, beta, gamma),
        hemisphere_pattern(rays, seed),
        ray_epsilon(mesh.bounds_diagonal()),
        max_distance,
    )
    blocks = vertex_blocks(mesh.n_vertices, rays)
    with threadpool_limits(1, user_api="blas"):
        return _bounce_passes(
            tracer, blocks, None, mesh.faces, d, rho, opt.bounces, threads or default_threads(), quiet
        )


RayWeight = Callable[[np.ndarray], np.ndarray]


def bake_diffuse(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    ray_weight: RayWeight | None = None,
) -> TransferResult:
    """Bake diffuse transfer for every vertex of ``mesh``.

    blockers : meshes that cast shadows and reflect light (their own transfer
    is computed internally for interreflection) but get no output.
    albedo : optional override, 1 or 3 values in [0, 1] (linear); otherwise
    the mesh's vertex/material colours, otherwise 1.
    ray_weight : optional angular weight of the shadowed pass (``mode`` "shadowed"
    only): called once with the cosines n.w (R,) of the shared ray pattern, it
    returns weights (R,) or (R, K); each ray's visibility is multiplied by its
    weight, so the transfer estimates rho/pi * integral V w(n.w) max(n.w, 0) Y_k dw
    (a Fresnel transmittance at entry, a single-scattering albedo).  With (R, K)
    the transfer has K channels (C must be 1).  None (default): unchanged.
    Returns a :class:`TransferResult` with transfer (V, C, order**2) float32.

    Examples
    --------
    An unoccluded vertex: the DC term of the estimate is exactly Y_00 for albedo 1 (every
    cosine-distributed ray counts Y_00), as in the closed form; albedo scales it.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.diffuse import bake_diffuse
    >>> from prtkit.transfer.options import BakeOptions
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> r = bake_diffuse(tri, BakeOptions(order=2, rays=16))
    >>> r.transfer.shape, r.transfer.dtype, np.round(r.transfer[:, 0, 0].astype(float), 6).tolist()
    ((3, 1, 4), dtype('float32'), [0.282095, 0.282095, 0.282095])
    >>> half = bake_diffuse(tri, BakeOptions(order=2, rays=16), albedo=0.5)
    >>> bool(np.allclose(half.transfer, 0.5 * r.transfer))
    True
    """
    # The small per-block BLAS products must not start OpenBLAS's own threads: they spin
    # while idle and take the cores the Embree threads need (measured: 1.6x slower bakes).
    with threadpool_limits(1, user_api="blas"):
        return _bake_diffuse(mesh, options, blockers=blockers, albedo=albedo, ray_weight=ray_weight)


def _pattern_weights(ray_weight: RayWeight, cosines: np.ndarray, channels: int) -> np.ndarray:
    """The weights (R, K) of a ``ray_weight`` for the pattern's cosines (R,), checked."""
    w = np.asarray(ray_weight(cosines.copy()), dtype=float)
    w = w[:, None] if w.ndim == 1 else w
    if w.ndim != 2 or w.shape[0] != len(cosines) or not np.all(np.isfinite(w)):
        raise ValueError(f"ray_weight: expected finite weights of shape ({len(cosines)},) or ({len(cosines)}, K)")
    if w.shape[1] > 1 and channels != 1:
        raise ValueError("ray_weight: K weights per ray need channels=1")
    return w


def _bake_diffuse(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    ray_weight: RayWeight | None = None,
) -> TransferResult:
    opt = (options or BakeOptions()).check()
    if ray_weight is not None and opt.mode != "shadowed":
        raise ValueError(f"ray_weight: weights the shadowed pass only (mode 'shadowed'), got mode {opt.mode!r}")
    order, C = opt.order, opt.channels
    threads = opt.threads or default_threads()
    rho = vertex_albedo(mesh, C, albedo)
    sets: dict[str, np.ndarray] = {}
    stats: dict = {
        "vertices": mesh.n_vertices,
        "faces": mesh.n_faces,
        "degenerate_faces": mesh.stats.get("degenerate_faces", 0),
        "threads": threads,
    }

    t_un = unshadowed_transfer(mesh.normals, order)  # (V, n2)
    sets["unshadowed"] = (rho[:, :, None] * t_un[:, None, :]).astype(np.float32)
    if opt.mode == "unshadowed":
        return TransferResult(sets["unshadowed"], sets, opt, stats)

    # Scene: the mesh plus blockers.  Interreflection needs transfer on blocker vertices too.
    all_meshes = [mesh] + list(blockers)
    positions, faces, offsets = combine(all_meshes)
    scene = make_ray_scene(positions, faces, opt.device)
    normals = np.vstack([m.normals for m in all_meshes])
    n_main = mesh.n_vertices
    bouncing = opt.mode == "interreflected" and opt.bounces > 0
    n_trace = positions.shape[0] if bouncing else n_main
    if bouncing:
        rho_all = np.vstack([rho] + [vertex_albedo(b, C, albedo) for b in blockers])
    else:
        rho_all = rho
    diag = float(np.linalg.norm(positions.max(0) - positions.min(0)))
    eps = ray_epsilon(diag)
    alpha, beta, gamma = vertex_frames(normals[:n_trace], opt.seed)
    frames = sh.euler_yxy_matrix(alpha, beta, gamma)
    pattern = hemisphere_pattern(opt.rays, opt.seed)
    y_local = sh.eval_basis(pattern, order)  # (R, n2)
    if ray_weight is not None:
        w = _pattern_weights(ray_weight, pattern[:, 1], C)  # (R, K): the weighted basis, K blocks of n2
        y_local = (w[:, :, None] * y_local[:, None, :]).reshape(len(pattern), -1)
    tracer = Tracer(scene, positions[:n_trace], normals[:n_trace], frames, pattern, eps, opt.max_distance)
    blocks = vertex_blocks(n_trace, opt.rays, SHADOW_BLOCK_RAYS)
    stats.update(rays_per_vertex=opt.rays, ray_epsilon=eps, traced_vertices=n_trace)

    cache_ok = bouncing and n_trace * opt.rays * 16 <= HIT_CACHE_BYTES
    y_grid = exact_terms(y_local, len(y_local))  # ray_sums' rounding, once for every block

    def shadow_block(lo, hi):
        if bouncing:
            vis, hits = tracer.hits(lo, hi)
        else:
            vis, hits = tracer.visibility(lo, hi), None
        # Exact sums (not a float32 product, whose rounding follows the block's shape): DiffuseBlocks' bytes.
        return ray_sums(vis, y_grid, on_grid=True), (hits if cache_ok else None)

    with progress(n_trace * opt.rays, "shadow rays", unit="ray", quiet=opt.quiet) as bar:
        out = run_blocks(shadow_block, blocks, threads, bar, opt.rays)
    s_local = np.vstack([o[0] for o in out])
    hit_cache = [o[1] for o in out] if cache_ok else None
    if ray_weight is None:
        t_sh = sh.rotate_euler_yxy(s_local, alpha, beta, gamma) / opt.rays  # (n_trace, n2)
        t_sh_all = (rho_all[:, :, None] * t_sh[:, None, :]).astype(np.float32)
    else:  # K weighted sums per vertex: (n_trace, K, n2)
        n2 = order * order
        s_k = s_local.reshape(n_trace, -1, n2).transpose(0, 2, 1)
        t_k = sh.rotate_euler_yxy(s_k, alpha, beta, gamma).transpose(0, 2, 1) / opt.rays
        t_sh_all = (rho_all[:, :, None] * t_k).astype(np.float32)
    sets["shadowed"] = t_sh_all[:n_main]
    if opt.mode == "shadowed" or not bouncing:
        if opt.mode == "interreflected":
            sets["interreflected"] = sets["shadowed"]
        return TransferResult(sets[opt.mode], sets, opt, stats)

    total = _bounce_passes(tracer, blocks, hit_cache, faces, t_sh_all, rho_all, opt.bounces, threads, opt.quiet)
    sets["interreflected"] = total[:n_main].astype(np.float32)
    stats["hit_cache"] = bool(cache_ok)
    return TransferResult(sets["interreflected"], sets, opt, stats)
