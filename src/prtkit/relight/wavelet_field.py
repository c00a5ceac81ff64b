"""Wavelet shadow-field look-up and shading: blockers' visibility cubes at receiver points, rotated by
resampling, multiplied, and integrated with the light and the receiver's transfer by the Haar triple
product (Zhou et al. 2005 section 4, Ng, Ramamoorthi & Hanrahan 2004).

The per-frame half of :mod:`prtkit.transfer.wavelet_field`:

* :func:`field_cubes`: the object's blocked-fraction cube at points of its own frame, in each point's
  frame F(u) (u its direction from the centre): on each of the two neighbouring shells linear in the sparse
  Haar coefficients of the 4 samples about u (polar angle, azimuth), inverse-transformed; the two shells'
  cubes are then blended linearly in log r, each looked up with its image scaled by perspective to the
  point's distance d (a direction v of the frame, the object about -Y, reads the shell's cube at
  (k v_x, v_y, k v_z), k = d / r_s; exact for a flat object through the centre facing the point).  This
  step, not in the paper, cuts a thin plate's sharp shadow error by a third (floor rms 0.037 -> 0.025 at
  10 shells, N 16); inside the first shell and beyond the last the nearest shell is scaled alone.
* :func:`posed_cubes`: the same for a blocker placed in the receiver's frame by x = s R p + t, *rotated by
  resampling* (wavelets do not rotate): the receiver-frame texel w reads the field's cube at M^T w with
  M = R F(u), the mean of its sub x sub sub-texel reads (solid-angle weighted), nearest texel each.
* :func:`wavelet_visibility`: V = prod_b (1 - O_b) texel by texel.  On the texel grid the Haar basis is
  complete, so this texel-wise product *is* the wavelet product of the blockers' Haar vectors (Ng 2004's
  tripling coefficients, sum_ij C_ijk a_i b_j = Haar(a_p b_p)_k) with no truncation; since the rotation by
  resampling already gives pixels, the product is taken there, O(6 N^2) per blocker.
* :func:`shade_visible`: B = int L V T dw of the K-term light, the visibility and the receiver's transfer:
  the Haar triple product (Ng 2004 eq. 4, ``method="triple"``) or, by default, the same integral as the
  texel sum sum_p L_p V_p T_p, which the tripling coefficients equal exactly on the texel grid.

Sums run in a fixed order (np.bincount, reductions along a leading axis, elementwise products in written
order, no fast-math in the kernel), so the bytes do not depend on the CPU.

Example
-------
>>> import numpy as np, trimesh
>>> from prtkit.transfer.wavelet_field import WaveletFieldOptions, bake_wavelet_field
>>> ball = trimesh.creation.icosphere(2, radius=0.5)
>>> f = bake_wavelet_field(ball.vertices, ball.faces, WaveletFieldOptions(8, 384, shells=3, inner=2.0, outer=4.0))
>>> v = wavelet_visibility(np.array([[0.0, -1.0, 0.0]]), [(f, np.eye(3), np.zeros(3), 1.0)], 8)
>>> omega = float(((1 - v) * wavelet.texel_solid_angles(8).ravel()).sum())  # the blocked solid angle
>>> v.shape, bool(abs(omega / (2 * np.pi * (1 - np.cos(np.pi / 6))) - 1) < 0.1)  # a cap of 30 degrees
((1, 384), True)
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy import sparse

from .. import wavelet
from ..transfer.wavelet_field import WaveletOcclusionField, direction_frames
from ..wavelet.texel_kernel import texel_kernel
from ..wavelet.triple import shared_triple_product
from .shadow_field import grid_coordinates
from .wavelet_lookup import blocker_culls, horizon_planes, lookup_plan, posed_lookup

#: Sub-texels per texel side when a cube is resampled (rotation): 2 x 2 reads per texel.
RESAMPLE_SUB = 2
#: Floats per work chunk of the resampling (bounds its memory).
CHUNK_FLOATS = 1 << 22


def _apply_transpose(m: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(B, Q, 3): M_b^T d_q for frames m (B, 3, 3) and directions d (Q, 3), three products in a fixed order."""
    return np.stack(
        [
            (d[None, :, 0] * m[:, None, 0, j] + d[None, :, 1] * m[:, None, 1, j]) + d[None, :, 2] * m[:, None, 2, j]
            for j in range(3)
        ],
        axis=-1,
    )


def resample_cubes(
    cubes: np.ndarray,
    frames: np.ndarray,
    size: int,
    sub: int = RESAMPLE_SUB,
    shrink=None,
    backend: str = "auto",
    cone=None,
) -> np.ndarray:
    """Rotated cubes (B, 6 N^2): texel w of row b is the mean of ``cubes[b]`` (B, 6 N^2, pixel domain) at
    M_b^T w_j over the texel's sub x sub sub-texels w_j (solid-angle weights, nearest texel each), frames
    M (B, 3, 3) -- the function c(M^T w), ``cubes`` turned by M.  ``shrink`` (B,) > 0 (optional) scales the
    looked-up direction's x and z by it first (the perspective step of :func:`field_cubes`).  ``cone`` (B, 4)
    (optional): per row a unit axis and a cosine; a texel whose centre direction c has c . axis below it is 0
    without being read (the culling of :func:`posed_cubes`: the blocker cannot be there).  backend:
    ``"numba"`` (a parallel kernel over the rows), ``"numpy"`` or ``"auto"`` (numba when installed); both give
    the same bits (the same operations in the same order, no fast-math).

    Turning by the identity returns the cube (each sub-texel falls in its own texel):

    >>> c = np.random.default_rng(0).random((2, 96))
    >>> bool(np.allclose(resample_cubes(c, np.stack([np.eye(3)] * 2), 4), c))
    True
    """
    n = wavelet.check_cube_size(size)
    m = 6 * n * n
    dirs, omega = wavelet.supersample(n, sub)
    d = np.ascontiguousarray(dirs.reshape(-1, 3))
    w = omega.reshape(m, sub * sub)
    w = np.ascontiguousarray(w / w.sum(axis=1, keepdims=True))
    # C-ordered, writable float64 (one numba signature: a read-only view would compile another)
    c = np.require(cubes, np.float64, ["C", "W"])
    fr = np.array(np.broadcast_to(frames, (len(c), 3, 3)), dtype=np.float64)
    k = np.ones(len(c)) if shrink is None else np.require(shrink, np.float64, ["C", "W"])
    cn = np.zeros((len(c), 4)) if cone is None else np.require(cone, np.float64, ["C", "W"])
    if cone is None:
        cn[:, 3] = -2.0  # nothing culled
    centres = np.ascontiguousarray(wavelet.cube_directions(n).reshape(m, 3))
    out = np.empty((len(c), m))
    kernel = _kernel() if backend in ("auto", "numba") else None
    if backend == "numba" and kernel is None:
        raise ValueError("backend: numba is not installed")
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend: expected auto, numba or numpy, got {backend!r}")
    if kernel is not None:
        kernel(c, fr, k, d, w, n, cn, centres, out)
        return out
    step = max(1, CHUNK_FLOATS // (3 * d.shape[0]))
    for lo in range(0, len(c), step):
        hi = min(lo + step, len(c))
        v = _apply_transpose(fr[lo:hi], d)
        kk = k[lo:hi, None]
        v = np.stack([v[..., 0] * kk, v[..., 1], v[..., 2] * kk], axis=-1)
        f, r, col = wavelet.direction_to_texel(v, n)
        idx = wavelet.texel_index(f, r, col, n)  # (b, Q)
        vals = np.take_along_axis(c[lo:hi], idx, axis=1).reshape(hi - lo, m, sub * sub)
        acc = np.zeros((hi - lo, m))
        for j in range(sub * sub):  # the sub-texels in order, as the kernel sums them
            acc = acc + vals[:, :, j] * w[None, :, j]
        cos = (centres[None, :, 0] * cn[lo:hi, None, 0] + centres[None, :, 1] * cn[lo:hi, None, 1]) + centres[
            None, :, 2
        ] * cn[lo:hi, None, 2]
        out[lo:hi] = np.where(cos < cn[lo:hi, None, 3], 0.0, acc)
    return out


@cache
def _kernel():
    """The numba resampling kernel (compiled once, cached by numba); None without numba."""
    try:
        import numba as nb
    except ImportError:  # pragma: no cover - numba is in the lock file
        return None

    texel = texel_kernel()

    @nb.njit(parallel=True, cache=True, nogil=True)
    def resample(c, frames, shrink, d, w, n, cone, centres, out):  # pragma: no cover - compiled
        rows, m = out.shape
        s2 = w.shape[1]
        for b in nb.prange(rows):
            m00, m01, m02 = frames[b, 0, 0], frames[b, 0, 1], frames[b, 0, 2]
            m10, m11, m12 = frames[b, 1, 0], frames[b, 1, 1], frames[b, 1, 2]
            m20, m21, m22 = frames[b, 2, 0], frames[b, 2, 1], frames[b, 2, 2]
            k = shrink[b]
            ux, uy, uz, lim = cone[b, 0], cone[b, 1], cone[b, 2], cone[b, 3]
            for p in range(m):
                if (centres[p, 0] * ux + centres[p, 1] * uy) + centres[p, 2] * uz < lim:
                    out[b, p] = 0.0
                else:
                    acc = 0.0
                    for j in range(s2):
                        q = p * s2 + j
                        dx, dy, dz = d[q, 0], d[q, 1], d[q, 2]
                        # M^T d, then the perspective scale
                        gx = -(((dx * m00 + dy * m10) + dz * m20) * k)
                        gy = (dx * m01 + dy * m11) + dz * m21
                        gz = ((dx * m02 + dy * m12) + dz * m22) * k
                        acc = acc + c[b, texel(gx, gy, gz, n)] * w[p, j]
                    out[b, p] = acc

    return resample


def field_cubes(field: WaveletOcclusionField, points) -> tuple[list, np.ndarray]:
    """The two shells' cubes about each of ``points`` (N, 3) of the object's frame, and the points' frames F(u)
    (N, 3, 3): [(weight (N,), cubes (N, 6 N^2) pixel domain in the frame F(u), shrink (N,)), (the outer
    shell's)] (module docstring).  Each cube is linear in the sparse Haar coefficients of the 4 samples about
    u on its shell; its image is to be looked up shrunk by k = d / r_s (perspective from the shell's distance
    to the point's: exact for a flat object through the centre facing the point, as a plate seen from above).

    A field whose every sample holds the same cube returns it everywhere:

    >>> from prtkit.transfer.wavelet_field import WaveletOcclusionField
    >>> idx = np.zeros((2, 3, 4, 1), np.int32); val = np.full((2, 3, 4, 1), 2.0, np.float32)
    >>> f = WaveletOcclusionField(np.zeros(3), 0.5, np.array([1.0, 2.0]), idx, val, 2)
    >>> (w0, c0, k0), (w1, c1, k1) = field_cubes(f, [[0.0, 1.5, 0.0], [0.0, 0.0, 5.0]])[0]
    >>> c0[:, :4].tolist(), (w0 + w1).tolist(), k0.tolist(), k1.tolist()  # phi = 2 on face 0: 1 on its 4 texels
    ([[1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]], [1.0, 1.0], [1.5, 5.0], [0.75, 2.5])
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    s_count, t_count, p_count, k_terms = field.indices.shape
    n = field.size
    m = 6 * n * n
    d, u, radii, (i0, fx), (j0, fy), (k0, k1, fz) = grid_coordinates(p, field.center, field.radii, t_count, p_count)
    idx = field.indices.reshape(-1, k_terms)
    val = field.values.reshape(-1, k_terms).astype(np.float64)
    rows = np.arange(len(p), dtype=np.int64)[:, None] * m
    out = []
    for di, wi in ((0, 1.0 - fx), (1, fx)):
        keys, weights = [], []
        for dj, wj in ((0, 1.0 - fy), (1, fy)):
            for kk, wk in ((k0, 1.0 - fz), (k1, fz)):
                sample = ((i0 + di) * t_count + (j0 + dj)) * p_count + kk
                keys.append(rows + idx[sample])
                weights.append((wj * wk)[:, None] * val[sample])
        haar = np.bincount(
            np.concatenate(keys, axis=1).ravel(), weights=np.concatenate(weights, axis=1).ravel(), minlength=len(p) * m
        )
        cubes = wavelet.wavelet_to_cube(haar.reshape(len(p), m), n).reshape(len(p), m)
        r_s = radii[i0 + di]
        out.append((wi, cubes, np.where(d > 0.0, d, r_s) / r_s))
    return out, direction_frames(u)


def posed_cubes(
    field: WaveletOcclusionField,
    points,
    rotation,
    translation,
    scale: float = 1.0,
    sub: int = RESAMPLE_SUB,
    cull: bool = True,
    normals=None,
    tiny: bool = True,
    backend: str = "auto",
):
    """O (N, 6 N^2) pixel domain: the blocked fraction per texel of the receiver's frame at ``points`` (N, 3) of
    it, for a blocker whose point p sits at s R p + t there (R (3, 3) proper orthogonal, t (3,), s > 0).
    ``cull``: texels outside the blocker's support cone (:func:`support_cone`) are 0 without being resampled;
    what that drops is the top-K cut's faint residue far from the object (at most 0.003 of a texel for the
    plate, tested), and a far blocker costs a fraction of the resampling; and whole receivers are skipped
    (:func:`prtkit.relight.wavelet_lookup.blocker_culls`: the blocker below the horizon of ``normals`` (N, 3)
    when given, where texels wholly below it are not read either, or beyond a last shell of zeros: exact for
    the shading; with ``tiny`` also one subtending under half a texel: approximate).  Computed by the fused
    look-up of :mod:`prtkit.relight.wavelet_lookup` (the samples' pixel cubes interpolated at the texels read:
    :func:`field_cubes`' values up to float rounding); backend ``"numba"``, ``"numpy"`` or ``"auto"``, the
    same bits.

    >>> import trimesh
    >>> from prtkit.transfer.wavelet_field import WaveletFieldOptions, bake_wavelet_field
    >>> ball = trimesh.creation.icosphere(2, radius=0.5)
    >>> f = bake_wavelet_field(ball.vertices, ball.faces, WaveletFieldOptions(8, 384, shells=3, inner=2.0, outer=4.0))
    >>> o = posed_cubes(f, [[0.0, 0.0, 0.0]], np.eye(3), [0.0, 1.0, 0.0])  # the ball 1 above: blocks up
    >>> d = wavelet.cube_directions(8).reshape(-1, 3)
    >>> float(o[0, d[:, 1] > 0.97].min()), float(o[0, d[:, 1] < 0.75].max())  # inside and outside the 30 degree cap
    (1.0, 0.0)
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(rotation, dtype=np.float64)
    local = (pts - np.asarray(translation, dtype=np.float64)) @ r / float(scale)
    plan = lookup_plan(field, local)
    frames = plan[4]
    # R F(u), each entry a sum of three products in written order (not einsum's: the same bits on any CPU)
    m = np.stack(
        [
            np.stack(
                [(r[i, 0] * frames[:, 0, k] + r[i, 1] * frames[:, 1, k]) + r[i, 2] * frames[:, 2, k] for k in range(3)],
                -1,
            )
            for i in range(3)
        ],
        axis=1,
    )
    centre = r @ np.asarray(field.center, dtype=np.float64) * float(scale) + translation
    skip = np.zeros(len(pts), bool)
    if cull:
        cone = support_cone(field, local, centre, pts, plan[3][:, 0], plan[3][:, 1])
        radius = float(scale) * field.bound * (1.0 + 1e-3)
        skip = blocker_culls(field, local, centre, radius, pts, normals, cone, field.size, tiny)
    else:
        cone = np.zeros((len(pts), 4))
        cone[:, 3] = -2.0  # nothing culled
    hz = horizon_planes(normals if cull else None, len(pts), field.size)
    return posed_lookup(field, plan, m, cone, skip, sub, backend, hz)


#: Extra angle of the culling cone: four texels at the cube's finest (90 degrees / N each), for the nearest-texel
#: reads of the receiver's and the field's cubes.
CULL_MARGIN_TEXELS = 4.0


def support_cone(field: WaveletOcclusionField, local, centre, points, shrink0, shrink1) -> np.ndarray:
    """(N, 4): per point of the receiver's frame the unit axis towards the blocker's centre ``centre`` and the
    cosine below which its looked-up cube is zero.  Each shell s holds occlusion only within asin(R / r_s) of
    local -Y; read with the perspective scale k_s, within atan(tan(asin(R / r_s)) / k_s); the wider of the two
    shells plus :data:`CULL_MARGIN_TEXELS`.  No culling (cosine -2) for a point or a shell inside the bounding
    sphere.  ``local``: the points in the object's frame; shrink0, shrink1: k of the two shells."""
    q = np.asarray(local, dtype=np.float64) - field.center
    d = np.sqrt((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2])
    radii = np.asarray(field.radii, dtype=np.float64)
    x = np.interp(np.log(np.maximum(d, radii[0])), np.log(radii), np.arange(len(radii), dtype=np.float64))
    i0 = np.minimum(np.floor(x).astype(np.int64), len(radii) - 2)
    bound = field.bound * (1.0 + 1e-3)
    full = d <= bound
    angle = np.zeros(len(d))
    for r_s, k in ((radii[i0], shrink0), (radii[i0 + 1], shrink1)):
        full |= r_s <= bound
        tan_a = bound / np.sqrt(np.maximum(r_s * r_s - bound * bound, 1e-300))
        angle = np.maximum(angle, np.arctan(tan_a / np.maximum(k, 1e-12)))
    angle = angle + CULL_MARGIN_TEXELS * (0.5 * np.pi / field.size)
    lim = np.where(full | (angle >= np.pi), -2.0, np.cos(np.minimum(angle, np.pi)))
    a = np.asarray(centre, dtype=np.float64)[None, :] - points
    na = np.sqrt((a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]) + a[:, 2] * a[:, 2])
    axis = a / np.where(na > 0, na, 1.0)[:, None]
    return np.concatenate([axis, lim[:, None]], axis=1)


def wavelet_visibility(
    points, blockers, size: int, sub: int = RESAMPLE_SUB, chunk: int = 512, cull: bool = True, normals=None
) -> np.ndarray:
    """The visibility V (N, 6 N^2), pixel domain, at ``points`` (N, 3) of the receiver's frame: prod_b (1 - O_b).

    blockers : [(field, R, t, s), ...] posed as in :func:`posed_cubes`, all of cube size ``size``.  With no
    blockers V = 1.  ``normals`` (N, 3) (optional): the receivers' unit normals, for the exact horizon cull of
    :func:`posed_cubes` (V is then 1 in texels wholly below the horizon: no cosine transfer there).

    >>> float(wavelet_visibility(np.zeros((2, 3)), [], 2).min())
    1.0
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n = wavelet.check_cube_size(size)
    for f, *_ in blockers:
        if f.size != n:
            raise ValueError(f"blockers: a field of cube size {f.size} among cube size {n}")
    vis = np.ones((len(pts), 6 * n * n))
    for s in range(0, len(pts), chunk):
        e = min(s + chunk, len(pts))
        for f, rot, trans, scale in blockers:
            o = posed_cubes(f, pts[s:e], rot, trans, scale, sub, cull, None if nrm is None else nrm[s:e])
            vis[s:e] = vis[s:e] * (1.0 - o)
    return vis


#: Receivers per chunk of the texel-sum shading (bounds the (M, chunk, C) products in memory).
SHADE_CHUNK = 256


def shade_visible(light: np.ndarray, visibility: np.ndarray, transfer, size: int, method: str = "texels") -> np.ndarray:
    """Exit radiance (N, C) = int L V T dw of the light's Haar coefficients ``light`` (C, 6 N^2) (a K-term light:
    zero outside its terms), the visibility cubes ``visibility`` (N, 6 N^2, pixel domain) and the receiver's
    transfer Haar rows ``transfer`` (N, 6 N^2, dense or scipy sparse; albedo / pi x cosine integrated over each
    texel, :mod:`prtkit.transfer.wavelet`).

    method ``"triple"``: the Haar triple product (Ng 2004 eq. 4, :func:`prtkit.wavelet.triple.shared_triple_product`)
    of the three Haar vectors, V transformed here with its exact zeros dropped.  ``"texels"`` (default): the same
    integral by the identity sum_ijk C_ijk a_i b_j c_k = sum_p a_p b_p c_p (the Haar basis is complete and
    orthonormal on the texel grid), with the light and transfer inverse-transformed: V already comes out of the
    resampling in pixels, and the dense texel sum, O(6 N^2) per receiver, is 100x+ faster than the sparse triple
    product on these dense-ish V (measured in tests/transfer/test_wavelet_field.py: equal to 1e-12).  Summed over
    the texels in order (a reduction along the first axis): the same bits on any CPU.

    Unoccluded (V = 1), it is the plain dot product of light and transfer:

    >>> rng = np.random.default_rng(1)
    >>> L, T = rng.normal(size=(3, 24)), rng.normal(size=(4, 24))
    >>> [bool(np.allclose(shade_visible(L, np.ones((4, 24)), T, 2, m), T @ L.T)) for m in ("texels", "triple")]
    [True, True]
    """
    n = wavelet.check_cube_size(size)
    v = np.asarray(visibility, dtype=np.float64)
    if method == "triple":
        vhat = wavelet.cube_to_wavelet(v.reshape(len(v), 6, n, n))
        out: np.ndarray = shared_triple_product(light, sparse.csr_matrix(vhat), transfer, n)
        return out
    if method != "texels":
        raise ValueError(f"method: expected texels or triple, got {method!r}")
    lp = wavelet.wavelet_to_cube(np.asarray(light, dtype=np.float64), n).reshape(len(light), -1)  # (C, M)
    csr = sparse.csr_matrix(transfer) if sparse.issparse(transfer) else None
    dense = None if csr is not None else np.asarray(transfer, dtype=np.float64)
    out = np.empty((len(v), len(lp)))
    for lo in range(0, len(v), SHADE_CHUNK):
        hi = min(lo + SHADE_CHUNK, len(v))
        t = csr[lo:hi].toarray() if csr is not None else dense[lo:hi]  # type: ignore[index]
        tp = wavelet.wavelet_to_cube(t, n).reshape(hi - lo, -1)
        vt = (v[lo:hi] * tp).T  # (M, chunk)
        out[lo:hi] = np.add.reduce(vt[:, :, None] * lp.T[:, None, :], axis=0)
    return out


__all__ = ["RESAMPLE_SUB", "field_cubes", "posed_cubes", "resample_cubes", "shade_visible", "wavelet_visibility"]
