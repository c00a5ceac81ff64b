"""Rotation of SH coefficient vectors.

``rotation_matrix(R, order)`` returns the block-diagonal matrix M with
``M @ c`` = coefficients of the rotated function g(w) = f(R^T w), i.e. the
function carried along by the rotation R (a light rotated by R).

Bands are built with the recurrence of Ivanic & Ruedenberg, "Rotation
Matrices for Real Spherical Harmonics. Direct Determination by Recursion",
J. Phys. Chem. 100 (1996) 6342, with the corrections of J. Phys. Chem. A 102
(1998) 9099 (the u, v, w / P formulation, Table 2).  In prtkit's convention
the band-1 functions are proportional to (x, y, z), so the band-1 block *is*
R itself and the recurrence needs no sign fix-ups.

Everything is vectorised over a stack of rotations R of shape (..., 3, 3).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_order, check_rotation
from .basis import MAX_ORDER, eval_basis


def _band_blocks(r: FloatArray, order: int) -> list[FloatArray]:
    """Per-band blocks, list of arrays (..., 2l+1, 2l+1), for l = 0..order-1."""
    batch = r.shape[:-2]
    blocks = [np.ones(batch + (1, 1))]
    if order == 1:
        return blocks
    r1 = r  # band 1 == R in the (x, y, z) ordering of m = -1, 0, 1
    blocks.append(r1.copy())

    def R1(i: int, j: int) -> FloatArray:  # i, j in -1..1
        return r1[..., i + 1, j + 1]

    for l in range(2, order):
        prev = blocks[l - 1]

        def M(a: int, b: int, prev: FloatArray = prev, l: int = l) -> FloatArray:
            return prev[..., a + l - 1, b + l - 1]

        def P(i: int, a: int, b: int, l: int = l) -> FloatArray:
            if b == l:
                return R1(i, 1) * M(a, l - 1) - R1(i, -1) * M(a, -l + 1)
            if b == -l:
                return R1(i, 1) * M(a, -l + 1) + R1(i, -1) * M(a, l - 1)
            return R1(i, 0) * M(a, b)

        cur = np.zeros(batch + (2 * l + 1, 2 * l + 1))
        for m in range(-l, l + 1):
            am = abs(m)
            d = 1.0 if m == 0 else 0.0
            for n in range(-l, l + 1):
                denom = (2 * l) * (2 * l - 1) if abs(n) == l else (l + n) * (l - n)
                u = math.sqrt((l + m) * (l - m) / denom)
                v = 0.5 * math.sqrt((1 + d) * (l + am - 1) * (l + am) / denom) * (1 - 2 * d)
                w = -0.5 * math.sqrt(max(l - am - 1, 0) * (l - am) / denom) * (1 - d)
                val: float | FloatArray = 0.0
                if u != 0.0:
                    val = val + u * P(0, m, n)
                if v != 0.0:
                    if m == 0:
                        V = P(1, 1, n) + P(-1, -1, n)
                    elif m > 0:
                        d1 = 1.0 if m == 1 else 0.0
                        V = P(1, m - 1, n) * math.sqrt(1 + d1) - P(-1, -m + 1, n) * (1 - d1)
                    else:
                        d1 = 1.0 if m == -1 else 0.0
                        V = P(1, m + 1, n) * (1 - d1) + P(-1, -m - 1, n) * math.sqrt(1 + d1)
                    val = val + v * V
                if w != 0.0:
                    if m > 0:
                        W = P(1, m + 1, n) + P(-1, -m - 1, n)
                    else:
                        W = P(1, m - 1, n) - P(-1, -m + 1, n)
                    val = val + w * W
                cur[..., m + l, n + l] = val
        blocks.append(cur)
    return blocks


def rotation_matrix(R: npt.ArrayLike, order: int) -> FloatArray:
    """Block-diagonal SH rotation matrix (..., order**2, order**2) for rotation(s) R (..., 3, 3).

    Examples
    --------
    The matrix is orthogonal and block diagonal: the DC term is unchanged and
    the band-1 block is R itself.

    >>> import numpy as np
    >>> from prtkit.sh import euler_yxz, rotation_matrix
    >>> R = euler_yxz(30, 45, 10)
    >>> M = rotation_matrix(R, 3)
    >>> M.shape, bool(np.isclose(M[0, 0], 1.0)), bool(np.allclose(M[1:4, 1:4], R))
    ((9, 9), True, True)
    >>> bool(np.allclose(M @ M.T, np.eye(9)))
    True
    >>> rotation_matrix(np.stack([R, R.T]), 2).shape  # a stack of rotations
    (2, 4, 4)
    """
    check_order(order, "order", MAX_ORDER)
    r = check_rotation(R, "R")
    n = order * order
    out = np.zeros(r.shape[:-2] + (n, n))
    for l, blk in enumerate(_band_blocks(r, order)):
        s = l * l
        out[..., s : s + 2 * l + 1, s : s + 2 * l + 1] = blk
    return out


def rotate(coeffs: npt.ArrayLike, R: npt.ArrayLike) -> FloatArray:
    """Rotate coefficients (order**2,) or (order**2, C) by a single rotation R (3, 3).

    The rotated function is f(R^T w): band 1 is proportional to (x, y, z), so its block is R itself.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import euler_yxz, rotate
    >>> c = np.array([0.0, 0.0, 1.0, 0.0])  # band 1 along +Y
    >>> np.round(rotate(c, euler_yxz(0, 90, 0)), 12).tolist()  # turned to face +Z
    [0.0, 0.0, 0.0, 1.0]
    """
    c, order = check_coeffs(coeffs, "coeffs")
    r = check_rotation(R, "R")
    if r.ndim != 2:
        raise ValueError(f"R: rotate() takes one 3x3 rotation, got shape {r.shape}")
    out = np.empty_like(c)
    for l, blk in enumerate(_band_blocks(r, order)):
        s = l * l
        out[s : s + 2 * l + 1] = np.tensordot(blk, c[s : s + 2 * l + 1], axes=(1, 0))
    return out


def rotate_about_up(coeffs: npt.ArrayLike, angle: float) -> FloatArray:
    """Fast path: rotate by ``angle`` radians about +Y (right-handed: +Z turns toward +X).

    Only the (m, -m) pairs of each band mix: O(order**2) work instead of a
    matrix product.  Equal to ``rotate(coeffs, rotation about Y by angle)``.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import axis_angle, rotate, rotate_about_up
    >>> c = np.array([1.0, 0.2, -0.3, 0.4, 0.1, 0.5, -0.2, 0.3, 0.6])
    >>> g = rotate_about_up(c, 0.7)
    >>> bool(np.allclose(g, rotate(c, axis_angle([0, 1, 0], 0.7))))
    True
    >>> bool(np.isclose(g[0], c[0])), bool(np.isclose(g[6], c[6]))  # zonal terms (m = 0) stay
    (True, True)
    """
    c, order = check_coeffs(coeffs, "coeffs")
    if not np.isfinite(angle):
        raise ValueError("angle: must be finite")
    out = c.copy()
    for l in range(1, order):
        base = l * (l + 1)
        for m in range(1, l + 1):
            cs, sn = math.cos(m * angle), math.sin(m * angle)
            a, b = c[base + m], c[base - m]  # cos(m phi) and sin(m phi) parts
            out[base + m] = a * cs - b * sn
            out[base - m] = a * sn + b * cs
    return out


def rotate_zonal(zonal: npt.ArrayLike, axis: npt.ArrayLike) -> FloatArray:
    """Rotate a zonal harmonic (symmetric about +Y) so its axis points along ``axis``.

    zonal : (order,) per-band coefficients z_l of the function around +Y
    (the k = l(l+1) entries).  axis : (3,) or (N, 3) unit vectors.
    Returns (order**2,) or (N, order**2): c_lm = sqrt(4 pi / (2l+1)) z_l Y_lm(axis)
    (Sloan, Luna, Snyder 2005, "Local, Deformable Precomputed Radiance
    Transfer", eq. 4).

    Examples
    --------
    Pointed along +Y the zonal entries k = l(l+1) are z_l themselves; pointed
    along +X, band 1 is z_1 times x.

    >>> import numpy as np
    >>> from prtkit.sh import rotate_zonal
    >>> z = np.array([1.0, 0.5, 0.25])
    >>> np.round(rotate_zonal(z, [0.0, 1.0, 0.0])[[0, 2, 6]], 12).tolist()
    [1.0, 0.5, 0.25]
    >>> np.round(rotate_zonal(z, [1.0, 0.0, 0.0])[1:4], 12).tolist()
    [0.5, 0.0, 0.0]
    >>> rotate_zonal(z, np.eye(3)).shape
    (3, 9)
    """
    z = np.asarray(zonal, dtype=np.float64)
    if z.ndim != 1 or z.size < 1:
        raise ValueError(f"zonal: expected shape (order,), got {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError("zonal: contains NaN or Inf")
    order = z.size
    check_order(order, "zonal (its length)", MAX_ORDER)
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = np.sqrt(4.0 * math.pi / (2 * l + 1)) * z[l]
    return eval_basis(axis, order) * scale


@lru_cache(maxsize=32)
def _q_matrix(order: int) -> FloatArray:
    # Q = rotation about +Z by -90 deg takes +Y to +X, so Rx(b) = Q Ry(b) Q^T.
    q = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    m = rotation_matrix(q, order)
    m.setflags(write=False)
    return m


_Terms = tuple[tuple[tuple[int, float], ...], ...]


@lru_cache(maxsize=32)
def _q_terms(order: int) -> tuple[_Terms, _Terms] | None:
    """The non-zero terms (j, q) of each output row of Q^T c and of Q c, or None if a row has more than two.

    With at most two non-zero products per output the sum is one rounding, fl(t1 + t2), in whatever order
    and with however many zero products an implementation adds (every accumulator starts at +0, so the only
    difference a zero term can make is -0 to +0, which the final ``+ 0.0`` of :func:`_mix_rows` makes too):
    the bytes of the dense ``einsum`` of the general path (checked against it for every order up to 8, with
    zeros and signed zeros, in tests/sh/test_sh_rotation_batch.py).  True up to order 4 (Q is a quarter
    turn); above it a row mixes three or more terms and their order would matter.
    """
    q = _q_matrix(order)
    qt = tuple(tuple((int(j), float(q[j, i])) for j in np.flatnonzero(q[:, i])) for i in range(q.shape[0]))
    qq = tuple(tuple((int(j), float(q[i, j])) for j in np.flatnonzero(q[i, :])) for i in range(q.shape[0]))
    if max(len(t) for t in qt + qq) > 2:
        return None
    return qt, qq


def _turns(angle: FloatArray, order: int) -> list[tuple[FloatArray, FloatArray]]:
    """cos(m angle), sin(m angle) for m = 1..order-1, each (N, 1): computed once, shared by every band."""
    out = []
    for m in range(1, order):
        ma = m * angle
        out.append((np.cos(ma)[:, None], np.sin(ma)[:, None]))
    return out


def _rotate_y_rows(x: FloatArray, turns: list[tuple[FloatArray, FloatArray]], order: int) -> FloatArray:
    """Rotation about +Y of x (order**2, N, C), row k the coefficient k: only the (m, -m) pairs of a band mix.

    Per element the IEEE operations of :func:`rotate_about_up` (a cos - b sin, a sin + b cos, with
    cos(m angle)), so the bytes do not depend on the layout; on contiguous rows each is one pass."""
    out = np.empty_like(x)
    out[0] = x[0]
    tmp = np.empty_like(x[0])
    for l in range(1, order):
        base = l * (l + 1)
        out[base] = x[base]
        for m in range(1, l + 1):
            cs, sn = turns[m - 1]
            a, b = x[base + m], x[base - m]  # cos(m phi) and sin(m phi) parts
            np.multiply(a, cs, out=out[base + m])
            np.subtract(out[base + m], np.multiply(b, sn, out=tmp), out=out[base + m])
            np.multiply(a, sn, out=out[base - m])
            np.add(out[base - m], np.multiply(b, cs, out=tmp), out=out[base - m])
    return out


def _mix_rows(x: FloatArray, terms: _Terms) -> FloatArray:
    """Row i of the result: the sum of q * x[j] over the terms (j, q) of row i (at most two), plus +0."""
    out = np.empty_like(x)
    tmp = np.empty_like(x[0])
    for i, row in enumerate(terms):
        (j0, q0), *rest = row
        np.multiply(x[j0], q0, out=out[i])
        for j, q in rest:
            np.add(out[i], np.multiply(x[j], q, out=tmp), out=out[i])
        np.add(out[i], 0.0, out=out[i])  # -0 to +0, as the zero-started sum of the dense product
    return out


def rotate_euler_yxy(
    coeffs: npt.ArrayLike, alpha: npt.ArrayLike, beta: npt.ArrayLike, gamma: npt.ArrayLike
) -> FloatArray:
    """Rotate many coefficient vectors, each by its own R = Ry(alpha) Rx(beta) Ry(gamma).

    coeffs : (N, order**2) or (N, order**2, C); alpha, beta, gamma : (N,)
    radians.  Cost is O(N order**3) in a few vectorised steps: three cheap
    rotations about the polar axis and two products with one fixed matrix
    (the "zxzxz" factorisation, here y-x-y because +Y is prtkit's polar axis;
    Kautz, Sloan & Snyder 2002, "Fast, Arbitrary BRDF Shading", section 3.2).
    Use it to carry per-vertex local-frame SH to the global frame.

    Examples
    --------
    Each row is rotated by its own Ry(alpha) Rx(beta) Ry(gamma), the same as :func:`rotate`.

    >>> import numpy as np
    >>> from prtkit.sh import euler_yxy_matrix, rotate, rotate_euler_yxy
    >>> c = np.random.default_rng(0).normal(size=(2, 9))
    >>> a, b, g = np.array([0.1, 1.0]), np.array([0.5, -0.3]), np.array([0.2, 2.0])
    >>> out = rotate_euler_yxy(c, a, b, g)
    >>> R = euler_yxy_matrix(a, b, g)
    >>> out.shape, all(np.allclose(out[i], rotate(c[i], R[i])) for i in range(2))
    ((2, 9), True)
    """
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim not in (2, 3):
        raise ValueError(f"coeffs: expected shape (N, order**2) or (N, order**2, C), got {c.shape}")
    _, order = check_coeffs(c[0], "coeffs")
    n = c.shape[0]
    angles = []
    for name, a in (("alpha", alpha), ("beta", beta), ("gamma", gamma)):
        a = np.broadcast_to(np.asarray(a, dtype=np.float64), (n,))
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: contains NaN or Inf")
        angles.append(a)
    alpha, beta, gamma = angles
    flat = c.reshape(n, order * order, -1)
    turns_a, turns_b, turns_g = (_turns(x, order) for x in (alpha, beta, gamma))
    sparse = _q_terms(order)
    if sparse is not None:
        # Rows first (order**2, N, C): every step below is elementwise on contiguous rows, with Q's few
        # non-zero terms written out: the same bytes as the dense path below (see _q_terms), in fewer passes.
        qt, qq = sparse
        x = np.ascontiguousarray(flat.transpose(1, 0, 2))
        x = _rotate_y_rows(x, turns_g, order)
        x = _mix_rows(x, qt)  # Q^T
        x = _rotate_y_rows(x, turns_b, order)
        x = _mix_rows(x, qq)  # Q
        x = _rotate_y_rows(x, turns_a, order)
        return np.ascontiguousarray(x.transpose(1, 0, 2)).reshape(c.shape)
    q = _q_matrix(order)

    def turn(v: FloatArray, turns: list[tuple[FloatArray, FloatArray]]) -> FloatArray:
        return np.ascontiguousarray(_rotate_y_rows(v.transpose(1, 0, 2), turns, order).transpose(1, 0, 2))

    out = turn(flat, turns_g)
    out = np.einsum("ji,njc->nic", q, out)  # Q^T
    out = turn(out, turns_b)
    out = np.einsum("ij,njc->nic", q, out)  # Q
    out = turn(out, turns_a)
    return out.reshape(c.shape)


def euler_yxy_matrix(alpha: npt.ArrayLike, beta: npt.ArrayLike, gamma: npt.ArrayLike) -> FloatArray:
    """Rotation matrices (N, 3, 3) of Ry(alpha) Rx(beta) Ry(gamma) for arrays of angles (radians).

    Examples
    --------
    With beta = 0 the two turns about +Y add up.

    >>> import numpy as np
    >>> from prtkit.sh import axis_angle, euler_yxy_matrix
    >>> R = euler_yxy_matrix([0.3], [0.0], [0.4])
    >>> R.shape, bool(np.allclose(R[0], axis_angle([0, 1, 0], 0.7)))
    ((1, 3, 3), True)
    """
    a, b, g = (np.asarray(x, dtype=np.float64) for x in (alpha, beta, gamma))
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    # Ry(a) Rx(b) = [[ca, sa sb, sa cb], [0, cb, -sb], [-sa, ca sb, ca cb]] times Ry(g), written out: column 0 is
    # A0 cg - A2 sg, column 1 A1, column 2 A0 sg + A2 cg, each product rounded, then the add.  Not the stacked
    # matmul, whose 3 x 3 BLAS products fuse multiply-adds by CPU (OPENBLAS_CORETYPE Haswell and Prescott gave
    # other float64 bits for 9 % of the bunny's frames); these are the non-fused bits, three times faster.
    out = np.empty(a.shape + (3, 3))
    cols = ((ca, np.zeros_like(a), -sa), (sa * sb, cb, ca * sb), (sa * cb, -sb, ca * cb))
    for i in range(3):
        out[..., i, 0] = cols[0][i] * cg - cols[2][i] * sg
        out[..., i, 1] = cols[1][i]
        out[..., i, 2] = cols[0][i] * sg + cols[2][i] * cg
    out += 0.0  # -0 to +0, as the zero-started sums of the matrix product
    return out
