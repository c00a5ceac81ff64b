"""SH triple products: the SH of the product of two SH functions.

With Gaunt (triple-product) coefficients G_ijk = integral Y_i Y_j Y_k dw, the
product h = f g projects to h_k = sum_ij G_ijk f_i g_j (Ng, Ramamoorthi,
Hanrahan 2004, "Triple Product Wavelet Integrals", section 3; Snyder 2006,
"Code Generation and Factoring for Fast Evaluation of Low-order SH Products
and Squares").  The result is the exact projection of f g onto the output
order (the true product has bands up to deg f + deg g).

The tensor is computed once per order triple by a Gauss-Legendre product
quadrature that is exact for spherical polynomials of the total degree, so
the coefficients are exact to rounding; it is cached.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_order
from .basis import eval_basis
from .sampling import gauss_legendre

#: Largest order accepted by the triple-product routines (tensor size grows as order**6).
MAX_PRODUCT_ORDER = 10


@lru_cache(maxsize=16)
def _gaunt(order_a: int, order_b: int, order_c: int) -> FloatArray:
    deg = (order_a - 1) + (order_b - 1) + (order_c - 1)
    q = gauss_legendre(deg // 2 + 1)
    n = max(order_a, order_b, order_c)
    y = eval_basis(q.dirs, n)
    ya, yb, yc = y[:, : order_a**2], y[:, : order_b**2], y[:, : order_c**2]
    g: FloatArray = np.einsum("q,qi,qj,qk->ijk", q.weights, ya, yb, yc, optimize=True)
    g[np.abs(g) < 1e-13] = 0.0
    g.setflags(write=False)
    return g


def gaunt_tensor(order_a: int, order_b: int | None = None, order_c: int | None = None) -> FloatArray:
    """Real Gaunt coefficients G[i, j, k] = integral Y_i Y_j Y_k, shape (na**2, nb**2, nc**2). Read-only.

    Examples
    --------
    G is symmetric and, by orthonormality, G[0, j, k] = delta_jk / sqrt(4 pi).

    >>> import numpy as np
    >>> from prtkit.sh import gaunt_tensor
    >>> g = gaunt_tensor(2)
    >>> g.shape, g.flags.writeable
    ((4, 4, 4), False)
    >>> bool(np.allclose(g[0], np.eye(4) / np.sqrt(4 * np.pi)))
    True
    >>> bool(np.allclose(g, g.transpose(1, 0, 2)))
    True
    """
    order_b = order_a if order_b is None else order_b
    order_c = order_a if order_c is None else order_c
    for name, o in (("order_a", order_a), ("order_b", order_b), ("order_c", order_c)):
        check_order(o, name, MAX_PRODUCT_ORDER)
    return _gaunt(int(order_a), int(order_b), int(order_c))


def product(a: npt.ArrayLike, b: npt.ArrayLike, order: int | None = None) -> FloatArray:
    """SH coefficients of the pointwise product of SH functions ``a`` and ``b``.

    a : (na**2,) or (na**2, C); b : (nb**2,) or (nb**2, C) (channels multiply
    element-wise).  ``order`` of the result defaults to max(na, nb).

    Examples
    --------
    Multiplying by the constant 1 (c_0 = sqrt(4 pi)) is the identity.

    >>> import numpy as np
    >>> from prtkit.sh import product
    >>> one = np.array([np.sqrt(4 * np.pi), 0.0, 0.0, 0.0])
    >>> f = np.array([0.5, 0.1, -0.2, 0.3])
    >>> bool(np.allclose(product(one, f), f))
    True
    >>> product(one, np.ones((4, 3))).shape
    (4, 3)
    """
    a, na = check_coeffs(a, "a")
    b, nb = check_coeffs(b, "b")
    if a.ndim > 2 or b.ndim > 2:
        raise ValueError("a, b: expected 1-D or 2-D (coeffs, channels) arrays")
    order = max(na, nb) if order is None else check_order(order, "order", MAX_PRODUCT_ORDER)
    g = gaunt_tensor(na, nb, order)
    # einsum is typed as returning Any; the operands make these float64 arrays.
    out: FloatArray
    if a.ndim == 1 and b.ndim == 1:
        out = np.einsum("ijk,i,j->k", g, a, b)
        return out
    a2 = a if a.ndim == 2 else a[:, None]
    b2 = b if b.ndim == 2 else b[:, None]
    if a2.shape[1] != b2.shape[1] and 1 not in (a2.shape[1], b2.shape[1]):
        raise ValueError(f"a, b: channel counts differ ({a2.shape[1]} vs {b2.shape[1]})")
    out = np.einsum("ijk,ic,jc->kc", g, a2, b2)
    return out


def product_matrix(a: npt.ArrayLike, order: int | None = None) -> FloatArray:
    """Matrix T (order**2, nb**2) with T @ b = product(a, b) for a fixed 1-D ``a``.

    This is the "transfer matrix" of multiplying by a function (e.g. a
    visibility) used by shadowed glossy transfer.  ``order`` is both the
    input and output order of b; defaults to a's order.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import product, product_matrix
    >>> a = np.array([1.0, 0.2, 0.3, -0.1])
    >>> b = np.array([0.5, -0.4, 0.1, 0.2])
    >>> T = product_matrix(a)
    >>> T.shape, bool(np.allclose(T @ b, product(a, b)))
    ((4, 4), True)
    >>> bool(np.allclose(T, T.T))  # multiplying by a real function is self-adjoint
    True
    """
    a, na = check_coeffs(a, "a")
    if a.ndim != 1:
        raise ValueError(f"a: expected shape (order**2,), got {a.shape}")
    order = na if order is None else check_order(order, "order", MAX_PRODUCT_ORDER)
    g = gaunt_tensor(na, order, order)
    t: FloatArray = np.einsum("ijk,i->kj", g, a)
    return t


__all__ = ["gaunt_tensor", "product", "product_matrix", "MAX_PRODUCT_ORDER"]
