"""The SH visibility of sphere blockers: the log of each sphere's cap summed (Ren et al. 2006, sec. 4) and the
exact product chain it approximates; the tables and exponential are :mod:`prtkit.sh.exponentiation`'s."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_order
from .basis import eval_basis
from .exponentiation import (
    FUSED_MIN_PAIRS,
    SQRT_4PI,
    _check_method,
    _product_rows,
    cap_visibility_zonal,
    exp_sh,
    log_visibility_table,
)
from .exponentiation_kernel import sphere_log_sum
from .product import MAX_PRODUCT_ORDER


def _zonal_to_sh(zonal: FloatArray, dirs: FloatArray, order: int) -> FloatArray:
    """Zonal coefficients (..., order) about unit ``dirs`` (..., 3) to SH (..., order**2) (Sloan 2005 eq. 4)."""
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = np.sqrt(4.0 * math.pi / (2 * l + 1))
    y = _fast_basis(dirs.reshape(-1, 3), order).reshape(dirs.shape[:-1] + (order * order,))
    out: FloatArray = y * (scale * zonal[..., l])
    return out


def _fast_basis(d: FloatArray, order: int) -> FloatArray:
    """The real SH of orders <= 4 at unit ``d`` (N, 3) as Cartesian polynomials (equal to eval_basis, faster).

    Written in the math frame (xm, ym, zm) = (z, x, y) of docs/conventions.md, no Condon-Shortley phase.
    Returns an (N, order**2) view of a row-major (order**2, N) array (each row written in one pass).
    """
    if order > 4:
        return eval_basis(d, order)
    xm, ym, zm = d[:, 2], d[:, 0], d[:, 1]
    out = np.empty((order * order, d.shape[0]))
    out[0] = 0.28209479177387814
    if order > 1:
        c1 = 0.4886025119029199
        out[1], out[2], out[3] = c1 * ym, c1 * zm, c1 * xm
    if order > 2:
        c2, x2, y2, z2 = 1.0925484305920792, xm * xm, ym * ym, zm * zm
        out[4], out[5], out[7] = c2 * xm * ym, c2 * ym * zm, c2 * xm * zm
        out[6], out[8] = 0.31539156525252005 * (3 * z2 - 1), 0.5462742152960396 * (x2 - y2)
    if order > 3:
        a, b, c = 0.5900435899266435, 2.890611442640554, 0.4570457994644658
        f = 5 * z2 - 1
        out[9], out[10], out[11] = a * ym * (3 * x2 - y2), b * xm * ym * zm, c * ym * f
        out[12], out[13] = 0.3731763325901154 * zm * (5 * z2 - 3), c * xm * f
        out[14], out[15] = 1.445305721320277 * zm * (x2 - y2), a * xm * (x2 - 3 * y2)
    return out.T


def _check_spheres(
    points: npt.ArrayLike, centers: npt.ArrayLike, radii: npt.ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    p = np.asarray(points, dtype=np.float64)
    c = np.asarray(centers, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points: expected shape (V, 3), got {p.shape}")
    if c.ndim != 2 or c.shape[1] != 3 or r.shape != (c.shape[0],):
        raise ValueError(f"centers, radii: expected shapes (K, 3) and (K,), got {c.shape} and {r.shape}")
    if np.any(r <= 0) or not (np.all(np.isfinite(c)) and np.all(np.isfinite(r))):
        raise ValueError("radii: must be finite and > 0")
    return p, c, r


def _sphere_geometry(
    points: npt.ArrayLike, centers: npt.ArrayLike, radii: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    p, c, r = _check_spheres(points, centers, radii)
    v = c[None, :, :] - p[:, None, :]
    d = np.linalg.norm(v, axis=2)
    dirs = v / np.maximum(d, 1e-300)[..., None]
    # A receiver inside a sphere sees the largest tabulated cap (a half sphere).
    alpha = np.arcsin(np.clip(r[None, :] / np.maximum(d, 1e-300), 0.0, 1.0))
    return dirs, alpha


def sphere_log_visibility(
    points: npt.ArrayLike, centers: npt.ArrayLike, radii: npt.ArrayLike, order: int, method: str = "ol"
) -> FloatArray:
    """Summed log-visibility (V, order**2) of K blocker spheres at V receiver points.

    points : (V, 3); centers : (K, 3); radii : (K,), in one frame (the
    directions of the result are in that frame).  Each sphere seen under
    alpha = asin(r / d) contributes the tabulated zonal log* rotated to its
    direction.  Exponentiate with :func:`exp_sh` and the same ``method``
    (each method has its own table).

    Examples
    --------
    A sphere of radius 1 at distance 2 straight above is seen under 30 degrees; one
    blocker's exponentiated log is its visibility.

    >>> import numpy as np
    >>> from prtkit.sh import exp_sh, sphere_log_visibility, sphere_visibility_product
    >>> p, c, r = np.zeros((1, 3)), np.array([[0.0, 2.0, 0.0]]), np.array([1.0])
    >>> f = sphere_log_visibility(p, c, r, 3)
    >>> f.shape
    (1, 9)
    >>> bool(np.allclose(exp_sh(f), sphere_visibility_product(p, c, r, 3), atol=1e-3))
    True
    """
    table = log_visibility_table(check_order(order, "order", MAX_PRODUCT_ORDER), _check_method(method))
    p, c, r = _check_spheres(points, centers, radii)
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = np.sqrt(4.0 * math.pi / (2 * l + 1))
    if p.shape[0] * c.shape[0] >= FUSED_MIN_PAIRS:
        step = float(table.alphas[1] - table.alphas[0])
        fused = sphere_log_sum(p, c, r, table.zonal, step, scale)
        if fused is not None:
            return fused
    out = np.zeros((p.shape[0], order * order))
    # Blockers in runs of about FUSED_MIN_PAIRS (receiver, blocker) pairs: (V, k, n^2) work arrays stay in
    # cache, and a receiver set of a few points (a small object of a big scene) takes one pass over all K
    # blockers, not K passes of Python (quadratic in the objects of a scene: prepare/shade_frame).
    run = max(1, FUSED_MIN_PAIRS // max(1, p.shape[0]))
    for k0 in range(0, c.shape[0], run):
        v = c[None, k0 : k0 + run] - p[:, None]  # (V, k, 3)
        d = np.sqrt(np.einsum("vki,vki->vk", v, v))
        dirs = v / np.maximum(d, 1e-300)[..., None]
        alpha = np.arcsin(np.minimum(r[None, k0 : k0 + run] / np.maximum(d, 1e-300), 1.0))
        basis = _fast_basis(dirs.reshape(-1, 3), order).reshape(d.shape + (order * order,))
        out += np.einsum("vkj,vkj->vj", basis, table.lookup(alpha)[..., l] * scale)
    return out


def sphere_visibility(
    points: npt.ArrayLike, centers: npt.ArrayLike, radii: npt.ArrayLike, order: int, method: str = "ol"
) -> FloatArray:
    """SH visibility (V, order**2) of K blocker spheres by exponentiation: exp*(sum_k log* g_k).

    Examples
    --------
    The DC term is the visible solid angle over sqrt(4 pi): 4 pi minus the
    cap 2 pi (1 - cos 30 deg) of a unit sphere at distance 2; band 1's y term is
    negative (the blocker is above).

    >>> import numpy as np
    >>> from prtkit.sh import sphere_visibility
    >>> g = sphere_visibility(np.zeros((1, 3)), [[0.0, 2.0, 0.0]], [1.0], 3)
    >>> visible = 4 * np.pi - 2 * np.pi * (1 - np.cos(np.pi / 6))
    >>> g.shape, bool(np.isclose(g[0, 0], visible / np.sqrt(4 * np.pi), atol=1e-3)), bool(g[0, 2] < 0)
    ((1, 9), True, True)
    """
    return exp_sh(sphere_log_visibility(points, centers, radii, order, method), method)


def sphere_visibility_product(
    points: npt.ArrayLike, centers: npt.ArrayLike, radii: npt.ArrayLike, order: int
) -> FloatArray:
    """Reference: the visibility (V, order**2) as the chain of triple products of each sphere's exact visibility.

    Examples
    --------
    Two far-apart small spheres each hide their cap; the DC term of the product
    is the visible solid angle (the caps do not overlap) over sqrt(4 pi), up to
    the truncation of the product at order 4.

    >>> import numpy as np
    >>> from prtkit.sh import sphere_visibility_product
    >>> c = np.array([[0.0, 2.0, 0.0], [0.0, -2.0, 0.0]])
    >>> g = sphere_visibility_product(np.zeros((1, 3)), c, [1.0, 1.0], 4)
    >>> visible = 4 * np.pi - 2 * 2 * np.pi * (1 - np.cos(np.pi / 6))
    >>> g.shape, bool(abs(g[0, 0] - visible / np.sqrt(4 * np.pi)) < 0.05)
    ((1, 16), True)
    >>> bool(np.isclose(g[0, 2], 0))  # symmetric above and below: no net band-1 y term
    True
    """
    order = check_order(order, "order", MAX_PRODUCT_ORDER)
    dirs, alpha = _sphere_geometry(points, centers, radii)
    out = np.zeros((dirs.shape[0], order * order))
    out[:, 0] = SQRT_4PI
    for k in range(dirs.shape[1]):
        g = _zonal_to_sh(cap_visibility_zonal(alpha[:, k], order), dirs[:, k], order)
        out = g if k == 0 else _product_rows(out, g, order)
    return out


__all__ = ["sphere_log_visibility", "sphere_visibility", "sphere_visibility_product"]
