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

import numpy as np

from ._checks import check_coeffs, check_order, check_rotation
from .basis import MAX_ORDER, eval_basis


def _band_blocks(r: np.ndarray, order: int) -> list[np.ndarray]:
    """Per-band blocks, list of arrays (..., 2l+1, 2l+1), for l = 0..order-1."""
    batch = r.shape[:-2]
    blocks = [np.ones(batch + (1, 1))]
    if order == 1:
        return blocks
    r1 = r  # band 1 == R in the (x, y, z) ordering of m = -1, 0, 1
    blocks.append(r1.copy())

    def R1(i, j):  # i, j in -1..1
        return r1[..., i + 1, j + 1]

    for l in range(2, order):
        prev = blocks[l - 1]

        def M(a, b, prev=prev, l=l):
            return prev[..., a + l - 1, b + l - 1]

        def P(i, a, b, l=l):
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
                val = 0.0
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


def rotation_matrix(R, order: int) -> np.ndarray:
    """Block-diagonal SH rotation matrix (..., order**2, order**2) for rotation(s) R (..., 3, 3)."""
    check_order(order, "order", MAX_ORDER)
    r = check_rotation(R, "R")
    n = order * order
    out = np.zeros(r.shape[:-2] + (n, n))
    for l, blk in enumerate(_band_blocks(r, order)):
        s = l * l
        out[..., s:s + 2 * l + 1, s:s + 2 * l + 1] = blk
    return out


def rotate(coeffs, R) -> np.ndarray:
    """Rotate coefficients (order**2,) or (order**2, C) by a single rotation R (3, 3)."""
    c, order = check_coeffs(coeffs, "coeffs")
    r = check_rotation(R, "R")
    if r.ndim != 2:
        raise ValueError(f"R: rotate() takes one 3x3 rotation, got shape {r.shape}")
    out = np.empty_like(c)
    for l, blk in enumerate(_band_blocks(r, order)):
        s = l * l
        out[s:s + 2 * l + 1] = np.tensordot(blk, c[s:s + 2 * l + 1], axes=(1, 0))
    return out


def rotate_about_up(coeffs, angle: float) -> np.ndarray:
    """Fast path: rotate by ``angle`` radians about +Y (right-handed: +Z turns toward +X).

    Only the (m, -m) pairs of each band mix: O(order**2) work instead of a
    matrix product.  Equal to ``rotate(coeffs, rotation about Y by angle)``.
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


def rotate_zonal(zonal, axis) -> np.ndarray:
    """Rotate a zonal harmonic (symmetric about +Y) so its axis points along ``axis``.

    zonal : (order,) per-band coefficients z_l of the function around +Y
    (the k = l(l+1) entries).  axis : (3,) or (N, 3) unit vectors.
    Returns (order**2,) or (N, order**2): c_lm = sqrt(4 pi / (2l+1)) z_l Y_lm(axis)
    (Sloan, Luna, Snyder 2005, "Local, Deformable Precomputed Radiance
    Transfer", eq. 4).
    """
    z = np.asarray(zonal, dtype=float)
    if z.ndim != 1 or z.size < 1:
        raise ValueError(f"zonal: expected shape (order,), got {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError("zonal: contains NaN or Inf")
    order = z.size
    check_order(order, "zonal (its length)", MAX_ORDER)
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = np.sqrt(4.0 * math.pi / (2 * l + 1)) * z[l]
    return eval_basis(axis, order) * scale
