"""Haar tripling coefficients and the sparse triple-product integral on the cube (Ng, Ramamoorthi & Hanrahan
2004, "Triple Product Wavelet Integrals for All-Frequency Relighting", sections 4-5).

The per-face basis of :mod:`.haar` is orthonormal on the texel grid: the scaling function phi of a face is
1/N on its N^2 texels, a wavelet of the level with quadrant size h (h = 1, 2, ..., N/2) is +-h/N on its
(N/h) x (N/h) block of texels (its *node*), with the signs of LH (left minus right), HL (top minus bottom)
or HH (their product).  The tripling coefficient of three basis functions is the texel sum

    C_ijk = sum_p Psi_i(p) Psi_j(p) Psi_k(p)

so that for any cubes a, b, c with Haar coefficients ahat, bhat, chat, sum_p a_p b_p c_p =
sum_ijk C_ijk ahat_i bhat_j chat_k.  With the cubature of :mod:`.haar` (one factor carries the texel
solid angles), that sum is the integral int L V rho dw.

The rule (Ng 2004 section 4.1, restated for this layout).  C_ijk is symmetric in i, j, k and is non-zero
only when the three lie on one face and

1. all three are the face's scaling function: C = 1/N;
2. two are the same basis function u (a wavelet) and the third, k, is the scaling function or a wavelet of a
   coarser level whose node contains u's node: C = Psi_k on u's node, i.e. s h_k / N with s the sign of
   Psi_k on the quadrant holding u's node (1/N for the scaling function);
3. the three are the three distinct wavelet types LH, HL, HH of one node: C = h / N.

Every other case vanishes: a wavelet is integrated against a function that is constant on its support (the
finest of three unequal nodes, or two distinct types paired with a coarser function, whose product has the
third type's pattern), or supports are disjoint, or Psi^3 is odd.

The sparse integral.  With P_f(u) = sum over the strict ancestors k of u (phi included) of f_k Psi_k(u's
node) -- the coarser part of f, constant on u's node, which the inverse transform would carry down to it --

    sum_ijk C_ijk a_i b_j c_k = sum_faces a_phi b_phi c_phi / N
                              + sum_{wavelets u} (a_u b_u P_c(u) + a_u c_u P_b(u) + b_u c_u P_a(u))
                              + sum_{nodes} h/N sum_{(s,t,r) = perms of (LH,HL,HH)} a_s b_t c_r.

:func:`triple_product` evaluates it from the non-zeros alone: each non-zero of a meets b and c at the same
index or the two sibling types (a binary search each), and each pair term asks P of the third operand, which
reads at most 3 log2 N + 1 ancestor coefficients.  Cost O(K log2 N log K) for K non-zeros (log2 N <= 10):
linear in the non-zeros for a fixed cube, independent of the 6 N^2 dense size.  Sums run in a fixed order
(terms in index order, reduced by ``np.bincount``), so the bytes do not depend on the CPU.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt
from scipy import sparse

from .cube import FloatArray, IntArray, check_cube_size

#: An operand of the triple product: a dense (B, 6 N^2) array or a scipy sparse matrix of that shape.
Operand: TypeAlias = npt.ArrayLike | sparse.spmatrix | sparse.sparray

#: Basis types of a face coefficient: the scaling function and the three wavelet types.
SCALING, LH, HL, HH = 0, 1, 2, 3


def basis_nodes(size: int) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """(type, h, i, j) int64 arrays (N^2,) of every coefficient of a face (row-major Mallat index r N + c):
    the type (:data:`SCALING`, :data:`LH`, :data:`HL`, :data:`HH`), the quadrant size h of its level (0 for the
    scaling function) and its node (i, j) in the h x h grid of that level (0, 0 for the scaling function).

    Examples
    --------
    >>> from prtkit.wavelet.triple import basis_nodes
    >>> t, h, i, j = basis_nodes(4)
    >>> t.reshape(4, 4).tolist()
    [[0, 1, 1, 1], [2, 3, 1, 1], [2, 2, 3, 3], [2, 2, 3, 3]]
    >>> int(h[2 * 4 + 3]), int(i[2 * 4 + 3]), int(j[2 * 4 + 3])  # HH of the 2 x 2 level, node (0, 1)
    (2, 0, 1)
    """
    n = check_cube_size(size)
    r, c = np.divmod(np.arange(n * n, dtype=np.int64), n)
    return _nodes(r, c)


def _nodes(r: IntArray, c: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    m = np.maximum(r, c)
    # log2 of an exact power of two is exact in float64, and floor is right below the next one (m <= 1023)
    h = np.where(m > 0, 1 << np.floor(np.log2(np.maximum(m, 1))).astype(np.int64), 0)
    top, left = r < h, c < h
    kind = np.where(m == 0, SCALING, np.where(top, LH, np.where(left, HL, HH)))
    i = np.where(top, r, r - h)
    j = np.where(left, c, c - h)
    i = np.where(m == 0, 0, i)
    j = np.where(m == 0, 0, j)
    return kind.astype(np.int64), h.astype(np.int64), i.astype(np.int64), j.astype(np.int64)


def _index(kind: IntArray, h: IntArray, i: IntArray, j: IntArray) -> tuple[IntArray, IntArray]:
    """Face row and column of wavelet ``kind`` (LH, HL, HH) at node (h, i, j)."""
    r = np.where(kind == LH, i, h + i)
    c = np.where(kind == HL, j, h + j)
    return r, c


def _sign(kind: IntArray, qr: IntArray, qc: IntArray) -> IntArray:
    """Sign of a wavelet of type ``kind`` on its quadrant (qr, qc) (0 top/left, 1 bottom/right)."""
    s_lh = 1 - 2 * qc
    s_hl = 1 - 2 * qr
    out: IntArray = np.where(kind == LH, s_lh, np.where(kind == HL, s_hl, s_lh * s_hl))
    return out


def tripling_coefficient(i: npt.ArrayLike, j: npt.ArrayLike, k: npt.ArrayLike, size: int) -> float | FloatArray:
    """C_ijk of flat cube coefficients (indices f N^2 + r N + c; ints or broadcastable int arrays) by the rule of
    the module docstring, never a dense tensor: a float for ints, else a float64 array of the broadcast shape.

    Examples
    --------
    >>> from prtkit.wavelet.triple import tripling_coefficient
    >>> tripling_coefficient(0, 0, 0, 4)  # three scaling functions of face 0: 1/N
    0.25
    >>> tripling_coefficient(1, 4, 5, 4)  # LH, HL, HH of the coarsest node: h/N = 1/4
    0.25
    >>> tripling_coefficient(2, 2, 1, 4), tripling_coefficient(3, 3, 1, 4)  # LH (0,0), (0,1) of level 2 with LH
    (0.25, -0.25)
    >>> tripling_coefficient(0, 0, 16, 4)  # two faces: disjoint supports
    0.0
    """
    n = check_cube_size(size)
    idx = np.broadcast_arrays(*(np.asarray(x, dtype=np.int64) for x in (i, j, k)))
    if any(np.any((x < 0) | (x >= 6 * n * n)) for x in idx):
        raise ValueError(f"indices: expected 0..{6 * n * n - 1}")
    face = [x // (n * n) for x in idx]
    p = [x % (n * n) for x in idx]
    kind, h, ii, jj = zip(*(_nodes(*np.divmod(q, n)) for q in p))
    same_face = (face[0] == face[1]) & (face[1] == face[2])
    out = np.where((kind[0] == SCALING) & (kind[1] == SCALING) & (kind[2] == SCALING), 1.0 / n, 0.0)
    distinct = (kind[0] * kind[1] * kind[2] == 6) & (kind[0] + kind[1] + kind[2] == 6)
    one_node = (
        (h[0] == h[1]) & (h[1] == h[2]) & (ii[0] == ii[1]) & (ii[1] == ii[2]) & (jj[0] == jj[1]) & (jj[1] == jj[2])
    )
    out = np.where(distinct & one_node, h[0] / n, out)
    for u, v, w in ((0, 1, 2), (0, 2, 1), (1, 2, 0)):
        shift = np.log2(np.maximum(h[u], 1) / np.maximum(h[w], 1)).astype(np.int64)
        inside = (h[w] < h[u]) & ((ii[u] >> shift) == ii[w]) & ((jj[u] >> shift) == jj[w])
        lift = np.maximum(shift - 1, 0)
        sign = _sign(kind[w], (ii[u] >> lift) & 1, (jj[u] >> lift) & 1)
        value = np.where(kind[w] == SCALING, 1.0 / n, np.where(inside & (kind[w] != SCALING), sign * h[w] / n, 0.0))
        out = np.where((p[u] == p[v]) & (kind[u] != SCALING), value, out)
    out = np.where(same_face, out, 0.0)
    return float(out) if out.ndim == 0 else out


def _operand(x: object, name: str, rows: int | None, m: int) -> sparse.csr_matrix:
    a = sparse.csr_matrix(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != m:
        raise ValueError(f"{name}: expected shape (B, {m}), got {a.shape}")
    if rows is not None and a.shape[0] not in (1, rows):
        raise ValueError(f"{name}: expected 1 or {rows} rows, got {a.shape[0]}")
    a.sum_duplicates()
    a.sort_indices()
    return a


class _Sorted:
    """One operand's non-zeros as sorted keys row * M + index, for lookups by binary search."""

    def __init__(self, a: sparse.csr_matrix, rows: int, m: int):
        if a.shape[0] == 1 and rows > 1:  # a shared operand (the light): every row sees the same terms
            a = sparse.csr_matrix(sparse.vstack([a] * rows, format="csr"))
        coo = a.tocoo()
        order = np.lexsort((coo.col, coo.row))
        self.row = coo.row[order].astype(np.int64)
        self.col = coo.col[order].astype(np.int64)
        self.val = coo.data[order].astype(np.float64)
        self.key = self.row * m + self.col
        self.m = m

    def get(self, row: IntArray, col: IntArray) -> FloatArray:
        key = row * self.m + col
        pos = np.searchsorted(self.key, key)
        pos = np.minimum(pos, max(self.key.size - 1, 0))
        if self.key.size == 0:
            return np.zeros(key.shape)
        hit = self.key[pos] == key
        out: FloatArray = np.where(hit, self.val[pos], 0.0)
        return out


def _coarse(f: _Sorted, row: IntArray, face: IntArray, h: IntArray, i: IntArray, j: IntArray, n: int) -> FloatArray:
    """P_f at wavelet nodes (h, i, j) of ``face`` in rows ``row``: f's scaling term / N plus every strict
    ancestor wavelet's coefficient times its value on the node, summed from the coarsest level down."""
    base = face * n * n
    out = f.get(row, base) / n
    hh = np.ones_like(h)
    while True:
        deeper = hh < h
        if not deeper.any():
            break
        shift = np.log2(np.maximum(h // hh, 1)).astype(np.int64)  # levels between the ancestor and the node
        ai, aj = i >> shift, j >> shift
        qr, qc = (i >> np.maximum(shift - 1, 0)) & 1, (j >> np.maximum(shift - 1, 0)) & 1
        for kind in (LH, HL, HH):
            r, c = _index(np.full_like(h, kind), hh, ai, aj)
            v = f.get(row, base + r * n + c) * _sign(np.full_like(h, kind), qr, qc) * (hh / n)
            out = out + np.where(deeper, v, 0.0)
        hh = hh * 2
    return out


def triple_product(a: Operand, b: Operand, c: Operand, size: int) -> FloatArray:
    """sum_ijk C_ijk a_i b_j c_k (B,) float64 for sparse Haar vectors a, b, c (B, 6 N^2) (scipy sparse or dense;
    an operand with one row is shared by all B), from their non-zeros only (module docstring: the rule, the cost).

    This is the texel sum sum_p a_p b_p c_p of the three cubes; with a = the light (mean radiance per texel),
    b = visibility and c = the BRDF times the cosine integrated over each texel, it is the exit radiance
    int L V rho dw (Ng 2004 eq. 4; see :func:`integrate`).

    Examples
    --------
    Three random cubes: the triple product of their Haar coefficients is the texel sum of their product.

    >>> import numpy as np
    >>> from prtkit.wavelet import cube_to_wavelet
    >>> from prtkit.wavelet.triple import triple_product
    >>> rng = np.random.default_rng(0)
    >>> x, y, z = (rng.normal(size=(2, 6, 4, 4)) for _ in range(3))
    >>> w = [cube_to_wavelet(v) for v in (x, y, z)]
    >>> bool(np.allclose(triple_product(*w, 4), (x * y * z).sum(axis=(1, 2, 3))))
    True
    """
    n = check_cube_size(size)
    m = 6 * n * n
    ops = [_operand(x, name, None, m) for x, name in ((a, "a"), (b, "b"), (c, "c"))]
    rows = max(o.shape[0] for o in ops)
    ops = [_operand(o, name, rows, m) for o, name in zip(ops, "abc")]
    sa, sb, sc = (_Sorted(o, rows, m) for o in ops)
    total = np.zeros(rows)
    # the pair terms u = u, with the third operand's coarser part; then the node terms of three distinct types
    for x, y, z in ((sa, sb, sc), (sa, sc, sb), (sb, sc, sa)):
        face, p = np.divmod(x.col, n * n)
        kind, h, i, j = _nodes(*np.divmod(p, n))
        pair = x.val * y.get(x.row, x.col)
        wav = (kind != SCALING) & (pair != 0.0)
        term = np.zeros_like(pair)
        if wav.any():
            term[wav] = pair[wav] * _coarse(z, x.row[wav], face[wav], h[wav], i[wav], j[wav], n)
        total = total + np.bincount(x.row, weights=term, minlength=rows)
    face, p = np.divmod(sa.col, n * n)
    kind, h, i, j = _nodes(*np.divmod(p, n))
    phi = kind == SCALING
    ends = sa.val * sb.get(sa.row, sa.col) * sc.get(sa.row, sa.col) / n
    total = total + np.bincount(sa.row, weights=np.where(phi, ends, 0.0), minlength=rows)
    node = np.zeros_like(sa.val)
    base = face * n * n
    others = {LH: (HL, HH), HL: (LH, HH), HH: (LH, HL)}
    for kd, (s, t) in others.items():
        sel = kind == kd
        if not sel.any():
            continue
        rs, cs = _index(np.full(sel.sum(), s), h[sel], i[sel], j[sel])
        rt, ct = _index(np.full(sel.sum(), t), h[sel], i[sel], j[sel])
        ks, kt = base[sel] + rs * n + cs, base[sel] + rt * n + ct
        row = sa.row[sel]
        pair = sb.get(row, ks) * sc.get(row, kt) + sb.get(row, kt) * sc.get(row, ks)
        node[sel] = sa.val[sel] * pair * (h[sel] / n)
    total = total + np.bincount(sa.row, weights=node, minlength=rows)
    return total


def coarse_parts(coeffs: npt.ArrayLike, size: int) -> FloatArray:
    """P_f (..., 6 N^2) of dense Haar vectors f (..., 6 N^2): at each wavelet's index, the coarser part of f on
    its node (module docstring); 0 at the scaling functions.  One top-down pass, O(6 N^2): the inverse
    transform's, stopped before each level's own details.

    Examples
    --------
    A face whose only coefficients are phi = 4 and the coarsest LH = 2 (N = 4): P is 4/4 = 1 on the coarsest
    node, then 1 + 2 * (+-1/4) = 1.5 on the nodes of the next level on the left, 0.5 on the right.

    >>> import numpy as np
    >>> from prtkit.wavelet.triple import coarse_parts
    >>> f = np.zeros(96); f[0], f[1] = 4.0, 2.0
    >>> coarse_parts(f, 4)[:16].reshape(4, 4).tolist()
    [[0.0, 1.0, 1.5, 0.5], [1.0, 1.0, 1.5, 0.5], [1.5, 0.5, 1.5, 0.5], [1.5, 0.5, 1.5, 0.5]]
    """
    n = check_cube_size(size)
    f = np.asarray(coeffs, dtype=np.float64)
    lead = f.shape[:-1]
    faces = f.reshape(lead + (6, n, n))
    out = np.zeros_like(faces)
    part = faces[..., :1, :1] / n  # the scaling term's value on the face, (..., 6, 1, 1)
    h = 1
    while h < n:
        out[..., :h, h : 2 * h] = part
        out[..., h : 2 * h, :h] = part
        out[..., h : 2 * h, h : 2 * h] = part
        lh, hl, hh = faces[..., :h, h : 2 * h], faces[..., h : 2 * h, :h], faces[..., h : 2 * h, h : 2 * h]
        child = np.repeat(np.repeat(part, 2, axis=-2), 2, axis=-1)
        for qr in (0, 1):
            for qc in (0, 1):
                s_lh, s_hl = 1 - 2 * qc, 1 - 2 * qr
                child[..., qr::2, qc::2] += (s_lh * lh + s_hl * hl + s_lh * s_hl * hh) * (h / n)
        part = child
        h *= 2
    return out.reshape(f.shape)


def shared_triple_product(light: npt.ArrayLike, b: Operand, c: Operand, size: int) -> FloatArray:
    """sum_ijk C_ijk a_i b_j c_k (B, C) float64 for a shared dense operand ``light`` (C, 6 N^2) (a K-term light,
    zeros elsewhere; C channels) and sparse b, c (B, 6 N^2): :func:`triple_product` for every channel at once.

    What depends on b and c alone (their pairs, the coarser parts P_b and P_c at each other's non-zeros) is
    found once from their non-zeros; the light's coarser parts are one dense pass (:func:`coarse_parts`) and
    every light value an index lookup, so the cost per row is O(K log2 N) for K non-zeros of b and c.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet.triple import shared_triple_product, triple_product
    >>> rng = np.random.default_rng(3)
    >>> a, b, c = rng.normal(size=(2, 96)), rng.normal(size=(5, 96)), rng.normal(size=(5, 96))
    >>> s = shared_triple_product(a, b, c, 4)
    >>> s.shape, bool(np.allclose(s[:, 1], triple_product(a[1:2], b, c, 4)))
    ((5, 2), True)
    """
    n = check_cube_size(size)
    m = 6 * n * n
    a = np.asarray(light, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != m:
        raise ValueError(f"light: expected shape (C, {m}), got {a.shape}")
    ob = _operand(b, "b", None, m)
    rows = ob.shape[0]
    oc = _operand(c, "c", rows, m)
    sb, sc = _Sorted(ob, rows, m), _Sorted(oc, rows, m)
    pa = coarse_parts(a, n)
    total = np.zeros((rows, a.shape[0]))

    def reduce(row: IntArray, weight: FloatArray, cols: IntArray, table: FloatArray) -> None:
        for ch in range(a.shape[0]):  # channels in order, each a sequential bincount
            total[:, ch] += np.bincount(row, weights=weight * table[ch, cols], minlength=rows)

    for x, z in ((sb, sc), (sc, sb)):  # a_u x_u P_z(u) over x's wavelet non-zeros
        face, p = np.divmod(x.col, n * n)
        kind, h, i, j = _nodes(*np.divmod(p, n))
        wav = kind != SCALING
        pz = np.zeros_like(x.val)
        pz[wav] = _coarse(z, x.row[wav], face[wav], h[wav], i[wav], j[wav], n)
        reduce(x.row, x.val * pz, x.col, a)
    face, p = np.divmod(sb.col, n * n)
    kind, h, i, j = _nodes(*np.divmod(p, n))
    bc = sb.val * sc.get(sb.row, sb.col)
    reduce(sb.row, np.where(kind != SCALING, bc, 0.0), sb.col, pa)  # b_u c_u P_a(u)
    reduce(sb.row, np.where(kind == SCALING, bc / n, 0.0), sb.col, a)  # phi phi phi
    base = face * n * n
    for kd, (s, t) in {LH: (HL, HH), HL: (LH, HH), HH: (LH, HL)}.items():  # three types of one node
        sel = np.flatnonzero(kind == kd)
        if not sel.size:
            continue
        rs, cs = _index(np.full(sel.size, s), h[sel], i[sel], j[sel])
        rt, ct = _index(np.full(sel.size, t), h[sel], i[sel], j[sel])
        ks, kt = base[sel] + rs * n + cs, base[sel] + rt * n + ct
        row, w = sb.row[sel], sb.val[sel] * (h[sel] / n)
        reduce(row, w * sc.get(row, kt), ks, a)  # b_kd c_t a_s
        reduce(row, w * sc.get(row, ks), kt, a)  # b_kd c_s a_t
    return total


def integrate(
    light: npt.ArrayLike, visibility: npt.ArrayLike, brdf: npt.ArrayLike, solid_angles: npt.ArrayLike
) -> FloatArray:
    """int L V rho dw (B,) from cubes (B, 6, N, N) (or (6, N, N)) of texel values -- L the mean radiance, V the
    visibility, rho the BRDF times the cosine -- and the texel solid angles (6, N, N) in sr: the solid angles
    are folded into rho (the cubature of :mod:`.haar`), the three are Haar-transformed and meet in
    :func:`triple_product`.

    Examples
    --------
    A constant light 1, no occlusion and rho = 1/pi on the upper hemisphere integrate to 1/pi * 2 pi = 2.

    >>> import numpy as np
    >>> from prtkit.wavelet import cube_directions, texel_solid_angles
    >>> from prtkit.wavelet.triple import integrate
    >>> d = cube_directions(8)
    >>> rho = np.where(d[..., 1] > 0, 1 / np.pi, 0.0)
    >>> one = np.ones((6, 8, 8))
    >>> round(float(integrate(one, one, rho, texel_solid_angles(8))[0]), 6) == round(float(
    ...     (rho * texel_solid_angles(8)).sum()), 6)
    True
    """
    from .haar import cube_to_wavelet

    cubes = []
    for x in (light, visibility, brdf):
        v = np.asarray(x, dtype=np.float64)
        cubes.append(v[None] if v.ndim == 3 else v)
    w = np.asarray(solid_angles, dtype=np.float64)
    n = cubes[0].shape[-1]
    ops = [cube_to_wavelet(cubes[0]), cube_to_wavelet(cubes[1]), cube_to_wavelet(cubes[2] * w)]
    return triple_product(ops[0], ops[1], ops[2], n)


__all__ = [
    "HH",
    "HL",
    "LH",
    "SCALING",
    "basis_nodes",
    "coarse_parts",
    "integrate",
    "shared_triple_product",
    "triple_product",
    "tripling_coefficient",
]
