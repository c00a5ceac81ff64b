"""The fused per-frame look-up of wavelet shadow fields: interpolation, inverse Haar and rotation by resampling
in one pass that reads only the texels it needs, and the per-receiver culls of whole blockers.

:func:`prtkit.relight.wavelet_field.field_cubes` interpolates the sparse Haar coefficients of the 4 samples
about a point, inverse-transforms the sum (6 N^2 texels per shell, per blocker and receiver) and then resamples
it, only for the texels in the blocker's support cone.  The look-up is linear, so interpolating the samples'
*pixel* cubes gives the same values (up to float rounding: a different order of the same sums).  Here each
field's samples are inverse-transformed once (:func:`pixel_samples`, cached per field: S T P x 6 N^2 float64,
46 MB at the defaults) and the resampling reads, for each sub-texel it looks up, the 4 samples' pixels at that
texel: the cost is the texels inside the support cone, not the whole cube.

Texels wholly below a receiver's horizon (given its normal) are not read either: exact for the shading, whose
cosine transfer is zero there (V is left 1 there).  Per-receiver culls of a whole blocker
(:func:`blocker_culls`), its row of O left 0 without a read:

* **below the horizon** (exact for the shading): the support cone (:func:`~prtkit.relight.wavelet_field.support_cone`),
  widened by a texel's angular radius 2 / N, lies entirely below the receiver's tangent plane, so every texel
  that could hold its occlusion has zero cosine transfer (int L V T dw does not see it; V there is left 1);
* **beyond the last shell with no field** (exact): the point is outside the last shell, where the look-up reads
  that shell alone, and every sample cube of that shell is exactly 0;
* **too small** (approximate, ``tiny``): the bounding sphere of radius R (1 + 1e-3), posed, subtends a solid angle
  under half the smallest texel's; what it drops is at most that solid angle of occlusion per receiver.

Both backends (a numba kernel parallel over the receivers, a numpy fallback) give the same bits: the same
products and sums in the same written order, no fast-math.
"""

from __future__ import annotations

import weakref
from functools import cache

import numpy as np

from .. import wavelet
from ..transfer.wavelet_field import WaveletOcclusionField, direction_frames
from ..wavelet.texel_kernel import texel_kernel
from .shadow_field import grid_coordinates

_PIXELS: dict[int, tuple[weakref.ref, np.ndarray]] = {}
#: Floats per work chunk of the numpy fallback (bounds its memory).
CHUNK_FLOATS = 1 << 22


def pixel_samples(field: WaveletOcclusionField) -> np.ndarray:
    """(S T P, 6 N^2) float64: every sample's cube of ``field`` inverse-transformed (pixel domain, its frame F(u)),
    computed once per field object and kept while it lives."""
    hit = _PIXELS.get(id(field))
    if hit is not None and hit[0]() is field:
        return hit[1]
    n = field.size
    m = 6 * n * n
    k = field.indices.shape[-1]
    idx = field.indices.reshape(-1, k).astype(np.int64)
    val = field.values.reshape(-1, k).astype(np.float64)
    haar = np.zeros((len(idx), m))
    np.put_along_axis(haar, idx, val, axis=1)
    pix = np.ascontiguousarray(wavelet.wavelet_to_cube(haar, n).reshape(len(idx), m))
    key = id(field)

    def forget(_ref: weakref.ref, key: int = key) -> None:
        _PIXELS.pop(key, None)

    _PIXELS[key] = (weakref.ref(field, forget), pix)
    return pix


def lookup_plan(field: WaveletOcclusionField, local):
    """Per point of the object's frame ``local`` (N, 3): the shells' weights (N, 2), the 4 samples of each shell
    (N, 2, 4) int64 rows of :func:`pixel_samples` and their weights (N, 2, 4), the perspective scales (N, 2) and
    the frames F(u) (N, 3, 3): the interpolation of :func:`~prtkit.relight.wavelet_field.field_cubes`."""
    p = np.asarray(local, dtype=np.float64).reshape(-1, 3)
    s_count, t_count, p_count, _ = field.indices.shape
    d, u, radii, (i0, fx), (j0, fy), (k0, k1, fz) = grid_coordinates(p, field.center, field.radii, t_count, p_count)
    ids = np.empty((len(p), 2, 4), np.int64)
    sw = np.empty((len(p), 2, 4))
    shrink = np.empty((len(p), 2))
    for di in (0, 1):
        c = 0
        for dj, wj in ((0, 1.0 - fy), (1, fy)):
            for kk, wk in ((k0, 1.0 - fz), (k1, fz)):
                ids[:, di, c] = ((i0 + di) * t_count + (j0 + dj)) * p_count + kk
                sw[:, di, c] = wj * wk
                c += 1
        r_s = radii[i0 + di]
        shrink[:, di] = np.where(d > 0.0, d, r_s) / r_s
    return np.stack([1.0 - fx, fx], axis=1), ids, sw, shrink, direction_frames(u)


def blocker_culls(field, local, centre, radius, points, normals, cone, size: int, tiny: bool = True) -> np.ndarray:
    """(N,) bool: the receivers (``points``, ``normals`` (N, 3) or None, receiver frame) for which the blocker
    (bounding sphere ``centre``, ``radius`` there; ``local`` the points in its frame; ``cone`` (N, 4) its support
    cone) is skipped (module docstring: below the horizon, beyond a last shell of zeros, and with ``tiny`` too
    small)."""
    n = wavelet.check_cube_size(size)
    skip = np.zeros(len(points), bool)
    a = np.asarray(centre, dtype=np.float64)[None, :] - points
    dist = np.sqrt((a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]) + a[:, 2] * a[:, 2])
    if normals is not None:
        nrm = np.asarray(normals, dtype=np.float64)
        cos_an = (cone[:, 0] * nrm[:, 0] + cone[:, 1] * nrm[:, 1]) + cone[:, 2] * nrm[:, 2]
        half = np.arccos(np.clip(cone[:, 3], -1.0, 1.0)) + 2.0 / n
        skip |= (cone[:, 3] > -2.0) & (half < 0.5 * np.pi) & (cos_an < -np.sin(np.minimum(half, 0.5 * np.pi)))
    q = np.asarray(local, dtype=np.float64) - field.center
    d_local = np.sqrt((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2])
    pix = pixel_samples(field)
    s_count = field.indices.shape[0]
    last = pix.reshape(s_count, -1)[-1]
    if not np.any(last):
        skip |= d_local >= float(field.radii[-1])
    if tiny:
        omega_min = float(wavelet.texel_solid_angles(n).min())
        sin_r = np.minimum(1.0, radius / np.maximum(dist, 1e-300))
        solid = 2.0 * np.pi * (1.0 - np.sqrt(np.maximum(0.0, 1.0 - sin_r * sin_r)))
        skip |= (dist > radius) & (solid < 0.5 * omega_min)
    return skip


def horizon_planes(normals, count: int, size: int) -> np.ndarray:
    """(N, 4): per receiver its unit normal and the cosine -sin(2 / N) below which a texel's centre puts the whole
    texel under the horizon (2 / N rad bounds a texel's angular radius); with ``normals`` None, -2 (none)."""
    out = np.zeros((count, 4))
    out[:, 3] = -2.0
    if normals is not None:
        out[:, :3] = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        out[:, 3] = -np.sin(2.0 / wavelet.check_cube_size(size))
    return out


def posed_lookup(field, plan, frames, cone, skip, sub: int, backend: str = "auto", horizon=None) -> np.ndarray:
    """O (N, 6 N^2) pixel domain of the receiver's frame: the look-up ``plan`` (:func:`lookup_plan`) read through
    the frames M = R F(u) (N, 3, 3) by sub x sub solid-angle-weighted nearest-texel reads, each read the 4-sample
    interpolation of :func:`pixel_samples` on each shell; texels outside ``cone`` (N, 4) and rows in ``skip``
    (N,) are 0 unread, and so are texels wholly below ``horizon`` (N, 4) (:func:`horizon_planes`; optional):
    exact for the shading, whose cosine transfer is zero there.  backend ``"numba"``, ``"numpy"`` or ``"auto"``:
    the same bits."""
    n = wavelet.check_cube_size(field.size)
    m = 6 * n * n
    pix = pixel_samples(field)
    ws, ids, sw, shrink, _ = plan
    dirs, omega = wavelet.supersample(n, sub)
    d = np.ascontiguousarray(dirs.reshape(-1, 3))
    w = omega.reshape(m, sub * sub)
    w = np.ascontiguousarray(w / w.sum(axis=1, keepdims=True))
    fr = np.require(frames, np.float64, ["C", "W"])
    cn = np.require(cone, np.float64, ["C", "W"])
    sk = np.require(skip, np.bool_, ["C", "W"])
    hz = horizon_planes(None, len(fr), n) if horizon is None else np.require(horizon, np.float64, ["C", "W"])
    ws, ids, sw, shrink = (np.require(x, None, ["C", "W"]) for x in (ws, ids, sw, shrink))
    centres = np.ascontiguousarray(wavelet.cube_directions(n).reshape(m, 3))
    out = np.zeros((len(fr), m))
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend: expected auto, numba or numpy, got {backend!r}")
    kernel = _kernel() if backend in ("auto", "numba") else None
    if backend == "numba" and kernel is None:
        raise ValueError("backend: numba is not installed")
    if kernel is not None:
        kernel(pix, ids, sw, ws, shrink, fr, d, w, n, cn, hz, centres, sk, out)
        return out
    live = np.flatnonzero(~sk)
    s2 = sub * sub
    step = max(1, CHUNK_FLOATS // (4 * d.shape[0]))
    for lo in range(0, len(live), step):
        rows = live[lo : lo + step]
        acc = []
        for s in (0, 1):
            mt = fr[rows][:, None]
            v = np.stack(
                [(d[None, :, 0] * mt[..., 0, j] + d[None, :, 1] * mt[..., 1, j]) + d[None, :, 2] * mt[..., 2, j]
                 for j in range(3)], axis=-1)  # fmt: skip
            k = shrink[rows, s][:, None]
            v = np.stack([v[..., 0] * k, v[..., 1], v[..., 2] * k], axis=-1)
            f, r, c = wavelet.direction_to_texel(v, n)
            t = wavelet.texel_index(f, r, c, n)  # (b, Q)
            g = [pix[ids[rows, s, i][:, None], t] for i in range(4)]
            sww = [sw[rows, s, i][:, None] for i in range(4)]
            val = (((sww[0] * g[0] + sww[1] * g[1]) + sww[2] * g[2]) + sww[3] * g[3]).reshape(len(rows), m, s2)
            a = np.zeros((len(rows), m))
            for j in range(s2):
                a = a + val[:, :, j] * w[None, :, j]
            acc.append(a)
        o = ws[rows, 0][:, None] * acc[0] + ws[rows, 1][:, None] * acc[1]
        cos = (centres[None, :, 0] * cn[rows, None, 0] + centres[None, :, 1] * cn[rows, None, 1]) + centres[
            None, :, 2
        ] * cn[rows, None, 2]
        up = (centres[None, :, 0] * hz[rows, None, 0] + centres[None, :, 1] * hz[rows, None, 1]) + centres[
            None, :, 2
        ] * hz[rows, None, 2]
        out[rows] = np.where((cos < cn[rows, None, 3]) | (up < hz[rows, None, 3]), 0.0, o)
    return out


@cache
def _kernel():
    """The numba look-up kernel (compiled once, cached by numba); None without numba."""
    try:
        import numba as nb
    except ImportError:  # pragma: no cover - numba is in the lock file
        return None

    texel = texel_kernel()

    @nb.njit(parallel=True, cache=True, nogil=True)
    def lookup(pix, ids, sw, ws, shrink, frames, d, w, n, cone, hz, centres, skip, out):  # pragma: no cover - compiled
        rows, m = out.shape
        s2 = w.shape[1]
        for b in nb.prange(rows):
            if skip[b]:
                continue
            m00, m01, m02 = frames[b, 0, 0], frames[b, 0, 1], frames[b, 0, 2]
            m10, m11, m12 = frames[b, 1, 0], frames[b, 1, 1], frames[b, 1, 2]
            m20, m21, m22 = frames[b, 2, 0], frames[b, 2, 1], frames[b, 2, 2]
            ux, uy, uz, lim = cone[b, 0], cone[b, 1], cone[b, 2], cone[b, 3]
            nx, ny, nz, hlim = hz[b, 0], hz[b, 1], hz[b, 2], hz[b, 3]
            for p in range(m):
                if (centres[p, 0] * ux + centres[p, 1] * uy) + centres[p, 2] * uz < lim:
                    continue
                if (centres[p, 0] * nx + centres[p, 1] * ny) + centres[p, 2] * nz < hlim:
                    continue
                acc0 = 0.0
                acc1 = 0.0
                for s in range(2):
                    if ws[b, s] == 0.0:  # its term w acc is exactly 0 (acc finite): the same bits unread
                        continue
                    k = shrink[b, s]
                    a0, a1, a2, a3 = ids[b, s, 0], ids[b, s, 1], ids[b, s, 2], ids[b, s, 3]
                    w0, w1, w2, w3 = sw[b, s, 0], sw[b, s, 1], sw[b, s, 2], sw[b, s, 3]
                    acc = 0.0
                    for j in range(s2):
                        q = p * s2 + j
                        dx, dy, dz = d[q, 0], d[q, 1], d[q, 2]
                        gx = -(((dx * m00 + dy * m10) + dz * m20) * k)
                        gy = (dx * m01 + dy * m11) + dz * m21
                        gz = ((dx * m02 + dy * m12) + dz * m22) * k
                        t = texel(gx, gy, gz, n)
                        v = ((w0 * pix[a0, t] + w1 * pix[a1, t]) + w2 * pix[a2, t]) + w3 * pix[a3, t]
                        acc = acc + v * w[p, j]
                    if s == 0:
                        acc0 = acc
                    else:
                        acc1 = acc
                out[b, p] = ws[b, 0] * acc0 + ws[b, 1] * acc1

    return lookup


__all__ = ["blocker_culls", "horizon_planes", "lookup_plan", "pixel_samples", "posed_lookup"]
