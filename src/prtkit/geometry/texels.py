"""Texels of a UV atlas: conservative rasterisation in UV space, gutter dilation, bilinear lookup.

Texel coordinates: texel (column c, row r) of a ``W x H`` texture covers
[c, c + 1] x [r, r + 1] in ``uv * (W, H)``, its centre at (c + 0.5, r + 0.5)
(glTF: u right, v down from the top-left corner).  A texel belongs to the
surface when its square may touch a triangle: its centre lies within
``radius`` = sqrt(1/2) texel of the triangle in UV (a superset of the exact
square-overlap test, so thin and tiny triangles always get texels).  Its
sample point is the closest point of that triangle to the centre (clamped
barycentrics), so a sample never leaves its own triangle: that is the first
rule against light leaks (docs/texture-space.md).

Bilinear filtering at a UV point inside a triangle reads the 2 x 2 texels
around it; the nearest of them has its centre within half a texel (L-inf)
of the point, so it is covered, and the other three are its 8-neighbours:
one ring of :func:`dilate` around the covered texels is therefore enough for
filtering never to read an empty texel (more rings serve mipmaps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Conservative radius (texels): a centre this close to a triangle in UV may lie in a square touching it.
CONSERVATIVE_RADIUS = math.sqrt(0.5)
#: Candidate (triangle, texel) pairs examined per chunk (bounded memory for large textures).
CHUNK_PAIRS = 1 << 22


@dataclass
class Texels:
    """The valid texels of an atlas and their sample points.

    size : (W, H); index : (N, 2) int32 (column, row), row-major order
    (ascending r * W + c); face : (N,) int64 triangle; bary : (N, 3) float64
    barycentrics of the sample point in that triangle; positions (N, 3) and
    normals (N, 3, unit) interpolated at it; depth : (N,) signed UV distance of
    the centre to the triangle in texels (< 0 inside).

    >>> import numpy as np
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> n = np.tile([0.0, 0, 1], (3, 1))
    >>> t = rasterize_texels(p, n, np.array([[0, 1, 2]]), p[:, :2], (8, 8), conservative=False)
    >>> t.size, t.index.shape[1], t.image(np.ones(t.n)).shape
    ((8, 8), 2, (8, 8))
    """

    size: tuple[int, int]
    index: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    depth: np.ndarray

    @property
    def n(self) -> int:
        """N, the number of valid texels.

        Examples
        --------
        >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        >>> n, f = np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]])
        >>> rasterize_texels(p, n, f, p[:, :2], (2, 3)).n  # the whole 2 x 3 atlas
        6
        """
        return int(self.index.shape[0])

    def flat(self) -> np.ndarray:
        """(N,) row-major texel numbers r * W + c.

        >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        >>> n, f = np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]])
        >>> rasterize_texels(p, n, f, p[:, :2], (3, 2)).flat().tolist()
        [0, 1, 2, 3, 4, 5]
        """
        return self.index[:, 1].astype(np.int64) * self.size[0] + self.index[:, 0]

    def mask(self) -> np.ndarray:
        """(H, W) bool: which texels are valid.

        A square mapped to the top-left quarter of a 2 x 2 atlas covers texel (0, 0) alone:

        >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        >>> n, f = np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]])
        >>> rasterize_texels(p, n, f, p[:, :2] * 0.5, (2, 2), conservative=False).mask().tolist()
        [[True, False], [False, False]]
        """
        w, h = self.size
        m = np.zeros(h * w, bool)
        m[self.flat()] = True
        return m.reshape(h, w)

    def image(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter per-texel ``values`` (N, ...) into an (H, W, ...) image; empty texels get ``fill``.

        >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        >>> n, f = np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]])
        >>> t = rasterize_texels(p, n, f, p[:, :2] * 0.5, (2, 2), conservative=False)
        >>> t.image(np.array([5.0]), fill=-1.0).tolist()
        [[5.0, -1.0], [-1.0, -1.0]]
        """
        w, h = self.size
        v = np.asarray(values)
        out = np.full((h * w,) + v.shape[1:], fill, dtype=v.dtype)
        out[self.flat()] = v
        return out.reshape((h, w) + v.shape[1:])


def _segment(p, a, b):
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(dd > 0, np.einsum("ij,ij->i", p - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    q = a + s[:, None] * d
    return s, np.linalg.norm(p - q, axis=1)


def _closest(p, a, b, c):
    """Signed distance (M,) of points p to triangles abc in 2D (< 0 inside: minus the depth) and
    the barycentrics (M, 3) of the closest point of the triangle."""
    s0, d0 = _segment(p, a, b)
    s1, d1 = _segment(p, b, c)
    s2, d2 = _segment(p, c, a)
    dist = np.stack([d0, d1, d2], 1)
    k = np.argmin(dist, axis=1)
    m = len(p)
    bary = np.zeros((m, 3))
    z = np.zeros(m)
    cand = np.stack([np.stack([1 - s0, s0, z], 1), np.stack([z, 1 - s1, s1], 1), np.stack([s2, z, 1 - s2], 1)], 1)
    bary = cand[np.arange(m), k]
    dmin = dist[np.arange(m), k]

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    area2 = cross(b - a, c - a)
    ok = np.abs(area2) > 1e-300
    with np.errstate(invalid="ignore", divide="ignore"):
        la = np.where(ok, cross(b - p, c - p) / np.where(ok, area2, 1.0), -1.0)
        lb = np.where(ok, cross(c - p, a - p) / np.where(ok, area2, 1.0), -1.0)
    lc = 1.0 - la - lb
    inside = ok & (la >= 0) & (lb >= 0) & (lc >= 0)
    bary[inside] = np.stack([la, lb, lc], 1)[inside]
    return np.where(inside, -dmin, dmin), bary


def candidate_texels(t: np.ndarray, faces: np.ndarray, w: int, h: int, radius: float = CONSERVATIVE_RADIUS):
    """Every (triangle, texel) pair with the texel centre within ``radius`` texels of the triangle.

    t : (V, 2) vertex positions in texel units (uv * (W, H)); faces (F, 3).
    Returns face (M,) int64, texel (M,) int64 (r * W + c), signed distance (M,)
    (< 0 inside) and the barycentrics (M, 3) of the closest point.

    >>> import numpy as np
    >>> from prtkit.geometry.texels import candidate_texels
    >>> t = np.array([[0.0, 0], [2, 0], [0, 2]])  # in texel units: the lower-left half of a 2 x 2 atlas
    >>> face, texel, dist, bary = candidate_texels(t, np.array([[0, 1, 2]]), 2, 2, radius=0.0)
    >>> texel.tolist(), (dist.round(6) == 0).tolist()  # texel 3's centre is outside; 1's and 2's on the hypotenuse
    ([0, 1, 2], [False, True, True])
    """
    tri = t[faces]  # (F, 3, 2)
    lo = np.floor(tri.min(1) - 0.5 - radius).astype(np.int64)
    hi = np.ceil(tri.max(1) - 0.5 + radius).astype(np.int64)
    lo = np.clip(lo, 0, (w - 1, h - 1))
    hi = np.clip(hi, 0, (w - 1, h - 1))
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    counts = nx * ny
    out_f, out_t, out_d, out_b = [], [], [], []
    cum = np.cumsum(counts)
    start = 0
    while start < len(faces):
        base = int(cum[start - 1]) if start else 0
        stop = max(int(np.searchsorted(cum, base + CHUNK_PAIRS, side="right")), start + 1)
        cnt = counts[start:stop]
        f = np.repeat(np.arange(start, stop), cnt)
        first = np.repeat(np.cumsum(cnt) - cnt, cnt)
        k = np.arange(len(f)) - first
        c = lo[f, 0] + k % nx[f]
        r = lo[f, 1] + k // nx[f]
        p = np.stack([c + 0.5, r + 0.5], 1)
        d, b = _closest(p, tri[f, 0], tri[f, 1], tri[f, 2])
        keep = d <= radius
        out_f.append(f[keep])
        out_t.append((r * w + c)[keep])
        out_d.append(d[keep])
        out_b.append(b[keep])
        start = stop
    if not out_f:
        e = np.zeros(0, np.int64)
        return e, e, np.zeros(0), np.zeros((0, 3))
    return np.concatenate(out_f), np.concatenate(out_t), np.concatenate(out_d), np.concatenate(out_b)


def rasterize_texels(positions, normals, faces, uvs, size: tuple[int, int], conservative: bool = True) -> Texels:
    """The valid texels of the atlas ``uvs`` (V, 2) at ``size`` (W, H) and their sample points.

    Each covered texel takes the triangle its centre lies deepest inside, or,
    for centres outside every triangle, the nearest one (ties: the lowest
    triangle index), so the result is deterministic.  ``conservative=False``
    keeps only texels whose centre is inside a triangle.

    A square as two triangles, its UVs covering a 4 x 4 atlas: every texel is valid:

    >>> import numpy as np
    >>> from prtkit.geometry.texels import rasterize_texels
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> t = rasterize_texels(p, np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]]), p[:, :2], (4, 4))
    >>> t.n, bool(t.mask().all()), t.normals[0].tolist()
    (16, True, [0.0, 0.0, 1.0])
    """
    w, h = size
    t = np.asarray(uvs, dtype=float) * (w, h)
    face, texel, dist, bary = candidate_texels(t, faces, w, h, CONSERVATIVE_RADIUS if conservative else 0.0)
    order = np.lexsort((face, dist, texel))
    face, texel, dist, bary = face[order], texel[order], dist[order], bary[order]
    first = np.r_[True, texel[1:] != texel[:-1]] if len(texel) else np.zeros(0, bool)
    face, texel, dist, bary = face[first], texel[first], dist[first], bary[first]
    f = faces[face]
    pos = np.einsum("nk,nkj->nj", bary, np.asarray(positions, float)[f])
    nrm = np.einsum("nk,nkj->nj", bary, np.asarray(normals, float)[f])
    length = np.linalg.norm(nrm, axis=1)
    bad = length < 1e-12
    if np.any(bad):  # opposite vertex normals cancel: fall back to the geometric normal
        p = np.asarray(positions, float)[f[bad]]
        g = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        nrm[bad] = g
        length[bad] = np.maximum(np.linalg.norm(g, axis=1), 1e-300)
    nrm = nrm / length[:, None]
    index = np.stack([texel % w, texel // w], 1).astype(np.int32)
    return Texels((w, h), index, face.astype(np.int64), bary, pos, nrm, dist)


_NEIGHBOURS = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]


def dilate(image: np.ndarray, valid: np.ndarray, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Fill empty texels around the valid ones, ``rings`` rings deep (8-connected).

    image : (H, W, ...) values; valid : (H, W) bool.  Each ring gives every
    empty texel with a valid 8-neighbour the mean of those neighbours, then
    counts it valid.  Returns the filled image (float) and the new mask.

    >>> import numpy as np
    >>> from prtkit.geometry.texels import dilate
    >>> img, ok = np.zeros((1, 3)), np.array([[True, False, False]])
    >>> img[0, 0] = 2.0
    >>> filled, valid = dilate(img, ok, 1)
    >>> filled.tolist(), valid.tolist()
    ([[2.0, 2.0, 0.0]], [[True, True, False]])
    """
    img = np.array(image, dtype=np.float64 if image.dtype == np.float64 else np.float32)
    ok = np.array(valid, dtype=bool)
    h, w = ok.shape
    extra = img.shape[2:]
    for _ in range(int(rings)):
        acc = np.zeros(img.shape, img.dtype)
        cnt = np.zeros((h, w), np.int32)
        for dy, dx in _NEIGHBOURS:
            ys = slice(max(dy, 0), h + min(dy, 0))
            yd = slice(max(-dy, 0), h + min(-dy, 0))
            xs = slice(max(dx, 0), w + min(dx, 0))
            xd = slice(max(-dx, 0), w + min(-dx, 0))
            src_ok = ok[ys, xs]
            acc[yd, xd] += np.where(src_ok.reshape(src_ok.shape + (1,) * len(extra)), img[ys, xs], 0)
            cnt[yd, xd] += src_ok
        new = (~ok) & (cnt > 0)
        if not new.any():
            break
        img[new] = acc[new] / cnt[new].reshape((-1,) + (1,) * len(extra))
        ok |= new
    return img, ok


def bilinear_taps(uv: np.ndarray, size: tuple[int, int]):
    """The four bilinear taps of UV points (M, 2): flat texel numbers (M, 4) and weights (M, 4).

    The same rule as OpenGL's GL_LINEAR with CLAMP_TO_EDGE: x = u W - 1/2,
    taps floor(x) and floor(x) + 1, clamped to the texture.

    The point u = 0.5 of a 2-texel-wide row lies halfway between the two texel centres:

    >>> import numpy as np
    >>> from prtkit.geometry.texels import bilinear_taps
    >>> taps, w = bilinear_taps(np.array([[0.5, 0.5]]), (2, 1))
    >>> sorted(zip(taps[0].tolist(), w[0].tolist()))
    [(0, 0.0), (0, 0.5), (1, 0.0), (1, 0.5)]
    """
    w, h = size
    x = np.asarray(uv[:, 0], float) * w - 0.5
    y = np.asarray(uv[:, 1], float) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    x0i, y0i = x0.astype(np.int64), y0.astype(np.int64)
    cx = np.clip(np.stack([x0i, x0i + 1], 1), 0, w - 1)
    cy = np.clip(np.stack([y0i, y0i + 1], 1), 0, h - 1)
    idx = np.stack(
        [cy[:, 0] * w + cx[:, 0], cy[:, 0] * w + cx[:, 1], cy[:, 1] * w + cx[:, 0], cy[:, 1] * w + cx[:, 1]], 1
    )
    wts = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], 1)
    return idx, wts


def bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookup (GL_LINEAR, clamp to edge) of an (H, W, ...) image at UV points (M, 2): (M, ...).

    >>> import numpy as np
    >>> from prtkit.geometry.texels import bilinear
    >>> bilinear(np.array([[0.0, 4.0]]), np.array([[0.5, 0.5], [0.0, 0.5]])).tolist()
    [2.0, 0.0]
    """
    h, w = image.shape[:2]
    idx, wts = bilinear_taps(uv, (w, h))
    flat = image.reshape((h * w,) + image.shape[2:])
    out = np.zeros((len(uv),) + image.shape[2:], dtype=np.float64)
    for k in range(4):
        out += wts[:, k].reshape((-1,) + (1,) * (image.ndim - 2)) * flat[idx[:, k]]
    return out
