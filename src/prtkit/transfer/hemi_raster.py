# mypy: ignore-errors
"""Hemispherical rasterisation of self-shadowing for deforming meshes (Kautz, Lehtinen & Aila 2004).

Per vertex and per frame, the triangles near the vertex are rasterised into a
bit mask of its hemisphere (:mod:`.hemi_grid`): a triangle seen from the
vertex's origin o is the spherical triangle with vertices a, b, c (its corners
minus o), the intersection of the half-spaces w . s (a x b) >= 0,
w . s (b x c) >= 0, w . s (c x a) >= 0 with s = sign(det[a, b, c]); each edge
plane's normal, taken to the vertex's local frame and quantised, picks a row
of the precomputed LUT, and the triangle's mask is the AND of its three rows
(the paper's section 4).  A triangle under about three cells across is tested
exactly on the cells of its box instead, so that a fine mesh does not crack
under the LUT's quantisation.  Occluded cells are the OR over triangles.  The
transfer vector is the sum of the SH-table rows of the unblocked cells, in
cell order, in the local frame; :func:`prtkit.sh.rotate_euler_yxy` carries it
to the world, as in the ray-traced bake.

Only triangles with a corner within ``radius`` of the vertex are rasterised;
farther geometry is dropped, or stood in for by blocker spheres (``proxy``:
each sphere whose surface is farther than ``radius`` blocks the cells inside
its cap) or by a coarse mesh (``proxy_mesh``: its triangles wholly beyond
:data:`FAR_FRACTION` of ``radius``).  Origins are offset along the normal by 1e-4 of the mesh's
bounding-box diagonal, as the ray-traced bake offsets its rays
(:func:`prtkit.geometry.raycast.ray_epsilon`).

Each vertex's mask and sums are computed by one thread in a fixed order, so
the bytes do not depend on the thread count.  numba compiles the kernel on
first use; without numba (or with ``PRTKIT_NUMBA=0``) the same kernel runs
as Python, slowly.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ParameterError
from ..geometry.raycast import ray_epsilon
from ..sh import euler_yxy_matrix, rotate_euler_yxy
from .hemi_distance import point_triangle_d2
from .hemi_grid import DEFAULT_GRID, DEFAULT_LUT, HemiGrid, hemi_grid

#: A proxy triangle shadows a vertex only where its nearest point is beyond this fraction of the radius: a
#: coarse triangle spanning the vertex with its corners beyond R would stand over the fine surface and block
#: half its sky.  Measured on the bent tube (61 x 32, R = 0.1 and 0.15; a clustered proxy of 250 and 1000
#: triangles and a hand-made coarse tube): fractions 0.75 and 1 give the same error within 0.0003, 0.5 up
#: to 0.003 more (the proxy's error near R/2 outweighs the gap it closes).
FAR_FRACTION = 1.0

_KERNEL: dict = {}


def _raster(
    origins, frames, tris, lo, cell, dims, cstarts, order, use_all, far, radius, lut, lut_size, sph_c, sph_r,
    cells, table, want_t, masks, out,
):  # fmt: skip
    n_v = origins.shape[0]
    words = masks.shape[1]
    n_cells = cells.shape[0]
    n_k = table.shape[1]
    r2 = radius * radius
    rf2 = (FAR_FRACTION * radius) ** 2
    side = int(np.sqrt(n_cells) + 0.5)
    cos_small = np.cos(7.5 / side)  # about three cells across
    for v in _PRANGE(n_v):
        loc = np.empty((3, 3))
        em = np.empty((3, 3))
        un = np.empty((3, 3))
        rows = np.empty(3, np.int64)
        o0, o1, o2 = origins[v, 0], origins[v, 1], origins[v, 2]
        f = frames[v]
        n_t = tris.shape[0] if use_all else 0
        if not use_all:  # the 27 grid cells around the origin's hold every triangle that can be within radius
            g = np.empty(3, np.int64)
            for a in range(3):
                g[a] = min(max(int((origins[v, a] - lo[a]) / cell), 0), dims[a] - 1)
            for dx in range(max(g[0] - 1, 0), min(g[0] + 2, dims[0])):
                for dy in range(max(g[1] - 1, 0), min(g[1] + 2, dims[1])):
                    for dz in range(max(g[2] - 1, 0), min(g[2] + 2, dims[2])):
                        key = (dx * dims[1] + dy) * dims[2] + dz
                        n_t += cstarts[key + 1] - cstarts[key]
        todo = np.empty(n_t, np.int64)
        if use_all:
            for j in range(n_t):
                todo[j] = j
        else:
            j = 0
            for dx in range(max(g[0] - 1, 0), min(g[0] + 2, dims[0])):
                for dy in range(max(g[1] - 1, 0), min(g[1] + 2, dims[1])):
                    for dz in range(max(g[2] - 1, 0), min(g[2] + 2, dims[2])):
                        key = (dx * dims[1] + dy) * dims[2] + dz
                        for i in range(cstarts[key], cstarts[key + 1]):
                            todo[j] = order[i]
                            j += 1
        for j in range(n_t):
            t = todo[j]
            near = False
            up = False
            for q in range(3):
                d0 = tris[t, q, 0] - o0
                d1 = tris[t, q, 1] - o1
                d2 = tris[t, q, 2] - o2
                if d0 * d0 + d1 * d1 + d2 * d2 <= r2:
                    near = True
                for a in range(3):  # world -> local: the frame's transpose
                    loc[q, a] = f[0, a] * d0 + f[1, a] * d1 + f[2, a] * d2
                if loc[q, 1] > 0.0:
                    up = True
            if far and up:  # a proxy triangle counts only where all of it is beyond FAR_FRACTION of the radius
                near = rf2 >= _DIST2(
                    o0, o1, o2, tris[t, 0, 0], tris[t, 0, 1], tris[t, 0, 2], tris[t, 1, 0], tris[t, 1, 1],
                    tris[t, 1, 2], tris[t, 2, 0], tris[t, 2, 1], tris[t, 2, 2],
                )  # fmt: skip
            if not up or near == far:  # the main pass takes the near triangles, a proxy pass the far ones
                continue
            det = (
                loc[0, 0] * (loc[1, 1] * loc[2, 2] - loc[1, 2] * loc[2, 1])
                - loc[0, 1] * (loc[1, 0] * loc[2, 2] - loc[1, 2] * loc[2, 0])
                + loc[0, 2] * (loc[1, 0] * loc[2, 1] - loc[1, 1] * loc[2, 0])
            )
            if det == 0.0:
                continue
            s = 1.0 if det > 0.0 else -1.0
            for e in range(3):
                p, q = e, (e + 1) % 3
                em[e, 0] = s * (loc[p, 1] * loc[q, 2] - loc[p, 2] * loc[q, 1])
                em[e, 1] = s * (loc[p, 2] * loc[q, 0] - loc[p, 0] * loc[q, 2])
                em[e, 2] = s * (loc[p, 0] * loc[q, 1] - loc[p, 1] * loc[q, 0])
            small = loc[0, 1] > 0.0 and loc[1, 1] > 0.0 and loc[2, 1] > 0.0
            if small:
                for q in range(3):
                    ln = np.sqrt(loc[q, 0] * loc[q, 0] + loc[q, 1] * loc[q, 1] + loc[q, 2] * loc[q, 2])
                    for a in range(3):
                        un[q, a] = loc[q, a] / ln
                for q in range(3):
                    r = (q + 1) % 3
                    if un[q, 0] * un[r, 0] + un[q, 1] * un[r, 1] + un[q, 2] * un[r, 2] < cos_small:
                        small = False
            if small:
                # A triangle a few cells wide: the LUT's turn of an edge plane (up to 1.9 degrees) would be a
                # good part of it, and a tiling of such triangles would crack.  Test its cells exactly instead:
                # the cells of its corners' square box, one cell around for the arcs' bulge.
                i0, i1, j0, j1 = side, -1, side, -1
                for q in range(3):
                    su, sv = _SQUARE(un[q, 0], un[q, 1], un[q, 2])
                    ci = min(max(int(su * side), 0), side - 1)
                    cj = min(max(int(sv * side), 0), side - 1)
                    i0, i1, j0, j1 = min(i0, ci), max(i1, ci), min(j0, cj), max(j1, cj)
                for ci in range(max(i0 - 1, 0), min(i1 + 2, side)):
                    for cj in range(max(j0 - 1, 0), min(j1 + 2, side)):
                        c = ci * side + cj
                        inside = True
                        for e in range(3):
                            if em[e, 0] * cells[c, 0] + em[e, 1] * cells[c, 1] + em[e, 2] * cells[c, 2] < 0.0:
                                inside = False
                        if inside:
                            masks[v, c >> 6] |= np.uint64(1) << np.uint64(c & 63)
                continue
            for e in range(3):
                m0, m1, m2 = em[e, 0], em[e, 1], em[e, 2]
                n1 = max(abs(m0) + abs(m1) + abs(m2), 1e-300)
                x, y, z = m0 / n1, m1 / n1, m2 / n1
                if z < 0.0:
                    x, y = (1.0 - abs(y)) * (1.0 if x >= 0.0 else -1.0), (1.0 - abs(x)) * (1.0 if y >= 0.0 else -1.0)
                bi = min(int(0.5 * (x + 1.0) * lut_size), lut_size - 1)
                bj = min(int(0.5 * (y + 1.0) * lut_size), lut_size - 1)
                rows[e] = bi * lut_size + bj
            for w in range(words):
                masks[v, w] |= lut[rows[0], w] & lut[rows[1], w] & lut[rows[2], w]
        for k in range(sph_c.shape[0]):
            u0, u1, u2 = sph_c[k, 0] - o0, sph_c[k, 1] - o1, sph_c[k, 2] - o2
            dist = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            if dist - sph_r[k] <= radius:
                continue  # near geometry is the triangles' job
            l0 = (f[0, 0] * u0 + f[1, 0] * u1 + f[2, 0] * u2) / dist
            l1 = (f[0, 1] * u0 + f[1, 1] * u1 + f[2, 1] * u2) / dist
            l2 = (f[0, 2] * u0 + f[1, 2] * u1 + f[2, 2] * u2) / dist
            sin_a = sph_r[k] / dist
            cos_a = np.sqrt(1.0 - sin_a * sin_a)
            if l1 < -sin_a:
                continue
            for c in range(n_cells):
                if cells[c, 0] * l0 + cells[c, 1] * l1 + cells[c, 2] * l2 >= cos_a:
                    masks[v, c >> 6] |= np.uint64(1) << np.uint64(c & 63)
        if want_t:
            for c in range(n_cells):
                if (masks[v, c >> 6] >> np.uint64(c & 63)) & np.uint64(1) == 0:
                    for k in range(n_k):
                        out[v, k] += table[c, k]


def _square_uv(x, y, z):
    """Square coordinates (u, v) in [0, 1] of a unit direction about +Y (y >= 0): the inverse of
    :func:`.hemi_grid.concentric_hemisphere`."""
    s = np.sqrt(1.0 + y)  # the lift's sqrt(2 - r**2), r**2 = 1 - y
    dx, dz = x / s, z / s
    rho = np.sqrt(dx * dx + dz * dz)
    th = np.arctan2(dz, dx)
    quarter = 0.25 * np.pi
    if abs(dx) >= abs(dz):
        if dx >= 0.0:
            a = rho
            phi = th
        else:
            a = -rho
            phi = th - np.pi if th > 0.0 else th + np.pi
        b = a * phi / quarter
    else:
        if dz >= 0.0:
            b = rho
            phi = th
        else:
            b = -rho
            phi = th + np.pi
        a = (0.5 * np.pi - phi) * b / quarter
    return 0.5 * (a + 1.0), 0.5 * (b + 1.0)


_PRANGE = range
_SQUARE = _square_uv
_DIST2 = point_triangle_d2


def _kernel():
    if "k" in _KERNEL:
        return _KERNEL["k"]
    fn = _raster
    if os.environ.get("PRTKIT_NUMBA", "1") != "0":
        try:
            import numba

            globals()["_PRANGE"] = numba.prange
            globals()["_SQUARE"] = numba.njit(cache=True)(_square_uv)
            globals()["_DIST2"] = numba.njit(cache=True)(point_triangle_d2)
            try:
                fn = numba.njit(parallel=True, cache=True)(_raster)
            except Exception:  # no writable cache location: compile in memory
                fn = numba.njit(parallel=True)(_raster)
        except ImportError:
            fn = _raster
    _KERNEL["k"] = fn
    return fn


def local_frames(normals) -> np.ndarray:
    """Frames (V, 3, 3) local -> world, Ry(alpha) Rx(beta) with the local +Y carried to each unit normal.

    Examples
    --------
    >>> f = local_frames(np.array([[1.0, 0.0, 0.0]]))
    >>> np.round(f[0] @ [0.0, 1.0, 0.0], 12).tolist()
    [1.0, 0.0, 0.0]
    """
    a, b = _angles(normals)
    return euler_yxy_matrix(a, b, np.zeros_like(a))


def _angles(normals):
    n = np.asarray(normals, np.float64)
    return np.arctan2(n[:, 0], n[:, 2]), np.arccos(np.clip(n[:, 1], -1.0, 1.0))


def _inputs(positions, normals, faces, radius, proxy):
    p = np.ascontiguousarray(positions, np.float64)
    n = np.asarray(normals, np.float64)
    fc = np.asarray(faces)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ParameterError("positions", f"expected shape (V, 3) with V >= 1, got {p.shape}")
    if n.shape != p.shape:
        raise ParameterError("normals", f"expected shape {p.shape}, got {n.shape}")
    if fc.ndim != 2 or fc.shape[1] != 3 or not np.issubdtype(fc.dtype, np.integer):
        raise ParameterError("faces", f"expected integer shape (F, 3), got {fc.dtype} {fc.shape}")
    if len(fc) and (fc.min() < 0 or fc.max() >= len(p)):
        raise ParameterError("faces", f"a vertex index is outside 0..{len(p) - 1}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n))):
        raise ParameterError("positions", "positions or normals contain NaN or Inf")
    lengths = np.linalg.norm(n, axis=1)
    if np.any(lengths < 1e-12):
        raise ParameterError("normals", "a normal has zero length")
    if radius is not None and not (isinstance(radius, (int, float, np.floating)) and radius > 0):
        raise ParameterError("radius", f"expected a distance > 0 or None, got {radius!r}")
    sph_c, sph_r = np.zeros((0, 3)), np.zeros(0)
    if proxy is not None:
        sph_c = np.ascontiguousarray(proxy[0], np.float64)
        sph_r = np.ascontiguousarray(proxy[1], np.float64)
        if sph_c.ndim != 2 or sph_c.shape[1] != 3 or sph_r.shape != (len(sph_c),) or np.any(~(sph_r > 0)):
            raise ParameterError("proxy", "expected (centres (S, 3), radii (S,) > 0)")
        if radius is None:
            raise ParameterError("proxy", "stands in for geometry beyond radius: give a radius too")
    return p, n / lengths[:, None], fc.astype(np.int64), sph_c, sph_r


def _triangle_grid(tris, radius):
    """A uniform grid of the triangles' centroids, cells at least radius + the largest centroid-corner distance
    wide (at most 128 per axis): (lo (3,), cell, dims (3,), starts (cells + 1,), triangle order)."""
    centre = tris.mean(1)
    reach = float(np.linalg.norm(tris - centre[:, None], axis=2).max())
    lo = centre.min(0)
    extent = float((centre.max(0) - lo).max())
    cell = max(radius + reach, extent / 128.0, 1e-30)
    ijk = np.minimum((centre - lo) / cell, 127).astype(np.int64)
    dims = ijk.max(0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    order = np.argsort(key, kind="stable")
    starts = np.concatenate([[0], np.cumsum(np.bincount(key, minlength=int(np.prod(dims))))])
    return lo, cell, dims, starts.astype(np.int64), order.astype(np.int64)


def _proxy_triangles(proxy_mesh, radius):
    """Corners (P, 3, 3) of the coarse mesh that stands in for the geometry beyond ``radius`` (None: none)."""
    if proxy_mesh is None:
        return None
    if radius is None:
        raise ParameterError("proxy_mesh", "stands in for geometry beyond radius: give a radius too")
    pp = np.asarray(proxy_mesh[0], np.float64)
    pf = np.asarray(proxy_mesh[1])
    if pp.ndim != 2 or pp.shape[1] != 3 or pf.ndim != 2 or pf.shape[1] != 3 or not np.issubdtype(pf.dtype, np.integer):
        raise ParameterError("proxy_mesh", "expected (positions (P, 3), faces (F, 3) int)")
    if len(pf) and (pf.min() < 0 or pf.max() >= len(pp)) or not np.all(np.isfinite(pp)):
        raise ParameterError("proxy_mesh", "a face index is out of range or a position is not finite")
    return np.ascontiguousarray(pp[pf])


def raster_masks(
    positions,
    normals,
    faces,
    *,
    radius: float | None = None,
    proxy=None,
    proxy_mesh=None,
    grid: HemiGrid | None = None,
    transfer: bool = False,
):
    """Blocked-cell masks (V, words) uint64 of each vertex's hemisphere grid (bit set: a triangle covers the
    cell centre's direction), and with ``transfer`` the local-frame SH sums (V, order**2) of the unblocked
    cells' ``grid.sh_table`` rows (else None).  Local frames are :func:`local_frames` of the normals.

    positions (V, 3), normals (V, 3) (normalised here), faces (F, 3) int; radius: only triangles with a corner
    within it (None: all); proxy: (centres (S, 3), radii (S,)) blocker spheres for geometry beyond radius;
    proxy_mesh: (positions (P, 3), faces (Q, 3)) a coarse mesh whose triangles wholly beyond
    :data:`FAR_FRACTION` x radius stand in for the far geometry (e.g. a decimated copy of the pose,
    :func:`prtkit.geometry.cluster.cluster_faces`, with triangles about radius across).

    Examples
    --------
    A roof over a vertex covers the cells around its normal, among them the first cell of the square's middle:

    >>> from prtkit.transfer.hemi_grid import hemi_grid, unpack_bits
    >>> p = np.array([[0.0, 0, 0], [-1, 1, -1], [1, 1, -1], [0, 1, 2]])
    >>> n = np.tile([0.0, 1, 0], (4, 1))
    >>> masks, _ = raster_masks(p, n, np.array([[1, 2, 3]]), grid=hemi_grid(16))
    >>> bits = unpack_bits(masks[0]); bool(bits[8 * 16 + 8]), bool(bits[0])
    (True, False)
    """
    g = grid if grid is not None else hemi_grid(DEFAULT_GRID, 3, DEFAULT_LUT)
    p, n, fc, sph_c, sph_r = _inputs(positions, normals, faces, radius, proxy)
    diag = float(np.linalg.norm(p.max(0) - p.min(0)))
    origins = p + ray_epsilon(diag) * n
    tris = np.ascontiguousarray(p[fc])
    use_all = radius is None or len(tris) == 0
    if use_all:
        grid_args = (np.zeros(3), 1.0, np.ones(3, np.int64), np.zeros(2, np.int64), np.zeros(0, np.int64))
    else:
        grid_args = _triangle_grid(tris, float(radius))
    masks = np.zeros((len(p), g.words), np.uint64)
    out = np.zeros((len(p), g.sh_table.shape[1]) if transfer else (0, g.sh_table.shape[1]))
    frames = np.ascontiguousarray(local_frames(n))
    far_tris = _proxy_triangles(proxy_mesh, radius)
    passes = [(tris, grid_args, use_all, False)]
    if far_tris is not None:
        none = (np.zeros(3), 1.0, np.ones(3, np.int64), np.zeros(2, np.int64), np.zeros(0, np.int64))
        passes.append((far_tris, none, True, True))
    for k, (t, args, every, far) in enumerate(passes):
        last = k == len(passes) - 1
        _kernel()(
            origins, frames, t, *args, every, far, np.inf if radius is None else float(radius), g.lut, g.lut_size,
            sph_c if last else np.zeros((0, 3)), sph_r if last else np.zeros(0), g.directions, g.sh_table,
            transfer and last, masks, out,
        )  # fmt: skip
    return masks, (out if transfer else None)


def raster_transfer(
    positions,
    normals,
    faces,
    order: int = 3,
    *,
    radius: float | None = None,
    proxy=None,
    proxy_mesh=None,
    albedo=None,
    size: int = DEFAULT_GRID,
    lut_size: int = DEFAULT_LUT,
) -> np.ndarray:
    """Shadowed diffuse transfer (V, C, order**2) float32 of a pose by hemispherical rasterisation:
    T_k = rho / pi * integral V(w) max(n.w, 0) Y_k(w) dw with V from the rasterised mask (Kautz 2004).

    albedo: None (1), 1 or 3 values, or (V, C) per vertex, linear in [0, 1].  See :func:`raster_masks` for
    ``radius``, ``proxy`` and ``proxy_mesh``; ``size`` cells per side of the grid, ``lut_size`` LUT bins per side.

    Examples
    --------
    A lone vertex sees its whole hemisphere: the closed-form unshadowed transfer (A_0 Y_00 / pi = Y_00).

    >>> t = raster_transfer(np.zeros((1, 3)), [[0.0, 1.0, 0.0]], np.zeros((0, 3), int), order=2)
    >>> t.shape, round(float(t[0, 0, 0]), 3), round(float(t[0, 0, 2]), 3)
    ((1, 1, 4), 0.282, 0.326)
    """
    g = hemi_grid(size, order, lut_size)
    _, local = raster_masks(
        positions, normals, faces, radius=radius, proxy=proxy, proxy_mesh=proxy_mesh, grid=g, transfer=True
    )
    a, b = _angles(_inputs(positions, normals, faces, radius, proxy)[1])
    world = rotate_euler_yxy(local, a, b, np.zeros_like(a))  # (V, order**2)
    rho = np.ones((len(world), 1)) if albedo is None else np.asarray(albedo, np.float64)
    if rho.ndim < 2:
        rho = np.broadcast_to(rho.reshape(1, -1), (len(world), rho.size))
    if rho.shape not in ((len(world), 1), (len(world), 3)) or not np.all((rho >= 0) & (rho <= 1)):
        raise ParameterError("albedo", f"expected 1 or 3 values or (V, 1|3) in [0, 1], got shape {rho.shape}")
    return (rho[:, :, None] * world[:, None, :]).astype(np.float32)


__all__ = ["FAR_FRACTION", "local_frames", "raster_masks", "raster_transfer"]
