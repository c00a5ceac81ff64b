"""Diffuse PRT transfer per texel of a UV atlas (texture-space bakes, lightmap style).

The estimator is the vertex baker's (:mod:`prtkit.transfer.diffuse`; Sloan,
Kautz & Snyder 2002, sections 4-5): R cosine-distributed rays per sample in a
seeded random frame about the normal, T_k = rho/R sum V Y_k(w) for the
shadowed transfer and T^b = rho/R sum T^{b-1}(hit) per bounce.  The samples
are texel centres (:func:`prtkit.geometry.texels.rasterize_texels`) instead
of vertices; a bounce reads the previous bounce's transfer bilinearly at the
hit's UV from the texture (one gutter ring dilated, so the four taps are
always filled).  Blockers have no atlas: they are sampled at their vertices
as in the vertex baker and gathered barycentrically.

Rules against light leaks (docs/texture-space.md):

1. the sample point lies on its own triangle (clamped barycentrics), never
   on the extrapolated plane beyond a shared edge;
2. the ray origin is moved off the flat triangle onto the smooth surface its
   shading normals describe (Hanika 2021, "Hacking the shadow terminator",
   Ray Tracing Gems II ch. 4), then ``eps`` along the shading normal, then
   ``eps`` towards the triangle's centroid, so an origin on an edge where a
   wall meets the floor is not on the wall's plane;
3. a texel whose rays hit back faces more often than ``backface_tolerance``
   (a fraction of its rays) is *buried*: its sample lies inside closed
   geometry or behind a wall (an object pressed into a wall, a floor under a
   box).  Its value is replaced by the mean of the unburied texels within
   ``refill_rings`` rings, so bilinear filtering cannot carry light from
   behind the wall into the visible texels; buried texels with no unburied
   neighbour keep their own (mostly occluded) value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from .. import sh
from ..errors import ParameterError
from ..geometry.mesh import Mesh, combine
from ..geometry.raycast import default_threads, ray_epsilon
from ..geometry.texels import Texels, bilinear, dilate
from ..geometry.warp_raycast import make_ray_scene
from ..limits import check_limit, memory_problem
from ..progress import progress
from .diffuse import HIT_CACHE_BYTES, unshadowed_transfer
from .exact_sums import exact_terms, ray_sums
from .options import BakeOptions, TransferResult
from .sampling import hemisphere_pattern, vertex_frames
from .tracing import SHADOW_BLOCK_RAYS, Tracer, run_blocks, vertex_albedo, vertex_blocks

#: Fraction of a texel's rays that may hit back faces before it counts as buried (Unity's "backface tolerance").
BACKFACE_TOLERANCE = 0.1
#: Rings of unburied neighbours a buried texel takes its value from.
REFILL_RINGS = 2


#: Working memory of a texel bake (:func:`texture_bake_bytes`), measured on xatlas atlases of 1024 and 2048
#: texels (peak resident memory, orders 2 and 4, 1 and 3 channels): per texel, its geometry, ray origins,
#: frames and the rasterizer's candidates, then per SH coefficient and per value (channels x coefficients);
#: per pixel of the texture, the W x H images of the values (refills, bounces, the .glb's textures).
TEXEL_BYTES, TEXEL_COEFF_BYTES, TEXEL_VALUE_BYTES, PIXEL_VALUE_BYTES = 560, 8, 12, 12
#: More per value with bounces: the running total in float64 and the gathered bounce (per texel), the
#: bounce texture (per pixel).
BOUNCE_TEXEL_VALUE_BYTES, BOUNCE_PIXEL_VALUE_BYTES = 8, 4
#: The fraction of a texture's texels an atlas is taken to cover before it is made (xatlas: 20 to 65 %).
ATLAS_FILL = 0.5


def texture_bake_bytes(width: int, height: int, texels: int, options: BakeOptions) -> int:
    """Estimated peak bytes of baking ``texels`` texels of a ``width`` x ``height`` texture with ``options``
    (order, channels, mode); see :data:`TEXEL_BYTES`.

    Examples
    --------
    Memory grows with the texels and, per pixel, with the texture.

    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.texels import texture_bake_bytes
    >>> opt = BakeOptions(order=2, channels=1, mode="shadowed")
    >>> a, b = texture_bake_bytes(4, 4, 10, opt), texture_bake_bytes(4, 4, 20, opt)
    >>> a > 0, b - a == texture_bake_bytes(4, 4, 20, opt) - texture_bake_bytes(4, 4, 10, opt), b > a
    (True, True, True)
    """
    n2 = options.order**2
    values = options.channels * n2
    bounce = options.mode == "interreflected" and options.bounces > 0
    per_texel = TEXEL_BYTES + TEXEL_COEFF_BYTES * n2 + (TEXEL_VALUE_BYTES + bounce * BOUNCE_TEXEL_VALUE_BYTES) * values
    per_pixel = (PIXEL_VALUE_BYTES + bounce * BOUNCE_PIXEL_VALUE_BYTES) * values
    return int(texels) * per_texel + int(width) * int(height) * per_pixel


def check_texture_bake_memory(width: int, height: int, texels: int | None, options: BakeOptions) -> None:
    """ParameterError naming ``texture_size`` when a texture bake's working memory (:func:`texture_bake_bytes`;
    ``texels`` None: :data:`ATLAS_FILL` of the texture, before the atlas is made) is over the limit
    ``bake_bytes`` or what the address-space limit leaves (docs/limits.md).

    Examples
    --------
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.texels import check_texture_bake_memory
    >>> check_texture_bake_memory(64, 64, None, BakeOptions(order=2))
    >>> check_texture_bake_memory(1 << 20, 1 << 20, None, BakeOptions(order=4))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: texture_size: ...or bake a smaller texture
    """
    n = int(width * height * ATLAS_FILL) if texels is None else int(texels)
    opt = options
    what = (
        f"a {width} x {height} texture bake ({opt.mode}, order {opt.order}, {opt.channels} channel"
        f"{'s' if opt.channels > 1 else ''}, {n:,} texels{' expected' if texels is None else ''})"
    )
    problem = memory_problem(texture_bake_bytes(width, height, n, opt), what)
    if problem is not None:
        raise ParameterError("texture_size", f"{problem}, or bake a smaller texture")


@dataclass
class TexelTransferResult(TransferResult):
    """A :class:`TransferResult` over texels: transfer (N, C, order**2) float32; ``buried`` (N,) bool.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.texels import TexelTransferResult
    >>> r = TexelTransferResult(np.zeros((2, 1, 4), np.float32), {}, BakeOptions(), buried=np.array([False, True]))
    >>> r.transfer.shape, int(r.buried.sum())
    ((2, 1, 4), 1)
    """

    buried: np.ndarray | None = None


def texel_albedo(mesh: Mesh, texels: Texels, channels: int, override=None) -> np.ndarray:
    """(N, channels) albedo at the texels: the vertex albedo interpolated with the texels' barycentrics.

    Examples
    --------
    Vertex colours are interpolated with the barycentrics: the texels' mean lies between the vertices'.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> from prtkit.transfer.texels import texel_albedo
    >>> P, F, N = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1))
    >>> uv = np.array([[0.0, 1], [1, 1], [0, 0]])
    >>> tri = Mesh(P, F, N, albedo=np.array([[0.0, 0, 0], [1, 1, 1], [1, 1, 1]]), uvs=uv)
    >>> a = texel_albedo(tri, rasterize_texels(P, N, F, uv, (4, 4)), 3)
    >>> a.shape[1], bool(np.all((a >= 0) & (a <= 1))), bool(np.allclose(a[:, 0], a[:, 2]))
    (3, True, True)
    >>> bool(np.allclose(texel_albedo(tri, rasterize_texels(P, N, F, uv, (4, 4)), 1, override=0.5), 0.5))
    True
    """
    rho_v = vertex_albedo(mesh, channels, override)
    return np.einsum("nk,nkc->nc", texels.bary, rho_v[mesh.faces[texels.face]])


def texel_origins(mesh: Mesh, texels: Texels, eps: float) -> np.ndarray:
    """Ray origins (N, 3) before the offset along the normal: rules 1-2 of the module docstring.

    Hanika's offset: p' = p - sum_i b_i min(0, (p - v_i) . n_i) n_i moves p
    onto the tangent planes of its vertices' shading normals (only outwards;
    p' = p at a vertex and on flat parts).

    Examples
    --------
    On a flat triangle the shading normals are the face's: the origins stay in its plane.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> from prtkit.transfer.texels import texel_origins
    >>> P, F, N = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1))
    >>> uv = np.array([[0.0, 1], [1, 1], [0, 0]])
    >>> tx = rasterize_texels(P, N, F, uv, (4, 4))
    >>> o = texel_origins(Mesh(P, F, N, uvs=uv), tx, 1e-3)
    >>> o.shape == tx.positions.shape, bool(np.allclose(o[:, 1], 0))
    (True, True)
    """
    f = mesh.faces[texels.face]
    v = mesh.positions[f]  # (N, 3, 3)
    n = mesh.normals[f]
    p = texels.positions
    dots = np.minimum(0.0, np.einsum("nkj,nkj->nk", p[:, None, :] - v, n))
    # sum_k (b_k dots_k) n_k, the terms added in k order and the sum's -0 made +0, then the centroid
    # ((v0 + v1) + v2) / 3: the bits of the einsum and mean these stand for, in half the time.
    w = texels.bary * dots
    lift = w[:, 0, None] * n[:, 0]
    lift += w[:, 1, None] * n[:, 1]
    lift += w[:, 2, None] * n[:, 2]
    lift += 0.0
    p = p - lift
    to_centre = (v[:, 0] + v[:, 1]) + v[:, 2]
    to_centre /= 3
    to_centre -= texels.positions
    length = np.linalg.norm(to_centre, axis=1)
    ok = length > 0
    if ok.all():  # no boolean gathers for the usual case
        p += eps * to_centre / length[:, None]
    else:
        p[ok] += eps * to_centre[ok] / length[ok, None]
    return p


def refill_buried(texels: Texels, values: np.ndarray, buried: np.ndarray, rings: int = REFILL_RINGS) -> np.ndarray:
    """``values`` (N, ...) with each buried texel's replaced by the mean of unburied ones within ``rings`` rings.

    Examples
    --------
    A buried texel takes the mean of its unburied neighbours; nothing buried leaves the values as they are.

    >>> import numpy as np
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> from prtkit.transfer.texels import refill_buried
    >>> P, F, N = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1))
    >>> tx = rasterize_texels(P, N, F, np.array([[0.0, 1], [1, 1], [0, 0]]), (4, 4))
    >>> values = np.full((tx.n, 1), 2.0)
    >>> buried = np.zeros(tx.n, bool)
    >>> buried[0] = True
    >>> values[0] = 99.0
    >>> refill_buried(tx, values, buried)[0].tolist(), refill_buried(tx, values, ~buried | buried & False)[0].tolist()
    ([2.0], [99.0])
    """
    if not np.any(buried):
        return values
    flat = values.reshape(len(values), -1).astype(np.float64)
    good = np.zeros(len(values), bool)
    good[~buried] = True
    img = texels.image(flat)
    mask = texels.image(good, fill=False)
    filled, ok = dilate(img, mask, rings)
    w = texels.size[0]
    r, c = texels.index[:, 1], texels.index[:, 0]
    take = buried & ok[r, c]
    out = flat.copy()
    out[take] = filled.reshape(-1, flat.shape[1])[(r * w + c)[take]]
    return out.reshape(values.shape).astype(values.dtype)


def bake_texels(
    mesh: Mesh,
    texels: Texels,
    options: BakeOptions | None = None,
    *,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    backface_tolerance: float = BACKFACE_TOLERANCE,
) -> TexelTransferResult:
    """Bake diffuse transfer (unshadowed, shadowed or interreflected) for every texel of ``texels``.

    mesh : the atlas mesh (``mesh.uvs`` set; :func:`prtkit.geometry.atlas.make_atlas`);
    texels : its texels (:func:`prtkit.geometry.texels.rasterize_texels`).
    options, blockers, albedo : as :func:`prtkit.transfer.bake_diffuse` (mode
    subsurface is not supported).  Returns transfer (N, C, order**2) float32,
    the sets computed on the way and the buried texels (rule 3).  ParameterError naming ``texture_size``
    when the bake's working memory would be over the limit (:func:`check_texture_bake_memory`).

    Examples
    --------
    Every texel of a lone triangle is unoccluded: its DC term is Y_00 = 0.2821 for albedo 1.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> from prtkit.transfer.options import BakeOptions
    >>> from prtkit.transfer.texels import bake_texels
    >>> P, F, N = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1))
    >>> uv = np.array([[0.0, 1], [1, 1], [0, 0]])
    >>> tx = rasterize_texels(P, N, F, uv, (4, 4))
    >>> r = bake_texels(Mesh(P, F, N, uvs=uv), tx, BakeOptions(order=2, rays=16))
    >>> dc = r.transfer[:, 0, 0]
    >>> r.transfer.shape == (tx.n, 1, 4), bool(np.allclose(dc, 0.282095, atol=1e-4)), bool(r.buried.any())
    (True, True, False)
    >>> bake_texels(Mesh(P, F, N), tx)
    Traceback (most recent call last):
    ...
    ValueError: mesh: a texel bake needs texture coordinates (mesh.uvs)
    """
    if mesh.uvs is None:
        raise ValueError("mesh: a texel bake needs texture coordinates (mesh.uvs)")
    opt = (options or BakeOptions()).check()
    if opt.mode == "subsurface":
        raise ValueError("mode: texel bakes support unshadowed, shadowed and interreflected")
    if not 0.0 <= backface_tolerance <= 1.0:
        raise ValueError(f"backface_tolerance: must be in 0..1, got {backface_tolerance!r}")
    check_texture_bake_memory(*texels.size, texels.n, opt)
    with threadpool_limits(1, user_api="blas"):
        return _bake_texels(mesh, texels, opt, list(blockers), albedo, backface_tolerance)


def _bake_texels(mesh, texels, opt, blockers, albedo, tolerance) -> TexelTransferResult:
    order, C, n2 = opt.order, opt.channels, opt.order**2
    threads = opt.threads or default_threads()
    n_tex = texels.n
    rho = texel_albedo(mesh, texels, C, albedo)
    sets: dict[str, np.ndarray] = {}
    stats: dict = {"texels": n_tex, "texture_size": list(texels.size), "faces": mesh.n_faces, "threads": threads}
    t_un = unshadowed_transfer(texels.normals, order)
    sets["unshadowed"] = (rho[:, :, None] * t_un[:, None, :]).astype(np.float32)
    none = np.zeros(n_tex, bool)
    if opt.mode == "unshadowed":
        return TexelTransferResult(sets["unshadowed"], sets, opt, stats, buried=none)

    positions, faces, _ = combine([mesh] + blockers)
    scene = make_ray_scene(positions, faces, opt.device)
    diag = float(np.linalg.norm(positions.max(0) - positions.min(0)))
    eps = ray_epsilon(diag)
    bouncing = opt.mode == "interreflected" and opt.bounces > 0
    origins = [texel_origins(mesh, texels, eps)]
    normals = [texels.normals]
    rhos = [rho]
    if bouncing:  # blockers reflect light: trace their vertices too
        for b in blockers:
            origins.append(b.positions)
            normals.append(b.normals)
            rhos.append(vertex_albedo(b, C, albedo))
    org, nrm, rho_all = np.vstack(origins), np.vstack(normals), np.vstack(rhos)
    n_trace = len(org)
    alpha, beta, gamma = vertex_frames(nrm, opt.seed)
    pattern = hemisphere_pattern(opt.rays, opt.seed)
    # Exact per-texel sums over rays (exact_sums.ray_sums): the bytes do not depend on the block or the CPU.
    y_local = sh.eval_basis(pattern, order)
    y_grid = exact_terms(y_local, len(y_local))  # ray_sums' rounding, once for every block
    tracer = Tracer(scene, org, nrm, sh.euler_yxy_matrix(alpha, beta, gamma), pattern, eps, opt.max_distance)
    blocks = vertex_blocks(n_trace, opt.rays, SHADOW_BLOCK_RAYS)
    cache_ok = bouncing and n_trace * opt.rays * 16 <= HIT_CACHE_BYTES
    R = opt.rays

    def shadow_block(lo, hi):
        # The block's transfer is finished here, in the worker (rows are independent: the same bytes as one
        # whole-array rotation), so the serial tail after the trace is only the refill.
        if cache_ok:
            vis, idx, prim, u, v, _ = tracer.front_hit_rays(lo, hi)
            back = (~vis).sum(1) - np.bincount(idx // R, minlength=hi - lo)
            hits = ((idx // R).astype(np.int32) + lo, prim.astype(np.int32), u, v)
        else:  # shadows only: count the back hits, gather nothing for bounces
            code = tracer.facing(lo, hi)
            vis = code == 0
            back = np.count_nonzero(code == 2, axis=1)
            hits = None
        s_local = ray_sums(vis, y_grid, on_grid=True)
        t_sh = sh.rotate_euler_yxy(s_local, alpha[lo:hi], beta[lo:hi], gamma[lo:hi]) / R
        return (rho_all[lo:hi, :, None] * t_sh[:, None, :]).astype(np.float32), back, hits

    with progress(n_trace * R, "texel shadow rays", unit="ray", quiet=opt.quiet) as bar:
        out = run_blocks(shadow_block, blocks, threads, bar, R)
    direct = np.concatenate([o[0] for o in out])
    back = np.concatenate([o[1] for o in out])
    hit_cache = [o[2] for o in out] if cache_ok else None
    del out
    buried = back[:n_tex] > tolerance * R
    direct[:n_tex] = refill_buried(texels, direct[:n_tex], buried)
    sets["shadowed"] = direct[:n_tex]
    stats.update(rays_per_texel=R, ray_epsilon=eps, traced=n_trace, buried=int(buried.sum()))
    if not bouncing:
        if opt.mode == "interreflected":
            sets["interreflected"] = sets["shadowed"]
        return TexelTransferResult(sets[opt.mode], sets, opt, stats, buried=buried)

    w, h = texels.size
    check_limit("array_bytes", w * h * C * n2 * 4, f"bounce texture ({w}x{h}, {C * n2} values per texel)")
    uv = mesh.uvs
    f_main, v_main = mesh.n_faces, mesh.n_vertices
    mask = texels.mask()
    block_index = {lo: i for i, (lo, _) in enumerate(blocks)}
    total = direct.astype(np.float64)
    prev = direct
    for b in range(1, opt.bounces + 1):
        flat_prev = prev.reshape(n_trace, C * n2)
        image, _ = dilate(texels.image(flat_prev[:n_tex]), mask, 1)

        def bounce_block(lo, hi, flat_prev=flat_prev, image=image):
            hits = hit_cache[block_index[lo]] if hit_cache is not None else None
            if hits is None:
                _, idx, prim, u, v, _ = tracer.front_hit_rays(lo, hi)  # same rays again: deterministic
                hits = ((idx // R).astype(np.int32) + lo, prim, u, v)
            owner, prim, u, v = hits
            acc = np.zeros((hi - lo, C * n2))
            if len(owner):
                val = np.zeros((len(owner), C * n2))
                on_main = prim < f_main
                f = faces[prim]
                bw = np.stack([1 - u - v, u, v], 1)
                if np.any(on_main):
                    huv = np.einsum("mk,mkj->mj", bw[on_main], uv[f[on_main]])
                    val[on_main] = bilinear(image, huv)
                if not np.all(on_main):  # a blocker: its vertices' rows follow the texels
                    rows = f[~on_main] - v_main + n_tex
                    val[~on_main] = np.einsum("mk,mkj->mj", bw[~on_main], flat_prev[rows])
                starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
                acc[owner[starts] - lo] = np.add.reduceat(val, starts, axis=0)
            return acc

        with progress(n_trace * R, f"texel bounce {b}", unit="ray", quiet=opt.quiet) as bar:
            parts = run_blocks(bounce_block, blocks, threads, bar, R)
        gathered = np.vstack(parts).reshape(n_trace, C, n2) / R
        prev = (rho_all[:, :, None] * gathered).astype(np.float32)
        prev[:n_tex] = refill_buried(texels, prev[:n_tex], buried)
        total += prev
    sets["interreflected"] = total[:n_tex].astype(np.float32)
    stats["hit_cache"] = bool(cache_ok)
    return TexelTransferResult(sets["interreflected"], sets, opt, stats, buried=buried)
