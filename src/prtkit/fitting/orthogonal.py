"""Orthogonal projection: least squares with no inverse.

Seed, chapter 2 "直交変換 (1)-(4)": if the basis is orthogonal on the samples,

    Σ_k w_k f_i(x_k) f_j(x_k) = 0   (i ≠ j),

the normal matrix is diagonal and each coefficient is found on its own,

    c_i = Σ_k w_k f_i(x_k) g_k / Σ_k w_k f_i(x_k)²,

which is exactly the weighted least-squares solution, at O(N n) cost instead of
building A (O(N n²)) and inverting it (O(n³)).  (The seed writes it with
w_k = 1; the weights are what make the polynomial families below orthogonal
on a finite sample set.)

Families (slide "直交変換 (5)"), each with its continuous inner product
⟨f, g⟩ = ∫ w(x) f(x) g(x) dx, norms h_i = ⟨f_i, f_i⟩, and sample nodes with
weights on which it is *discretely* orthogonal, so that the projection above is
exact (for ``m`` nodes and ``n`` functions with m >= :meth:`OrthogonalFamily.min_nodes`):

============  ==========  =================  =========================  ==========================
name          interval    weight w(x)        f_i (i = 0 .. n-1)         norm h_i
============  ==========  =================  =========================  ==========================
legendre      [-1, 1]     1                  P_i                        2 / (2i + 1)
chebyshev     [-1, 1]     1 / sqrt(1 − x²)   T_i (first kind)           π (i = 0), π/2 (i ≥ 1)
fourier       [0, 2π)     1                  1, cos x, sin x, cos 2x,   2π (i = 0), π (i ≥ 1)
                                             sin 2x, ...
hermite       (−∞, ∞)     exp(−x²)           H_i (physicists')          √π 2^i i!
laguerre      [0, ∞)      exp(−x)            L_i                        1
============  ==========  =================  =========================  ==========================

Nodes: Gauss–Legendre, Gauss–Chebyshev (first kind, weights π/m),
Gauss–Hermite, Gauss–Laguerre (an m-point rule is exact for polynomials of
degree <= 2m − 1, so f_i f_j with i, j < m integrates exactly); for Fourier the
uniform grid x_k = 2πk/m with weights 2π/m (exact for trigonometric
polynomials of frequency < m).  The node weights include w(x), so
Σ_k w_k f_i(x_k) f_j(x_k) = h_i δ_ij.  Fourier data on [−π, π) can be used as
is, the functions being 2π-periodic.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.polynomial import chebyshev as _cheb
from numpy.polynomial import hermite as _herm
from numpy.polynomial import laguerre as _lag
from numpy.polynomial import legendre as _leg

from ._checks import FloatArray, check_coeffs, check_finite, check_int, check_values, check_weights

#: Most functions per family (keeps Hermite/Laguerre values inside float64 range).
MAX_FUNCTIONS = 100
#: Most quadrature nodes :meth:`OrthogonalFamily.nodes` builds.
MAX_NODES = 4096
#: :func:`project` warns (NotOrthogonalWarning) when some normalised off-diagonal
#: Gram entry |G_ij| / sqrt(G_ii G_jj) of the samples exceeds this.
ORTHO_TOL = 1e-8


class NotOrthogonalWarning(UserWarning):
    """The samples/weights do not make the family orthogonal, so the projection
    is not the least-squares fit.  Use the family's ``nodes(m)``, or
    :func:`prtkit.fitting.fit` with the family's design matrix.

    Examples
    --------
    Legendre polynomials are not orthogonal on an arbitrary uniform grid.

    >>> import warnings
    >>> import numpy as np
    >>> from prtkit.fitting import NotOrthogonalWarning, project
    >>> x = np.linspace(-1.0, 1.0, 5)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = project("legendre", x, x**2, 3)
    >>> [w.category is NotOrthogonalWarning for w in caught]
    [True]
    """


def _fourier_vander(x: FloatArray, n: int) -> FloatArray:
    out = np.empty(x.shape + (n,))
    out[:, 0] = 1.0
    for i in range(1, n):
        freq = (i + 1) // 2
        out[:, i] = np.cos(freq * x) if i % 2 == 1 else np.sin(freq * x)
    return out


def _fourier_norms(n: int) -> FloatArray:
    h = np.full(n, np.pi)
    h[0] = 2 * np.pi
    return h


def _fourier_nodes(m: int) -> tuple[FloatArray, FloatArray]:
    return 2 * np.pi * np.arange(m) / m, np.full(m, 2 * np.pi / m)


def _chebyshev_norms(n: int) -> FloatArray:
    h = np.full(n, np.pi / 2)
    h[0] = np.pi
    return h


def _hermite_norms(n: int) -> FloatArray:
    i = np.arange(n)
    # sqrt(pi) 2^i i! through lgamma so large i does not overflow an int factorial.
    h: FloatArray = np.exp(0.5 * np.log(np.pi) + i * np.log(2.0) + np.array([math.lgamma(k + 1) for k in i]))
    return h


@dataclass(frozen=True)
class OrthogonalFamily:
    """One orthogonal family: interval, weight, norms, evaluation and nodes.

    Use :func:`get_family` (or :data:`FAMILIES`) rather than constructing one.

    Examples
    --------
    On its own nodes a family's Gram matrix is diag(h_i): P_i has norm 2 / (2i + 1).

    >>> import numpy as np
    >>> from prtkit.fitting import get_family
    >>> leg = get_family("legendre")
    >>> x, w = leg.nodes(4)
    >>> F = leg.eval(3, x)
    >>> bool(np.allclose(F.T @ (w[:, None] * F), np.diag(leg.norms(3)))), np.round(leg.norms(3), 4).tolist()
    (True, [2.0, 0.6667, 0.4])
    >>> get_family("fourier").min_nodes(4)  # frequency 2 needs 5 samples
    5
    """

    name: str
    interval: tuple[float, float]
    weight_text: str
    _vander: Callable[[FloatArray, int], FloatArray]
    _weight: Callable[[FloatArray], FloatArray]
    _norms: Callable[[int], FloatArray]
    _nodes: Callable[[int], tuple[FloatArray, FloatArray]]

    def __repr__(self) -> str:
        return f"OrthogonalFamily({self.name!r}, interval={self.interval}, w(x)={self.weight_text})"

    def eval(self, n: int, x: npt.ArrayLike, orthonormal: bool = False) -> FloatArray:
        """The first ``n`` functions at ``x`` (shape (N,)): matrix of shape (N, n), F[k, i] = f_i(x_k).

        ``orthonormal=True`` divides f_i by sqrt(h_i), so ⟨f_i, f_j⟩ = δ_ij.

        >>> get_family("legendre").eval(3, [0.5]).tolist()  # P0, P1, P2 = (3 x^2 - 1) / 2
        [[1.0, 0.5, -0.125]]
        """
        n = check_int(n, "n", 1, MAX_FUNCTIONS)
        x = check_finite(x, "x", (1,))
        F = self._vander(x, n)
        if not np.all(np.isfinite(F)):
            raise ValueError(f"x: {self.name} functions up to index {n - 1} overflow at |x| = {np.abs(x).max():.4g}")
        return F / np.sqrt(self._norms(n)) if orthonormal else F

    def basis(self, n: int, orthonormal: bool = False) -> list[Callable[[FloatArray], FloatArray]]:
        """The first ``n`` functions as callables, for :func:`prtkit.fitting.fit`."""
        n = check_int(n, "n", 1, MAX_FUNCTIONS)
        return [_FamilyFunction(self, i, n, orthonormal) for i in range(n)]

    def weight(self, x: npt.ArrayLike) -> FloatArray:
        """The continuous weight function w(x).

        >>> get_family("chebyshev").weight([0.0, 0.6]).tolist()  # 1 / sqrt(1 - x^2)
        [1.0, 1.25]
        """
        return self._weight(check_finite(x, "x", (1,)))

    def norms(self, n: int) -> FloatArray:
        """h_i = ∫ w f_i² dx for i = 0..n-1 (shape (n,)).

        >>> [round(float(h), 12) for h in get_family("legendre").norms(3)]  # 2 / (2 i + 1)
        [2.0, 0.666666666667, 0.4]
        """
        return self._norms(check_int(n, "n", 1, MAX_FUNCTIONS))

    def min_nodes(self, n: int) -> int:
        """Fewest :meth:`nodes` on which the first ``n`` functions are discretely orthogonal.

        >>> get_family("fourier").min_nodes(4), get_family("legendre").min_nodes(4)
        (5, 4)
        """
        n = check_int(n, "n", 1, MAX_FUNCTIONS)
        # Fourier: the highest frequency K = n // 2 needs m > 2K (cos²(Kx) must not alias to 1).
        return 2 * (n // 2) + 1 if self.name == "fourier" else n

    def nodes(self, m: int) -> tuple[FloatArray, FloatArray]:
        """``m`` sample nodes and weights (each shape (m,)) of the family's quadrature rule.

        >>> x, w = get_family("legendre").nodes(2)  # Gauss-Legendre: +-1 / sqrt(3), weights 1
        >>> x.round(12).tolist(), w.round(12).tolist()
        ([-0.57735026919, 0.57735026919], [1.0, 1.0])
        """
        m = check_int(m, "m", 1, MAX_NODES)
        x, w = self._nodes(m)
        return np.asarray(x, dtype=np.float64), np.asarray(w, dtype=np.float64)


@dataclass(frozen=True)
class _FamilyFunction:
    family: OrthogonalFamily
    index: int
    n: int
    orthonormal: bool

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return self.family.eval(self.index + 1, np.asarray(x, dtype=np.float64).ravel(), self.orthonormal)[
            :, self.index
        ]

    def __repr__(self) -> str:
        return f"{self.family.name}[{self.index}]"


def _chebyshev_weight(x: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        # Infinite (integrable) at the endpoints; zero outside the interval.
        ax = np.abs(x)
        return np.where(ax < 1, 1.0 / np.sqrt(1.0 - np.minimum(x * x, 1.0)), np.where(ax == 1, np.inf, 0.0))


# numpy's stubs type the *vander functions as returning floating[Any]; on float64 x they return
# float64, so astype(..., copy=False) only states that (it returns the same array, no copy).
FAMILIES: dict[str, OrthogonalFamily] = {
    "legendre": OrthogonalFamily(
        "legendre",
        (-1.0, 1.0),
        "1",
        lambda x, n: _leg.legvander(x, n - 1).astype(np.float64, copy=False),
        np.ones_like,
        lambda n: 2.0 / (2 * np.arange(n) + 1),
        _leg.leggauss,
    ),
    "chebyshev": OrthogonalFamily(
        "chebyshev",
        (-1.0, 1.0),
        "1/sqrt(1-x^2)",
        lambda x, n: _cheb.chebvander(x, n - 1).astype(np.float64, copy=False),
        _chebyshev_weight,
        _chebyshev_norms,
        _cheb.chebgauss,
    ),
    "fourier": OrthogonalFamily(
        "fourier", (0.0, 2 * np.pi), "1", _fourier_vander, np.ones_like, _fourier_norms, _fourier_nodes
    ),
    "hermite": OrthogonalFamily(
        "hermite",
        (-np.inf, np.inf),
        "exp(-x^2)",
        lambda x, n: _herm.hermvander(x, n - 1).astype(np.float64, copy=False),
        lambda x: np.exp(-x * x),
        _hermite_norms,
        _herm.hermgauss,
    ),
    "laguerre": OrthogonalFamily(
        "laguerre",
        (0.0, np.inf),
        "exp(-x)",
        lambda x, n: _lag.lagvander(x, n - 1).astype(np.float64, copy=False),
        lambda x: np.where(x >= 0, np.exp(-x), 0.0),
        lambda n: np.ones(n),
        _lag.laggauss,
    ),
}


def get_family(family: str | OrthogonalFamily) -> OrthogonalFamily:
    """Look a family up by name (case-insensitive); an OrthogonalFamily is returned as is.

    Examples
    --------
    >>> from prtkit.fitting import get_family
    >>> get_family("Chebyshev")
    OrthogonalFamily('chebyshev', interval=(-1.0, 1.0), w(x)=1/sqrt(1-x^2))
    >>> get_family(get_family("hermite")).name
    'hermite'
    """
    if isinstance(family, OrthogonalFamily):
        return family
    if not isinstance(family, str) or family.lower() not in FAMILIES:
        raise ValueError(f"family: unknown family {family!r}, expected one of {', '.join(FAMILIES)}")
    return FAMILIES[family.lower()]


def gram(
    family: str | OrthogonalFamily,
    x: npt.ArrayLike,
    n: int,
    weights: npt.ArrayLike | None = None,
    orthonormal: bool = False,
) -> FloatArray:
    """G_ij = Σ_k w_k f_i(x_k) f_j(x_k), shape (n, n): the normal matrix (diagonal if orthogonal).

    Examples
    --------
    Gauss-Hermite nodes make H_0, H_1, H_2 orthogonal with norms sqrt(pi) 2^i i!.

    >>> import numpy as np
    >>> from prtkit.fitting import get_family, gram
    >>> x, w = get_family("hermite").nodes(3)
    >>> G = gram("hermite", x, 3, w)
    >>> bool(np.allclose(G, np.diag(np.sqrt(np.pi) * np.array([1.0, 2.0, 8.0]))))
    True
    """
    fam = get_family(family)
    F = fam.eval(n, x, orthonormal)
    w = check_weights(weights, F.shape[0])
    Fs = F if w is None else F * np.sqrt(w)[:, None]
    return Fs.T @ Fs


def project(
    family: str | OrthogonalFamily,
    x: npt.ArrayLike,
    g: npt.ArrayLike,
    n: int,
    weights: npt.ArrayLike | None = None,
    *,
    orthonormal: bool = False,
    check: bool = True,
) -> FloatArray:
    """Orthogonal projection c_i = Σ_k w_k f_i(x_k) g_k / Σ_k w_k f_i(x_k)², i = 0..n-1.

    Parameters
    ----------
    family : name ("legendre", "chebyshev", "fourier", "hermite", "laguerre") or OrthogonalFamily
    x : (N,) sample positions;  g : (N,) or (N, C) values
    n : number of functions (1..MAX_FUNCTIONS)
    weights : (N,) w_k >= 0, default 1 (the seed's formula).  On a family's
        ``nodes(m)`` pass the node weights; then the result equals the weighted
        least-squares fit exactly.
    orthonormal : coefficients for f_i / sqrt(h_i) instead of f_i
    check : warn (:class:`NotOrthogonalWarning`) if the samples do not make the
        family orthogonal (max normalised off-diagonal Gram entry > ORTHO_TOL).
        Turn off for Monte-Carlo projection, where orthogonality is only approximate.

    Returns coefficients of shape (n,) or (n, C).

    Examples
    --------
    x^2 = (1/3) P_0 + (2/3) P_2, found with no matrix inverse on Gauss-Legendre nodes.

    >>> import numpy as np
    >>> from prtkit.fitting import get_family, project
    >>> x, w = get_family("legendre").nodes(3)
    >>> bool(np.allclose(project("legendre", x, x**2, 3, w), [1 / 3, 0.0, 2 / 3]))
    True
    """
    fam = get_family(family)
    F = fam.eval(n, x, orthonormal)
    g = check_values(g, F.shape[0], "g")
    w = check_weights(weights, F.shape[0], "weights")
    # Scaling by √w before squaring keeps tiny Gauss–Hermite weights from underflowing w f².
    Fs = F if w is None else F * np.sqrt(w)[:, None]
    gs = g if w is None else (g * np.sqrt(w)[:, None] if g.ndim == 2 else g * np.sqrt(w))
    den: FloatArray = np.einsum("ki,ki->i", Fs, Fs)
    if np.any(den <= 0):
        i = int(np.argmin(den))
        raise ValueError(f"x: {fam.name} function {i} is zero at every (weighted) sample; cannot project onto it")
    if check:
        G = Fs.T @ Fs
        d = np.sqrt(np.diag(G))
        off = np.abs(G / np.outer(d, d) - np.eye(G.shape[0])).max()
        if off > ORTHO_TOL:
            warnings.warn(
                f"project: the {fam.name} functions are not orthogonal on these samples "
                f"(max normalised Gram off-diagonal {off:.3g}); the projection is not the "
                f"least-squares fit. Sample at get_family({fam.name!r}).nodes(m) with "
                f"m >= {fam.min_nodes(n)}, or use fit()",
                NotOrthogonalWarning,
                stacklevel=2,
            )
    num = Fs.T @ gs
    return num / den[:, None] if num.ndim == 2 else num / den


def project_function(
    family: str | OrthogonalFamily,
    func: Callable[[FloatArray], npt.ArrayLike],
    n: int,
    m: int | None = None,
    *,
    orthonormal: bool = False,
) -> FloatArray:
    """Project a function onto the first ``n`` functions using the family's ``m`` nodes.

    ``func(x)`` takes the (m,) nodes and returns (m,) or (m, C) values.  ``m``
    defaults to max(2n, min_nodes(n)); the coefficients approach the continuous
    ones ∫ w f f_i dx / h_i as m grows (and equal them once func·f_i is a
    polynomial of degree <= 2m − 1 for the Gauss families).

    Examples
    --------
    cos(x) on the uniform Fourier grid is the single term 1 * cos x (index 1).

    >>> import numpy as np
    >>> from prtkit.fitting import project_function
    >>> c = project_function("fourier", np.cos, 5)
    >>> bool(np.allclose(c, [0.0, 1.0, 0.0, 0.0, 0.0]))
    True
    """
    fam = get_family(family)
    n = check_int(n, "n", 1, MAX_FUNCTIONS)
    lo = fam.min_nodes(n)
    m = max(2 * n, lo) if m is None else check_int(m, "m", 1, MAX_NODES)
    if m < lo:
        raise ValueError(f"m: {m} nodes are too few for {n} {fam.name} functions (need >= {lo})")
    if not callable(func):
        raise ValueError(f"func: expected a callable, got {func!r}")
    x, w = fam.nodes(m)
    g = np.asarray(func(x), dtype=np.float64)
    if g.ndim == 0:
        g = np.full(m, float(g))
    return project(fam, x, g, n, w, orthonormal=orthonormal, check=False)


def reconstruct(
    family: str | OrthogonalFamily, coeffs: npt.ArrayLike, x: npt.ArrayLike, *, orthonormal: bool = False
) -> FloatArray:
    """Σ_i coeffs[i] f_i(x): shape (N,) or (N, C) for coeffs (n,) or (n, C).

    Examples
    --------
    (1/3) P_0 + (2/3) P_2 is x^2 again.

    >>> import numpy as np
    >>> from prtkit.fitting import reconstruct
    >>> x = np.array([-1.0, 0.5, 2.0])
    >>> bool(np.allclose(reconstruct("legendre", [1 / 3, 0.0, 2 / 3], x), x**2))
    True
    """
    fam = get_family(family)
    c = check_coeffs(coeffs, "coeffs")
    if c.shape[0] > MAX_FUNCTIONS:
        raise ValueError(f"coeffs: {c.shape[0]} coefficients exceed MAX_FUNCTIONS={MAX_FUNCTIONS}")
    return fam.eval(c.shape[0], x, orthonormal) @ c
