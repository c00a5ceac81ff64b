"""Least-squares fit of sampled data to a linear combination of basis functions.

Seed, chapter 2 "最小二乗法": minimise

    J = ½ Σ_k w_k (g_k − Σ_t c_t f_t(x_k))²        (w_k = 1 in the seed)

Setting ∂J/∂c_i = 0 gives the normal equations (slide "一般化された最小二乗法 (3)-(4)")

    Σ_t A_it c_t = b_i,   A_it = Σ_k w_k f_i(x_k) f_t(x_k),   b_i = Σ_k w_k f_i(x_k) g_k,

i.e. A = Fᵀ W F and b = Fᵀ W g for the design matrix F[k, t] = f_t(x_k).
Three solvers are offered:

* ``"normal"``: build A and b and solve, exactly as the seed derives it.  It
  squares the condition number (cond(A) = cond(√W F)²), so it loses about
  twice as many digits as the other two.
* ``"qr"``: √W F = Q R, c = R⁻¹ Qᵀ √W g (never forms A).
* ``"svd"``: √W F = U S Vᵀ, c = V S⁻¹ Uᵀ √W g, dropping singular values below
  ``eps · max(N, n) · s_max`` (minimum-norm solution if the basis is
  rank-deficient on these samples).

The seed's own straight-line program (slide "一次関数の最小二乗法 (3)") is
:func:`fit_line_seed`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from ._checks import FloatArray, check_design, check_finite, check_int, check_samples, check_values, check_weights
from .bases import Basis, design_matrix

#: ``fit`` warns when the condition number of the matrix its method actually
#: solves with exceeds this: cond(A) of the normal matrix for ``"normal"``,
#: cond(√W F) = √cond(A) for ``"qr"``/``"svd"``.  At 1e10 about 10 of float64's
#: ~16 digits are gone, so coefficients keep at most ~6 significant digits.
COND_WARN_THRESHOLD = 1e10

METHODS = ("normal", "qr", "svd")


class IllConditionedWarning(UserWarning):
    """The least-squares system is ill-conditioned; coefficients may be inaccurate.

    Remedies: ``method="qr"`` or ``"svd"`` (which do not square the condition
    number), rescale x to about [-1, 1], or use an orthogonal basis
    (:mod:`prtkit.fitting.orthogonal`), whose normal matrix is diagonal.

    Examples
    --------
    Monomials up to x^12 on [0, 100] make a hopeless normal matrix.

    >>> import warnings
    >>> import numpy as np
    >>> from prtkit.fitting import IllConditionedWarning, fit, polynomial_basis
    >>> x = np.linspace(0.0, 100.0, 40)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     _ = fit(x, np.sin(x), polynomial_basis(12))
    >>> any(issubclass(w.category, IllConditionedWarning) for w in caught)
    True
    """


@dataclass(frozen=True)
class FitResult:
    """Result of :func:`fit`.

    Attributes
    ----------
    coeffs : (n,) or (n, C) array
        c_t, matching the shape of g ((N,) or (N, C)).
    residual_rms : float or (C,) array
        sqrt(Σ_k w_k r_k² / Σ_k w_k) with r = g − F c (plain RMS when unweighted).
    cond : float
        2-norm condition number of the normal matrix A = Fᵀ W F (inf if singular).
    method : str
        ``"normal"``, ``"qr"`` or ``"svd"``.
    rank : int
        Numerical rank of the matrix the method works with (A for "normal",
        √W F otherwise); n unless the basis is (nearly) degenerate on the samples.

    Examples
    --------
    >>> from prtkit.fitting import fit, polynomial_basis
    >>> r = fit([0.0, 1.0, 2.0], [1.0, 3.0, 5.0], polynomial_basis(1))  # exactly 1 + 2x
    >>> r.method, r.rank, [round(float(c), 10) for c in r.coeffs], r.residual_rms < 1e-12
    ('normal', 2, [1.0, 2.0], True)
    """

    coeffs: FloatArray
    residual_rms: float | FloatArray
    cond: float
    method: str
    rank: int


def normal_equations(
    design: npt.ArrayLike, g: npt.ArrayLike, weights: npt.ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    """Return the seed's normal matrix A = Fᵀ W F (n, n) and right-hand side b = Fᵀ W g.

    ``design`` is F of shape (N, n); ``g`` is (N,) or (N, C), so b is (n,) or
    (n, C).  A_ij = Σ_k w_k f_i(x_k) f_j(x_k), b_i = Σ_k w_k f_i(x_k) g_k
    (slide "一般化された最小二乗法 (4)").

    Examples
    --------
    For a straight line at x = 1..3: A = [[Σx², Σx], [Σx, N]], b = [Σ x g, Σ g].

    >>> import numpy as np
    >>> from prtkit.fitting import normal_equations
    >>> F = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0]])
    >>> A, b = normal_equations(F, [1.0, 2.0, 2.0])
    >>> A.tolist(), b.tolist()
    ([[14.0, 6.0], [6.0, 3.0]], [11.0, 5.0])
    """
    F = check_design(design)
    g = check_values(g, F.shape[0])
    w = check_weights(weights, F.shape[0])
    Fw = F if w is None else F * w[:, None]
    return Fw.T @ F, Fw.T @ g


def _cond_from_singular(s: FloatArray) -> float:
    """cond(A) for A = Fᵀ F from the singular values of F (exact, no squaring error)."""
    if s.size == 0 or s[-1] <= 0:
        return float("inf")
    return float((s[0] / s[-1]) ** 2)


def _warn_if_ill(cond_solved: float, cond_normal: float, method: str) -> None:
    if cond_solved > COND_WARN_THRESHOLD:
        hint = (
            "try method='qr' or 'svd', rescale x to [-1, 1], or use an orthogonal basis"
            if method == "normal"
            else "rescale x to [-1, 1] or use an orthogonal basis"
        )
        warnings.warn(
            f"fit: ill-conditioned least squares (method={method!r}, cond of the normal "
            f"matrix = {cond_normal:.3g} > threshold; {hint})",
            IllConditionedWarning,
            stacklevel=3,
        )


def _design(x: npt.ArrayLike | None, basis: Basis | npt.ArrayLike) -> FloatArray:
    """F from either a sequence of callables (evaluated at x) or a ready (N, n) matrix."""
    if isinstance(basis, (list, tuple)) and any(callable(f) for f in basis):
        if x is None:
            raise ValueError("x: required when basis is a sequence of callables")
        return design_matrix(basis, x)
    # Anything else must be a ready matrix.  Statically basis may still be a Basis (a
    # non-list/tuple sequence of callables); check_design rejects that with a ValueError.
    F = check_design(basis, "basis")  # type: ignore[arg-type]
    if x is not None:
        xs = check_samples(x, "x")
        if xs.shape[0] != F.shape[0]:
            raise ValueError(f"x: has {xs.shape[0]} samples but the design matrix has {F.shape[0]} rows")
    return F


def fit(
    x: npt.ArrayLike | None,
    g: npt.ArrayLike,
    basis: Basis | npt.ArrayLike,
    *,
    method: str = "normal",
    weights: npt.ArrayLike | None = None,
) -> FitResult:
    """Least-squares coefficients c minimising Σ_k w_k (g_k − Σ_t c_t f_t(x_k))².

    Parameters
    ----------
    x : (N,) or (N, d) array, or None
        Sample positions.  May be None when ``basis`` is a ready design matrix.
    g : (N,) or (N, C) array
        Sampled values; C channels (e.g. RGB) are fitted independently with the
        same basis.
    basis : sequence of n callables, or (N, n) design matrix F[k, t] = f_t(x_k)
    method : "normal" | "qr" | "svd"
        See the module docstring.  All three give the same answer on a
        well-conditioned problem.
    weights : (N,) array, optional
        w_k >= 0 (default 1).  Used by the orthogonal families, whose discrete
        orthogonality holds for quadrature weights.

    Returns
    -------
    FitResult (coeffs of shape (n,) or (n, C)).

    Emits :class:`IllConditionedWarning` when the solved system's condition
    number exceeds :data:`COND_WARN_THRESHOLD`.  Raises ValueError for bad
    shapes, NaN/Inf, fewer samples than basis functions, an unknown method, a
    basis that is numerically rank-deficient on the samples (method "qr"), or
    a normal matrix that is exactly singular (method "normal").  Method "svd"
    returns the minimum-norm solution of a rank-deficient problem instead.

    Examples
    --------
    A quadratic is recovered exactly by every method; noise-free data leave no residual.

    >>> import numpy as np
    >>> from prtkit.fitting import fit, polynomial_basis
    >>> x = np.linspace(-1.0, 1.0, 7)
    >>> g = 0.5 - x + 2 * x**2
    >>> [np.round(fit(x, g, polynomial_basis(2), method=m).coeffs, 10).tolist() for m in ("normal", "qr", "svd")]
    [[0.5, -1.0, 2.0], [0.5, -1.0, 2.0], [0.5, -1.0, 2.0]]
    >>> r = fit(x, np.stack([g, 2 * g], axis=1), polynomial_basis(2))  # two channels at once
    >>> r.coeffs.shape, bool(np.allclose(r.coeffs[:, 1], [1.0, -2.0, 4.0]))
    ((3, 2), True)
    """
    if method not in METHODS:
        raise ValueError(f"method: unknown method {method!r}, expected one of {', '.join(METHODS)}")
    F = _design(x, basis)
    n_samples, n = F.shape
    g = check_values(g, n_samples, "g")
    w = check_weights(weights, n_samples, "weights")
    if n_samples < n:
        raise ValueError(f"x: {n_samples} samples are fewer than the {n} basis functions; the fit is underdetermined")

    # Row scaling by √w turns the weighted problem into an ordinary one for QR/SVD.
    sw = None if w is None else np.sqrt(w)
    Fw = F if sw is None else F * sw[:, None]
    gw = g if sw is None else (g * sw[:, None] if g.ndim == 2 else g * sw)

    if method == "normal":
        A = Fw.T @ Fw
        b = Fw.T @ gw
        # The condition number of the A actually formed (n x n, cheap).  Past ~1e16 it
        # only says "all digits lost", which is all the warning needs.
        s = scipy.linalg.svdvals(A)
        cond = float("inf") if s[-1] <= 0 else float(s[0] / s[-1])
        rank = int(np.sum(s > s[0] * np.finfo(float).eps * n))
        _warn_if_ill(cond, cond, method)
        try:
            with warnings.catch_warnings():
                # Our IllConditionedWarning already reported it, with advice.
                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                c = scipy.linalg.solve(A, b, assume_a="sym")
        except (np.linalg.LinAlgError, scipy.linalg.LinAlgError):
            raise ValueError(
                "basis: the normal matrix is singular (the basis functions are linearly "
                "dependent on these samples); use method='svd'"
            ) from None
    elif method == "qr":
        Q, R = scipy.linalg.qr(Fw, mode="economic")
        s = scipy.linalg.svdvals(R)
        cond = _cond_from_singular(s)
        rank = int(np.sum(s > s[0] * np.finfo(float).eps * max(n_samples, n)))
        if rank < n:
            # Back-substitution through a (numerically) zero pivot returns huge garbage.
            raise ValueError(
                f"basis: numerically rank-deficient on these samples (rank {rank} < {n} "
                f"functions, they are linearly dependent there); use method='svd' for "
                f"the minimum-norm solution"
            )
        _warn_if_ill(np.sqrt(cond), cond, method)
        c = scipy.linalg.solve_triangular(R, Q.T @ gw)
    else:
        U, s, Vt = np.linalg.svd(Fw, full_matrices=False)
        cond = _cond_from_singular(s)
        keep = s > s[0] * np.finfo(float).eps * max(n_samples, n)
        rank = int(np.sum(keep))
        _warn_if_ill(np.sqrt(cond), cond, method)
        inv_s = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
        proj = U.T @ gw
        c = Vt.T @ (inv_s[:, None] * proj if proj.ndim == 2 else inv_s * proj)

    r = g - F @ c
    if w is None:
        rms = np.sqrt(np.mean(r * r, axis=0))
    else:
        rms = np.sqrt(np.tensordot(w, r * r, axes=(0, 0)) / w.sum())
    rms = float(rms) if np.ndim(rms) == 0 else rms
    return FitResult(coeffs=c, residual_rms=rms, cond=cond, method=method, rank=rank)


def line_normal_matrix(n_samples: int) -> FloatArray:
    """The seed's closed-form normal matrix for f(x) = a x + b at x = 1..N.

    [[Σx², Σx], [Σx, Σ1]] = [[N(1+N)(1+2N)/6, N(1+N)/2], [N(1+N)/2, N]]
    (slide "一次関数の最小二乗法 (3)").

    Examples
    --------
    >>> from prtkit.fitting import line_normal_matrix
    >>> line_normal_matrix(3).tolist()  # [[1 + 4 + 9, 1 + 2 + 3], [6, 3]]
    [[14.0, 6.0], [6.0, 3.0]]
    """
    N = float(check_int(n_samples, "n_samples", 2))
    return np.array([[N * (1 + N) * (1 + 2 * N) / 6, 0.5 * N * (1 + N)], [0.5 * N * (1 + N), N]])


def fit_line_seed(g: npt.ArrayLike) -> tuple[float | FloatArray, float | FloatArray]:
    """The seed's straight-line fit g_k ≈ a k + b for k = 1..N, returning (a, b).

    A transcription of the slide's C program: the sums Σx² and Σx come from
    the closed forms (:func:`line_normal_matrix`), b = (Σ x g, Σ g), and the
    2x2 system is solved by its explicit inverse (det = m00 m11 − m01 m10).
    ``g`` has shape (N,) with N >= 2, or (N, C) (then a and b have shape (C,)).

    Examples
    --------
    g = 2k + 1 at k = 1..4 gives a = 2, b = 1.

    >>> from prtkit.fitting import fit_line_seed
    >>> a, b = fit_line_seed([3.0, 5.0, 7.0, 9.0])
    >>> round(a, 10), round(b, 10)
    (2.0, 1.0)
    """
    g = check_finite(g, "g", (1, 2))
    n_samples = g.shape[0]
    if n_samples < 2:
        raise ValueError(f"g: a straight line needs at least 2 samples, got {n_samples}")
    m = line_normal_matrix(n_samples)
    x = np.arange(1, n_samples + 1, dtype=float)
    bx = np.tensordot(x, g, axes=(0, 0))
    by = g.sum(axis=0)
    det = 1.0 / (m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])
    im00, im01 = m[1, 1] * det, -m[0, 1] * det
    im10, im11 = -m[1, 0] * det, m[0, 0] * det
    a = im00 * bx + im01 * by
    b = im10 * bx + im11 * by
    if np.ndim(a) == 0:
        return float(a), float(b)
    return a, b
