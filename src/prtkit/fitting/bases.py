"""Basis functions for the general least-squares fit, and their design matrix.

Seed, chapter 2, "一般化された最小二乗法 (1)-(2)": data g_k is approximated by
a linear combination of n arbitrary functions,

    g_k ≈ Σ_t c_t f_t(x_k),

and the quadratic a x² + b x + c is the special case f_0 = x², f_1 = x, f_2 = 1.
Here a *basis* is a sequence of callables ``f(x) -> array``; evaluated at N
samples they give the design matrix F of shape (N, n), F[k, t] = f_t(x_k).

The helpers build the two bases the seed fits with: the polynomial of degree n
(section "n次関数の最小二乗法") and the powers cos^t(x), t = 1..n (section
"フィッティング例", g_k ≈ Σ_{t=1}^n c_t cos^t(k)).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_int, check_samples

#: A basis: callables f_t taking the samples x ((N,) or (N, d) float64) and
#: returning N values (or a scalar, broadcast to N).
Basis: TypeAlias = Sequence[Callable[[FloatArray], npt.ArrayLike]]

#: Highest polynomial degree / cos power the helpers build.  Beyond this the
#: monomials are numerically useless in float64 anyway (see IllConditionedWarning).
MAX_DEGREE = 64


@dataclass(frozen=True)
class Monomial:
    """f(x) = x**power (a callable with a readable repr, and picklable unlike a lambda).

    Examples
    --------
    >>> from prtkit.fitting import Monomial
    >>> m = Monomial(2)
    >>> m, m([0.0, 2.0, -3.0]).tolist(), Monomial(0)(0.0).tolist()  # 0**0 is 1 for the constant term
    (x^2, [0.0, 4.0, 9.0], 1.0)
    """

    power: int

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        # x**0 is 1 everywhere, including 0**0, which is what the constant term needs.
        return np.ones_like(x) if self.power == 0 else x**self.power

    def __repr__(self) -> str:
        return f"x^{self.power}"


@dataclass(frozen=True)
class CosPower:
    """f(x) = cos(x)**power, x in radians.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.fitting import CosPower
    >>> f = CosPower(2)
    >>> f, np.round(f(np.array([0.0, np.pi / 3, np.pi])), 12).tolist()
    (cos^2(x), [1.0, 0.25, 1.0])
    """

    power: int

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return np.cos(np.asarray(x, dtype=np.float64)) ** self.power

    def __repr__(self) -> str:
        return f"cos^{self.power}(x)"


def polynomial_basis(degree: int, descending: bool = False) -> list[Monomial]:
    """The degree+1 monomials of a polynomial of degree ``degree``.

    ``descending=False`` (default) gives [1, x, ..., x^degree], so coefficient
    t multiplies x^t.  ``descending=True`` gives the seed's order
    [x^degree, ..., x, 1] (its normal matrix has Σ x^{2n} in the top-left
    corner and Σ 1 in the bottom-right), which is also numpy.polyfit's order.

    Examples
    --------
    >>> from prtkit.fitting import polynomial_basis
    >>> polynomial_basis(2), polynomial_basis(2, descending=True)
    ([x^0, x^1, x^2], [x^2, x^1, x^0])
    """
    d = check_int(degree, "degree", 0, MAX_DEGREE)
    powers = range(d, -1, -1) if descending else range(d + 1)
    return [Monomial(p) for p in powers]


def cos_power_basis(n: int) -> list[CosPower]:
    """The seed's basis [cos^1(x), ..., cos^n(x)] (t = 1..n; note: no constant term).

    Examples
    --------
    >>> from prtkit.fitting import cos_power_basis
    >>> cos_power_basis(3)  # no constant term
    [cos^1(x), cos^2(x), cos^3(x)]
    """
    n = check_int(n, "n", 1, MAX_DEGREE)
    return [CosPower(t) for t in range(1, n + 1)]


def design_matrix(basis: Basis, x: npt.ArrayLike) -> FloatArray:
    """F[k, t] = basis[t](x[k]), shape (N, n).

    ``x`` has shape (N,) or (N, d); each callable receives the whole array and
    must return N values (or a scalar, which is broadcast, e.g. ``lambda x: 1``).
    For (N, d) samples each callable must return shape (N,).

    Examples
    --------
    Column t is f_t at every sample: the Vandermonde matrix for monomials.

    >>> import numpy as np
    >>> from prtkit.fitting import design_matrix, polynomial_basis
    >>> F = design_matrix(polynomial_basis(2), [1.0, 2.0, 3.0])
    >>> F.tolist(), bool(np.array_equal(F, np.vander([1.0, 2.0, 3.0], 3, increasing=True)))
    ([[1.0, 1.0, 1.0], [1.0, 2.0, 4.0], [1.0, 3.0, 9.0]], True)
    >>> design_matrix([lambda x: 1, np.sin], [0.0, 1.0]).shape  # a scalar broadcasts
    (2, 2)
    """
    x = check_samples(x, "x")
    if isinstance(basis, np.ndarray) or not isinstance(basis, Sequence) or len(basis) == 0:
        raise ValueError("basis: expected a non-empty sequence of callables")
    n_samples = x.shape[0]
    cols = []
    for t, f in enumerate(basis):
        if not callable(f):
            raise ValueError(f"basis[{t}]: is not callable ({f!r})")
        v = np.asarray(f(x), dtype=np.float64)
        if v.ndim == 0:
            v = np.full(n_samples, float(v))
        if v.shape != (n_samples,):
            raise ValueError(f"basis[{t}]: returned shape {v.shape} for x of shape {x.shape}, expected ({n_samples},)")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"basis[{t}]: returned NaN or Inf at these samples")
        cols.append(v)
    return np.stack(cols, axis=1)


def evaluate(basis: Basis, coeffs: npt.ArrayLike, x: npt.ArrayLike) -> FloatArray:
    """The fitted combination Σ_t coeffs[t] basis[t](x).

    ``coeffs`` has shape (n,) or (n, C) with n == len(basis); the result has
    shape (M,) or (M, C) for M samples ``x``.

    Examples
    --------
    1 + 2x + 3x^2 at x = 2 is 17.

    >>> from prtkit.fitting import evaluate, polynomial_basis
    >>> evaluate(polynomial_basis(2), [1.0, 2.0, 3.0], [0.0, 2.0]).tolist()
    [1.0, 17.0]
    >>> evaluate(polynomial_basis(1), [[1.0, 0.0], [0.0, 1.0]], [3.0]).tolist()  # (n, C) coefficients
    [[1.0, 3.0]]
    """
    F = design_matrix(basis, x)
    c = check_coeffs(coeffs, "coeffs", F.shape[1])
    return F @ c
