"""Zonal convolution (Funk-Hecke) and windowing.

A rotationally symmetric kernel k(w . n) acts on an SH function band by band:
(k * f)_lm = a_l f_lm with the Funk-Hecke factor

    a_l = 2 pi * integral_{-1}^{1} k(t) P_l(t) dt

(Ramamoorthi & Hanrahan 2001, "An Efficient Representation for Irradiance
Environment Maps", eq. 7-9; Sloan, "Stupid SH Tricks", section 3).  Kernels
here are given by these factors, an array (order,).  The relation to the
kernel's own zonal SH coefficients z_l is a_l = sqrt(4 pi / (2l+1)) z_l.

Irradiance: E = clamped_cosine(order) applied to radiance L; with albedo rho a
diffuse surface's exit radiance is rho / pi * E.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_order
from .basis import MAX_ORDER

_MAX_KERNEL_ORDER = 256


def clamped_cosine(order: int) -> FloatArray:
    """Funk-Hecke factors A_l of max(cos, 0): A0 = pi, A1 = 2pi/3, A2 = pi/4, odd l > 1 are 0.

    Closed form (Ramamoorthi & Hanrahan 2001, eq. 8), evaluated in log space:
    A_l = 2 pi (-1)^(l/2-1) / ((l+2)(l-1)) * l! / (2^l ((l/2)!)^2) for even l.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import clamped_cosine
    >>> a = clamped_cosine(5)
    >>> bool(np.allclose(a, [np.pi, 2 * np.pi / 3, np.pi / 4, 0.0, -np.pi / 24]))
    True
    """
    order = check_order(order, "order", _MAX_KERNEL_ORDER)
    a = np.zeros(order)
    a[0] = math.pi
    if order > 1:
        a[1] = 2.0 * math.pi / 3.0
    for l in range(2, order, 2):
        log_ratio = math.lgamma(l + 1) - l * math.log(2.0) - 2.0 * math.lgamma(l // 2 + 1)
        sign = -1.0 if (l // 2 - 1) % 2 else 1.0
        a[l] = sign * 2.0 * math.pi / ((l + 2) * (l - 1)) * math.exp(log_ratio)
    return a


def funk_hecke(
    profile: Callable[[FloatArray], npt.ArrayLike],
    order: int,
    *,
    support: tuple[float, float] = (-1.0, 1.0),
    n_points: int = 512,
) -> FloatArray:
    """Funk-Hecke factors of a kernel given as a function k(t) of t = cos(angle).

    ``support`` bounds where k is non-zero (put kinks at its ends, e.g.
    (0, 1) for clamped lobes); Gauss-Legendre with ``n_points`` nodes there.

    Examples
    --------
    The clamped cosine given as a profile matches its closed form (8 nodes on
    its support integrate t P_l(t) exactly for these bands).

    >>> import numpy as np
    >>> from prtkit.sh import clamped_cosine, funk_hecke
    >>> a = funk_hecke(lambda t: t, 3, support=(0.0, 1.0), n_points=8)
    >>> bool(np.allclose(a, clamped_cosine(3)))
    True
    """
    order = check_order(order, "order", _MAX_KERNEL_ORDER)
    lo, hi = float(support[0]), float(support[1])
    if not (-1.0 <= lo < hi <= 1.0):
        raise ValueError(f"support: expected -1 <= lo < hi <= 1, got {support!r}")
    x, w = np.polynomial.legendre.leggauss(int(n_points))
    t = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    w = w * 0.5 * (hi - lo)
    k = np.asarray(profile(t), dtype=np.float64)
    if k.shape != t.shape or not np.all(np.isfinite(k)):
        raise ValueError("profile: must return finite values of the same shape as its input")
    p = np.polynomial.legendre.legvander(t, order - 1)  # (n, order) P_l(t)
    return 2.0 * math.pi * (p.T @ (w * k))


def phong(order: int, exponent: float) -> FloatArray:
    """Funk-Hecke factors of the normalised Phong lobe (n+1)/(2 pi) max(cos, 0)^n.

    a_0 = 1 (the lobe integrates to one), so convolving radiance with it gives
    the lobe-weighted average radiance.  Exact for integer exponents
    (Gauss-Legendre with enough nodes for the polynomial degree).

    Examples
    --------
    The normalised lobe integrates to one (a_0 = 1); exponent 1 is max(cos, 0) / pi,
    so its factors are the clamped cosine's (pi, 2 pi / 3, pi / 4) divided by pi.

    >>> import numpy as np
    >>> from prtkit.sh import phong
    >>> np.round(phong(3, 1.0), 4).tolist()
    [1.0, 0.6667, 0.25]
    """
    order = check_order(order, "order", _MAX_KERNEL_ORDER)
    if not np.isfinite(exponent) or exponent < 0:
        raise ValueError(f"exponent: must be finite and >= 0, got {exponent!r}")
    n = float(exponent)
    npts = int(math.ceil((n + order) / 2.0)) + 2 if n == int(n) else 2048
    return funk_hecke(lambda t: (n + 1.0) / (2.0 * math.pi) * t**n, order, support=(0.0, 1.0), n_points=npts)


def window(order: int, kind: str = "hanning", width: float | None = None) -> FloatArray:
    """Per-band window factors (order,) against ringing.

    kind "hanning": w_l = (1 + cos(pi l / width)) / 2 for l <= width, else 0.
    kind "lanczos": w_l = sinc(l / width) = sin(pi l / width) / (pi l / width).
    kind "none":    all ones.
    ``width`` defaults to ``order`` (Sloan, "Stupid SH Tricks", section 4).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import window
    >>> np.round(window(3, "hanning", width=2), 4).tolist()  # (1 + cos(pi l / 2)) / 2
    [1.0, 0.5, 0.0]
    >>> window(3, "none").tolist()
    [1.0, 1.0, 1.0]
    """
    order = check_order(order, "order", _MAX_KERNEL_ORDER)
    w = float(order if width is None else width)
    if not np.isfinite(w) or w <= 0:
        raise ValueError(f"width: must be > 0, got {width!r}")
    l = np.arange(order, dtype=np.float64)
    if kind == "hanning":
        return np.where(l <= w, 0.5 * (1.0 + np.cos(math.pi * l / w)), 0.0)
    if kind == "lanczos":
        return np.sinc(l / w)
    if kind == "none":
        return np.ones(order)
    raise ValueError(f"kind: unknown window {kind!r} (expected hanning, lanczos or none)")


def convolve(coeffs: npt.ArrayLike, factors: npt.ArrayLike) -> FloatArray:
    """Apply per-band factors (order,) to coefficients (order**2,) or (order**2, C).

    Examples
    --------
    Each band is scaled by its factor: the DC term by a_0, band 1 by a_1.

    >>> import numpy as np
    >>> from prtkit.sh import convolve
    >>> convolve(np.ones(4), [2.0, 0.5]).tolist()
    [2.0, 0.5, 0.5, 0.5]
    >>> convolve(np.ones((4, 3)), [1.0, 0.0]).shape
    (4, 3)
    """
    c, order = check_coeffs(coeffs, "coeffs")
    f = np.asarray(factors, dtype=np.float64)
    if f.ndim != 1 or f.size < order:
        raise ValueError(f"factors: expected shape (>= {order},), got {f.shape}")
    if not np.all(np.isfinite(f)):
        raise ValueError("factors: contains NaN or Inf")
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = f[l]
    return c * scale.reshape((-1,) + (1,) * (c.ndim - 1))


def zonal_from_factors(factors: npt.ArrayLike) -> FloatArray:
    """Kernel zonal coefficients z_l = a_l sqrt((2l+1) / (4 pi)) from Funk-Hecke factors.

    Examples
    --------
    a_0 = pi for the clamped cosine, so its z_0 = pi / sqrt(4 pi) = sqrt(pi) / 2.

    >>> import numpy as np
    >>> from prtkit.sh import clamped_cosine, zonal_from_factors
    >>> z = zonal_from_factors(clamped_cosine(2))
    >>> bool(np.isclose(z[0], np.sqrt(np.pi) / 2)), bool(np.isclose(z[1], np.sqrt(np.pi / 3)))
    (True, True)
    """
    f = np.asarray(factors, dtype=np.float64)
    l = np.arange(f.size)
    return f * np.sqrt((2 * l + 1) / (4.0 * math.pi))


def factors_from_zonal(zonal: npt.ArrayLike) -> FloatArray:
    """Inverse of :func:`zonal_from_factors`.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import clamped_cosine, factors_from_zonal, zonal_from_factors
    >>> a = clamped_cosine(4)
    >>> bool(np.allclose(factors_from_zonal(zonal_from_factors(a)), a))  # round trip
    True
    """
    z = np.asarray(zonal, dtype=np.float64)
    l = np.arange(z.size)
    return z * np.sqrt(4.0 * math.pi / (2 * l + 1))


__all__ = [
    "clamped_cosine",
    "funk_hecke",
    "phong",
    "window",
    "convolve",
    "zonal_from_factors",
    "factors_from_zonal",
    "MAX_ORDER",
]
