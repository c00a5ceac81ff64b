"""SH exponentiation: products of many visibilities as one exp of a sum of logs.

Ren, Wang, Snyder, Zhou, Guo, Shum 2006, "Real-time soft shadows in dynamic
scenes using spherical harmonic exponentiation" (SIGGRAPH 2006).  The
visibility at a receiver point of a set of blockers is the product of the
blockers' visibilities, g = prod_k g_k.  In the log domain the product is a
sum, so with a per-blocker "SH log" f_k = log*(g_k)

    g  ~  exp*( sum_k f_k )

costs one sum and one SH exponential instead of a chain of k-1 triple
products (``prtkit.sh.product``).

``exp*`` (section 4 of the paper) first isolates the DC term, since the
constant part of f is a plain scalar factor:

    exp*(f) = exp(f_0 / sqrt(4 pi)) exp*(f^)      f^ = f with f_0 set to 0

* **OL (optimal linear)**: exp*(f^) ~ a(s) 1 + b(s) f^ with s = ||f^|| and
  1 = (sqrt(4 pi), 0, ...) the SH of the constant one.  a and b are the best
  line through exp(x) over the values the function takes.  prtkit models the
  values of a DC-free function of norm s as uniform on [-h, h] with the
  same RMS, h = sqrt(3) s / sqrt(4 pi), which gives in closed form

      a = sinh(h) / h,      b = 3 (h cosh h - sinh h) / h^3

  (the least-squares line of e^x on [-h, h]).  Ren et al. fit their a, b
  tables to sampled functions instead; the uniform model is prtkit's
  documented choice, and its error is measured in tests/sh/test_sh_exponentiation.py
  and benchmarks/bench_dynamic.py.
* **HYB (hybrid)**: scaling and squaring: exp*(f^) = (exp*_OL(f^ / 2^q))^(2^q)
  with q the smallest integer making ||f^ / 2^q|| <= ``HYBRID_NORM``; the q
  squarings are SH triple products; q is blended with q + 1 by the fraction
  of log2(||f^|| / HYBRID_NORM) so that the map is continuous.  Slower than OL, more accurate when the
  summed log is large (many blockers).

``log*`` of one blocker sphere (section 5) is tabulated over its angular
radius alpha: the visibility of a sphere seen under alpha is one minus a cap
indicator, zonal about the direction to the sphere; its per-band zonal
coefficients are projected exactly (polynomial antiderivatives of P_l), and
log* is defined as the inverse of the OL map on the zonal function, so
exp*_OL(log*(g)) = g for one blocker exactly (a 1-D solve for s).  The
hybrid method has its own table, the approximate inverse of the hybrid map
(a damped fixed point; the hybrid map cannot reproduce a large cap exactly,
about 5 % relative L2 at order 4 for alpha > 1 rad).  The table is rotated
to the sphere's direction by evaluating Y_lm there
(:func:`prtkit.sh.rotate_zonal`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_order, order_of
from .product import MAX_PRODUCT_ORDER, gaunt_tensor

SQRT_4PI = math.sqrt(4.0 * math.pi)
#: Scaling-and-squaring target norm of the hybrid method.
HYBRID_NORM = 0.5
#: Angular radii in the log-visibility table (0 .. pi/2).
TABLE_SIZE = 256
#: Fixed-point steps that fit the hybrid table.
HYBRID_ITERATIONS = 40
METHODS = ("ol", "hybrid")
#: From this many (receiver, sphere) pairs the summed log-visibility runs in the fused numba kernel
#: (prtkit.sh.exponentiation_kernel); below it, or without numba, in numpy (the first call compiles).
FUSED_MIN_PAIRS = 1 << 14


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    return method


def cap_visibility_zonal(alpha: npt.ArrayLike, order: int) -> FloatArray:
    """Zonal coefficients (..., order) of the visibility of a cap-shaped blocker.

    The blocker covers the directions within angle ``alpha`` (radians, 0..pi)
    of +Y; the visibility is 1 outside and 0 inside, so
    z_l = sqrt(4 pi) delta_l0 - 2 pi N_l integral_{cos alpha}^1 P_l(t) dt
    with N_l = sqrt((2l+1) / (4 pi)); the integrals are exact (antiderivatives
    of the Legendre polynomials).  Point it with :func:`prtkit.sh.rotate_zonal`.

    Examples
    --------
    No blocker (alpha = 0) is the constant 1, z = (sqrt(4 pi), 0, ...); a
    hemisphere blocker (alpha = pi / 2) leaves half the sphere visible.

    >>> import numpy as np
    >>> from prtkit.sh.exponentiation import cap_visibility_zonal
    >>> z = cap_visibility_zonal([0.0, np.pi / 2, np.pi], 3)
    >>> z.shape
    (3, 3)
    >>> bool(np.allclose(z[0], [np.sqrt(4 * np.pi), 0, 0])), bool(np.isclose(z[1, 0], np.sqrt(np.pi)))
    (True, True)
    >>> bool(np.allclose(z[2], 0))  # a blocker covering everything
    True
    """
    check_order(order, "order")
    c = np.cos(np.asarray(alpha, dtype=np.float64))
    out = np.empty(c.shape + (order,))
    for l in range(order):
        anti = np.polynomial.legendre.Legendre.basis(l).integ()
        area = anti(1.0) - anti(c)
        out[..., l] = -2.0 * math.pi * math.sqrt((2 * l + 1) / (4.0 * math.pi)) * area
    out[..., 0] += SQRT_4PI
    return out


def ol_coefficients(s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The OL factors a(s), b(s) for a DC-free SH vector of norm ``s`` (module docstring).

    Examples
    --------
    The line through e^x on [-h, h] tends to a = b = 1 as the function shrinks to 0.

    >>> import numpy as np
    >>> from prtkit.sh.exponentiation import ol_coefficients
    >>> a, b = ol_coefficients([0.0, 1.0])
    >>> np.round(a, 4).tolist(), np.round(b, 4).tolist()
    ([1.0, 1.0403], [1.0, 1.0241])
    >>> h = np.sqrt(3) / np.sqrt(4 * np.pi)  # s = 1
    >>> bool(np.isclose(a[1], np.sinh(h) / h)), bool(np.isclose(b[1], 3 * (h * np.cosh(h) - np.sinh(h)) / h**3))
    (True, True)
    """
    h = np.sqrt(3.0) * np.asarray(s, dtype=np.float64) / SQRT_4PI
    small = h < 1e-3
    hs = np.where(small, 1.0, h)
    a = np.where(small, 1.0 + h * h / 6.0, np.sinh(hs) / hs)
    b = np.where(small, 1.0 + h * h / 10.0, 3.0 * (hs * np.cosh(hs) - np.sinh(hs)) / hs**3)
    return a, b


def _log_a_and_ratio(s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """log a(s) and b(s) / a(s), computed without overflow for any s (a grows like e^h)."""
    h = np.sqrt(3.0) * s / SQRT_4PI
    small = h < 1e-3
    hs = np.where(small, 1.0, h)
    # log(sinh h / h) = h - log(2h) + log(1 - e^{-2h}); b / a = 3 (coth h - 1/h) / h.
    log_a = np.where(small, h * h / 6.0, hs - np.log(2.0 * hs) + np.log1p(-np.exp(-2.0 * hs)))
    ratio = np.where(small, 1.0 - h * h / 15.0, 3.0 * (1.0 / np.tanh(hs) - 1.0 / hs) / hs)
    return log_a, ratio


def _split(f: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    fh = f.copy()
    fh[..., 0] = 0.0
    return f[..., 0] / SQRT_4PI, fh, np.linalg.norm(fh, axis=-1)


def _ol(fh: FloatArray, s: FloatArray, log_scale: FloatArray | float = 0.0) -> FloatArray:
    """exp(log_scale) (a 1 + b f^), with a and b folded into the exponent so nothing overflows."""
    log_a, ratio = _log_a_and_ratio(s)
    out = ratio[..., None] * fh
    out[..., 0] += SQRT_4PI
    out *= np.exp(log_scale + log_a)[..., None]
    return out


def _square(g: FloatArray, order: int) -> FloatArray:
    return _product_rows(g, g, order)


def _scaled_squared(fh: FloatArray, s: FloatArray, q: FloatArray, order: int) -> tuple[FloatArray, FloatArray]:
    """(g, log_g): OL(f^ / 2^q) squared q times equals exp(log_g) g, with |g| = 1 (no overflow)."""
    g = _ol(fh / (2.0**q)[:, None], s / 2.0**q)
    log_g = np.zeros(len(g))
    for j in range(1, int(q.max(initial=0)) + 1):
        rows = q >= j
        sq = _square(g[rows], order)
        norm = np.maximum(np.linalg.norm(sq, axis=1), 1e-300)
        g[rows] = sq / norm[:, None]
        log_g[rows] = 2.0 * log_g[rows] + np.log(norm)
    return g, log_g


def _hybrid(fh: FloatArray, s: FloatArray, order: int, dc: FloatArray) -> FloatArray:
    # t = log2(s / HYBRID_NORM): q = floor(t) squarings, blended with q + 1 by the fraction of t so
    # that the result is continuous in f (a hard switch of q would jump, and log* could not be
    # inverted through it).  The DC factor exp(dc) joins the log of each term before exponentiating.
    t = np.log2(np.maximum(s, 1e-300) / HYBRID_NORM)
    q = np.clip(np.floor(t), 0, 60).astype(int)
    w = np.clip(t - q, 0.0, 1.0)
    lo, log_lo = _scaled_squared(fh, s, q, order)
    out = lo * np.exp(dc + log_lo)[:, None]
    big = w > 0
    if big.any():
        hi, log_hi = _scaled_squared(fh[big], s[big], q[big] + 1, order)
        wb = w[big][:, None]
        out[big] = (1.0 - wb) * out[big] + wb * hi * np.exp(dc[big] + log_hi)[:, None]
    return out


def exp_sh(f: npt.ArrayLike, method: str = "ol") -> FloatArray:
    """SH exponential exp*(f) of SH vectors ``f`` (..., order**2), Ren et al. 2006 section 4.

    method: ``"ol"`` (DC isolation + optimal linear) or ``"hybrid"`` (DC
    isolation + scaling and squaring with OL at the bottom).  Returns the
    same shape; the result approximates the projection of exp(f(w)).

    Examples
    --------
    A constant log(2) (c_0 = sqrt(4 pi) log 2) exponentiates exactly to the constant 2.

    >>> import numpy as np
    >>> from prtkit.sh import exp_sh
    >>> f = np.zeros(9)
    >>> f[0] = np.sqrt(4 * np.pi) * np.log(2.0)
    >>> g = exp_sh(f)
    >>> g.shape, bool(np.isclose(g[0], 2 * np.sqrt(4 * np.pi))), bool(np.allclose(g[1:], 0))
    ((9,), True, True)
    >>> bool(np.allclose(exp_sh(f, "hybrid"), g))
    True
    """
    _check_method(method)
    arr = np.asarray(f, dtype=np.float64)
    n2 = arr.shape[-1]
    try:
        order = order_of(n2)
    except ValueError:
        raise ValueError(f"f: last axis {n2} is not order**2") from None
    flat = arr.reshape(-1, n2)
    dc, fh, s = _split(flat)
    if method == "ol":
        return _ol(fh, s, dc).reshape(arr.shape)
    check_order(order, "order", MAX_PRODUCT_ORDER)
    return _hybrid(fh, s, order, dc).reshape(arr.shape)


def _log_zonal_ol(vis: FloatArray) -> FloatArray:
    """Invert the OL map on zonal vectors (A, order): f with exp*_OL(f) = vis."""
    g0 = vis[:, 0]
    rest = np.linalg.norm(vis[:, 1:], axis=1)
    rho = rest / np.maximum(g0, 1e-300)
    # b s / (a sqrt(4 pi)) = sqrt(3) (coth h - 1/h): increasing in h, below sqrt(3).
    if np.any(rho >= math.sqrt(3.0) * 0.999):
        raise ValueError("log-visibility: a blocker's visibility is outside the OL range (order too low?)")
    lo = np.zeros_like(rho)
    hi = np.full_like(rho, 1.0)
    while True:
        a, b = ol_coefficients(hi * SQRT_4PI / math.sqrt(3.0))
        bad = b * hi / math.sqrt(3.0) / a < rho
        if not bad.any():
            break
        hi = np.where(bad, hi * 2.0, hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        a, b = ol_coefficients(mid * SQRT_4PI / math.sqrt(3.0))
        up = b * mid / math.sqrt(3.0) / a < rho
        lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
    s = 0.5 * (lo + hi) * SQRT_4PI / math.sqrt(3.0)
    a, b = ol_coefficients(s)
    out = np.zeros_like(vis)
    out[:, 0] = SQRT_4PI * np.log(g0 / (a * SQRT_4PI))
    nz = rest > 0
    out[nz, 1:] = vis[nz, 1:] * (s[nz] / rest[nz])[:, None]
    return out


@dataclass(frozen=True)
class LogVisibilityTable:
    """log* of a blocker sphere's visibility, zonal about +Y, over its angular radius.

    alphas : (A,) radians 0..pi/2, evenly spaced; zonal : (A, order) per-band
    coefficients (the k = l(l+1) entries of the zonal SH).

    Examples
    --------
    An unblocked direction (alpha = 0) has visibility 1, whose log is 0.

    >>> import numpy as np
    >>> from prtkit.sh import log_visibility_table
    >>> table = log_visibility_table(3)
    >>> table.order, table.alphas.shape
    (3, (256,))
    >>> bool(np.allclose(table.lookup(0.0), 0)), table.lookup([0.1, 0.2]).shape
    (True, (2, 3))
    """

    alphas: FloatArray
    zonal: FloatArray

    @property
    def order(self) -> int:
        """The SH order n: zonal terms per angular radius.

        Examples
        --------
        >>> LogVisibilityTable(np.linspace(0.0, 1.0, 3), np.zeros((3, 4))).order
        4
        """
        return int(self.zonal.shape[1])

    def lookup(self, alpha: npt.ArrayLike) -> FloatArray:
        """Linearly interpolated zonal log-visibility (..., order) at angular radii ``alpha``.

        A table linear in alpha is looked up exactly; radii past the last are clamped to it:

        >>> a = np.linspace(0.0, 1.0, 5)
        >>> LogVisibilityTable(a, np.outer(a, [1.0, -2.0])).lookup([0.3, 2.0]).round(12).tolist()
        [[0.3, -0.6], [1.0, -2.0]]
        """
        a = np.clip(np.asarray(alpha, dtype=np.float64), 0.0, self.alphas[-1])
        step = self.alphas[1] - self.alphas[0]
        t = a / step
        i = np.minimum(t.astype(int), self.alphas.size - 2)
        w = (t - i)[..., None]
        out: FloatArray = (1.0 - w) * self.zonal[i] + w * self.zonal[i + 1]
        return out


def _embed_zonal(z: FloatArray) -> FloatArray:
    order = z.shape[-1]
    out = np.zeros(z.shape[:-1] + (order * order,))
    out[..., [l * (l + 1) for l in range(order)]] = z
    return out


def _log_zonal_hybrid(vis: FloatArray, start: FloatArray) -> FloatArray:
    """Approximate inverse of the hybrid map on zonal vectors by a damped fixed point.

    The OL log is used as an approximate inverse: f <- f + 0.7 (log*_OL(g) -
    log*_OL(exp*_HYB(f))).  For large caps the hybrid map cannot reach g
    exactly (about 5 % at order 4); the best iterate per radius is kept.
    """
    order = vis.shape[1]
    zon = [l * (l + 1) for l in range(order)]
    f = start.copy()
    best, best_err = start.copy(), np.full(vis.shape[0], np.inf)
    for _ in range(HYBRID_ITERATIONS):
        h = exp_sh(_embed_zonal(f), "hybrid")[:, zon]
        err = np.linalg.norm(h - vis, axis=1)
        better = err < best_err
        best[better], best_err[better] = f[better], err[better]
        f = f + 0.7 * (start - _log_zonal_ol(h))
    return best


@lru_cache(maxsize=16)
def log_visibility_table(order: int, method: str = "ol", size: int = TABLE_SIZE) -> LogVisibilityTable:
    """The sphere log-visibility table of ``order`` for ``method`` (cached, read-only), Ren et al. 2006 section 5.

    ``"ol"``: the exact inverse of the OL exponential.  ``"hybrid"``: the
    approximate inverse of the hybrid exponential (see :func:`_log_zonal_hybrid`).

    Examples
    --------
    The OL table is the exact inverse of the OL exponential on each tabulated cap.

    >>> import numpy as np
    >>> from prtkit.sh import exp_sh, log_visibility_table
    >>> from prtkit.sh.exponentiation import cap_visibility_zonal
    >>> t = log_visibility_table(3, "ol")
    >>> f = np.zeros(9)
    >>> f[[0, 2, 6]] = t.zonal[100]  # the zonal entries k = l(l+1)
    >>> g = exp_sh(f, "ol")
    >>> bool(np.allclose(g[[0, 2, 6]], cap_visibility_zonal(t.alphas[100], 3)))
    True
    """
    check_order(order, "order", MAX_PRODUCT_ORDER)
    _check_method(method)
    alphas = np.linspace(0.0, 0.5 * math.pi, size)
    vis = cap_visibility_zonal(alphas, order)
    zonal = _log_zonal_ol(vis)
    if method == "hybrid":
        zonal = _log_zonal_hybrid(vis, zonal)
    alphas.setflags(write=False)
    zonal.setflags(write=False)
    return LogVisibilityTable(alphas, zonal)


def _product_rows(a: FloatArray, b: FloatArray, order: int) -> FloatArray:
    # (a G) as one matrix product, then with b: V n^5 work in BLAS rather than a three-way einsum.
    n2 = order * order
    t = gaunt_tensor(order, order, order).reshape(n2, n2 * n2)
    out: FloatArray = np.einsum("vjk,vj->vk", (a @ t).reshape(-1, n2, n2), b)
    return out


__all__ = [
    "HYBRID_NORM",
    "METHODS",
    "LogVisibilityTable",
    "cap_visibility_zonal",
    "exp_sh",
    "log_visibility_table",
    "ol_coefficients",
]
