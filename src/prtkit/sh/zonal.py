"""Zonal-harmonic (ZH) lobes: their SH coefficients and their least-squares coefficients for given axes.

A lobe is a function symmetric about a unit axis a, stored as one
coefficient z_l per band (its expansion about +Y, the convention of
:func:`prtkit.sh.rotate_zonal`).  Pointed along a, its SH coefficients are

    f_lm = sqrt(4 pi / (2l + 1)) z_l Y_lm(a)                      (1)

(Sloan, Luna & Snyder 2005, "Local, Deformable Precomputed Radiance
Transfer", eq. 4; prtkit's real basis, +Y polar axis, no Condon-Shortley
phase, docs/conventions.md).  Rotating a lobe is re-evaluating Y_lm at the
rotated axis: O(order**2) per lobe instead of the O(order**3) of a full SH
rotation.

Shapes used throughout (V vertices, N lobes, C colour channels, n = order):

* SH vectors ``f``: (V, n**2, C)
* axes: (V, N, 3) unit vectors
* lobe coefficients ``z``: (V, N, n, C)

The fitting of axes (L-BFGS from good starts) is in :mod:`prtkit.sh.zonal_fit`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_order, order_of
from .basis import MAX_ORDER, bands, eval_basis

#: Relative Tikhonov weight of the per-band least squares (keeps nearly equal axes from blowing up the z_l).
RIDGE = 1e-9


def band_scale(order: int) -> FloatArray:
    """sqrt(4 pi / (2l + 1)) for l = 0 .. order-1, shape (order,): the factor of eq. (1).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import band_scale
    >>> bool(np.allclose(band_scale(3), np.sqrt(4 * np.pi / np.array([1, 3, 5]))))
    True
    """
    check_order(order, "order", MAX_ORDER)
    l = np.arange(order)
    return np.sqrt(4.0 * math.pi / (2 * l + 1))


def unit_axes(axes: npt.ArrayLike, name: str = "axes") -> FloatArray:
    """``axes`` (..., 3) as float64 unit vectors; ValueError on a zero, NaN or Inf axis.

    Examples
    --------
    >>> from prtkit.sh.zonal import unit_axes
    >>> unit_axes([[3.0, 0.0, 4.0]]).tolist()
    [[0.6, 0.0, 0.8]]
    >>> unit_axes([0.0, 0.0, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: axes: contains a zero vector
    """
    a = np.asarray(axes, dtype=np.float64)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise ValueError(f"{name}: contains a zero vector")
    out: FloatArray = a / n
    return out


def eval_axes(axes: FloatArray, order: int) -> FloatArray:
    """Y_k at every axis (..., 3) -> (..., order**2) (axes renormalised first).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import eval_basis
    >>> from prtkit.sh.zonal import eval_axes
    >>> y = eval_axes(np.array([[[0.0, 2.0, 0.0], [3.0, 0.0, 4.0]]]), 2)  # (1, 2, 3) axes
    >>> y.shape, bool(np.allclose(y[0, 1], eval_basis([0.6, 0.0, 0.8], 2)))
    ((1, 2, 4), True)
    """
    a = unit_axes(axes)
    return eval_basis(a.reshape(-1, 3), order).reshape(a.shape[:-1] + (order * order,))


def zh_to_sh(axes: npt.ArrayLike, coeffs: npt.ArrayLike) -> FloatArray:
    """SH coefficients of a sum of lobes, eq. (1) summed over the lobes.

    Parameters
    ----------
    axes : (..., N, 3) unit axes.
    coeffs : (..., N, order) or (..., N, order, C) per-band coefficients z_l of each lobe.

    Returns
    -------
    (..., order**2) or (..., order**2, C) float64.

    Examples
    --------
    A lobe along +Y has only zonal terms, and there f_l0 = z_l (eq. 1 with
    Y_l0(+Y) = sqrt((2l+1) / (4 pi))).  Two lobes add.

    >>> import numpy as np
    >>> from prtkit.sh import zh_to_sh
    >>> f = zh_to_sh([[0.0, 1.0, 0.0]], [[1.0, 0.5, 0.25]])
    >>> f.shape, np.round(f[[0, 2, 6]], 12).tolist(), bool(np.allclose(np.delete(f, [0, 2, 6]), 0))
    ((9,), [1.0, 0.5, 0.25], True)
    >>> two = zh_to_sh([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], [[1.0, 0.5, 0.0], [0.0, 0.5, 0.0]])
    >>> np.round(two[:4], 12).tolist()
    [1.0, 0.5, 0.5, 0.0]
    """
    return _zh_to_sh(np.asarray(axes, dtype=np.float64), coeffs)


def _zh_to_sh(a: FloatArray, coeffs: npt.ArrayLike, y: FloatArray | None = None) -> FloatArray:
    z = np.asarray(coeffs, dtype=np.float64)
    single = z.ndim == a.ndim
    if single:
        z = z[..., None]
    if z.ndim != a.ndim + 1 or z.shape[:-2] != a.shape[:-1]:
        raise ValueError(f"coeffs: shape {np.shape(coeffs)} does not match axes {a.shape} (..., N, order[, C])")
    if not np.all(np.isfinite(z)):
        raise ValueError("coeffs: contains NaN or Inf")
    order = z.shape[-2]
    if y is None:
        y = eval_axes(a, order)  # (..., N, n2)
    zk = z[..., bands(order), :] * band_scale(order)[bands(order)][:, None]  # (..., N, n2, C)
    out: FloatArray = np.einsum("...ik,...ikc->...kc", y, zk)
    return out[..., 0] if single else out


def single_lobe_coeffs(f: npt.ArrayLike, axis: npt.ArrayLike) -> FloatArray:
    """Optimal coefficients of one lobe along ``axis`` for SH vectors ``f``: the closed form.

    Band by band, the least-squares z_l of eq. (1) is
    z_l = sqrt(4 pi / (2l+1)) sum_m f_lm Y_lm(a), because sum_m Y_lm(a)^2 = (2l+1) / (4 pi)
    (Sloan et al. 2005, section 4.1).  f : (V, order**2, C); axis : (V, 3).
    Returns (V, order, C).

    Examples
    --------
    The closed form recovers the coefficients of a lobe along the same axis.

    >>> import numpy as np
    >>> from prtkit.sh import single_lobe_coeffs, zh_to_sh
    >>> a = np.array([[0.6, 0.0, 0.8]])
    >>> f = zh_to_sh(a[:, None], np.array([[[[1.0], [0.5], [0.25]]]]))  # (V=1, 9, C=1)
    >>> z = single_lobe_coeffs(f, a)
    >>> z.shape, np.round(z[0, :, 0], 12).tolist()
    ((1, 3, 1), [1.0, 0.5, 0.25])
    """
    fa = np.asarray(f, dtype=np.float64)
    order = order_of(fa.shape[1])
    y = eval_axes(np.asarray(axis, dtype=np.float64), order)  # (V, n2)
    z = np.einsum("vk,vkc,kl->vlc", y, fa, band_sum(order))
    out: FloatArray = z * band_scale(order)[None, :, None]
    return out


def band_sum(order: int) -> FloatArray:
    """Indicator matrix (order**2, order): entry (k, l) is 1 where coefficient k is in band l.

    Examples
    --------
    >>> from prtkit.sh.zonal import band_sum
    >>> s = band_sum(3)
    >>> s.shape, s.sum(0).tolist()  # 2l+1 coefficients per band
    ((9, 3), [1.0, 3.0, 5.0])
    """
    s: FloatArray = (bands(order)[:, None] == np.arange(order)[None, :]).astype(np.float64)
    return s


def band1_axis(f: npt.ArrayLike, fallback: npt.ArrayLike) -> FloatArray:
    """Starting axis of a single lobe: the direction of f's band-1 part (it is proportional to (x, y, z)).

    With several channels, the dominant direction of the (3, C) band-1 block
    (its leading left singular vector), signed so that it points where the
    channel sum of band 1 is positive.  ``fallback`` (V, 3) where band 1 is
    zero.  f : (V, order**2, C) with order >= 2.  Returns (V, 3) unit axes.

    Examples
    --------
    Band 1 (0.3, 0, 0.4) points along (0.6, 0, 0.8); a zero band 1 takes the fallback.

    >>> import numpy as np
    >>> from prtkit.sh.zonal import band1_axis
    >>> f = np.zeros((2, 4, 1))
    >>> f[0, 1:4, 0] = [0.3, 0.0, 0.4]
    >>> bool(np.allclose(band1_axis(f, [0.0, 1.0, 0.0]), [[0.6, 0.0, 0.8], [0.0, 1.0, 0.0]]))
    True
    """
    fa = np.asarray(f, dtype=np.float64)
    b = fa[:, 1:4, :]  # (V, 3, C), rows (x, y, z)
    w, vecs = np.linalg.eigh(np.einsum("vic,vjc->vij", b, b))
    d = vecs[:, :, -1]
    s = np.sign(np.einsum("vi,vi->v", d, b.sum(2)))
    d = d * np.where(s == 0, 1.0, s)[:, None]
    fb = unit_axes(np.broadcast_to(np.asarray(fallback, dtype=np.float64), d.shape), "fallback")
    tiny = w[:, -1] <= 1e-24 * (1.0 + np.einsum("vkc,vkc->v", fa, fa))
    return np.where(tiny[:, None], fb, d)


def solve_coeffs(f: npt.ArrayLike, axes: npt.ArrayLike, y: FloatArray | None = None) -> FloatArray:
    """Least-squares lobe coefficients for fixed axes, band by band (Sloan et al. 2005, section 4.2).

    Band 0 is the same constant for every lobe, so it is given wholly to the
    first lobe (z_0 = f_00 there, 0 elsewhere): the fit is unchanged and the
    coefficients are unique.  Bands l >= 1 solve the (2l+1) x N normal
    equations with a tiny ridge (``RIDGE`` times their mean diagonal), which
    gives the minimum-norm answer where 2l+1 < N or axes coincide.

    f : (V, order**2, C); axes : (V, N, 3); y : Y_k at the axes (V, N, order**2) when already known.
    Returns z (V, N, order, C).

    Examples
    --------
    Two lobes at known axes are recovered exactly (the DC term goes to the first lobe).

    >>> import numpy as np
    >>> from prtkit.sh import solve_coeffs, zh_to_sh
    >>> from prtkit.sh.zonal import residual
    >>> axes = np.array([[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]])  # (V=1, N=2, 3)
    >>> z = np.array([[[[1.0], [0.5], [0.3]], [[0.0], [0.2], [-0.4]]]])  # (1, 2, 3, 1)
    >>> f = zh_to_sh(axes, z)
    >>> fit = solve_coeffs(f, axes)
    >>> fit.shape, bool(np.allclose(fit, z)), bool(residual(f, axes, fit)[0] < 1e-12)
    ((1, 2, 3, 1), True, True)
    """
    fa = np.asarray(f, dtype=np.float64)
    a = unit_axes(axes)
    v, n2, c = fa.shape
    order = order_of(n2)
    n_lobes = a.shape[1]
    if y is None:
        y = eval_axes(a, order)  # (V, N, n2)
    scale = band_scale(order)
    z = np.zeros((v, n_lobes, order, c))
    z[:, 0, 0, :] = fa[:, 0, :]
    eye = np.eye(n_lobes)
    for l in range(1, order):
        s = slice(l * l, (l + 1) * (l + 1))
        A = y[:, :, s] * scale[l]  # (V, N, 2l+1): row i is lobe i's column
        G = np.einsum("vim,vjm->vij", A, A)
        diag = np.trace(G, axis1=1, axis2=2)[:, None, None] / n_lobes
        G = G + (RIDGE * diag + 1e-300) * eye
        rhs = np.einsum("vim,vmc->vic", A, fa[:, s, :])
        z[:, :, l, :] = np.linalg.solve(G, rhs)
    return z


def residual(f: npt.ArrayLike, axes: npt.ArrayLike, coeffs: npt.ArrayLike) -> FloatArray:
    """Squared L2 error per vertex, sum over k and channels of (f - zh_to_sh(axes, coeffs))**2, shape (V,).

    By orthonormality this is the squared error of the functions over the sphere.

    Examples
    --------
    The error of zero lobes is the squared norm of f (orthonormality).

    >>> import numpy as np
    >>> from prtkit.sh.zonal import residual
    >>> f = np.array([[[1.0], [2.0], [0.0], [2.0]]])  # (V=1, 4, C=1)
    >>> residual(f, [[[0.0, 1.0, 0.0]]], np.zeros((1, 1, 2, 1))).tolist()
    [9.0]
    """
    fa = np.asarray(f, dtype=np.float64)
    d = fa - zh_to_sh(axes, coeffs)
    out: FloatArray = np.einsum("vkc,vkc->v", d, d)
    return out
