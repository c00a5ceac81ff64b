"""Spherical sample sets with quadrature weights, to go with :func:`prtkit.sh.project`.

Every function returns a :class:`SampleSet`: unit directions (N, 3) in the
glTF frame and weights (N,) in steradians that sum to the measure of the
sampled domain (4 pi for the sphere, 2 pi for a hemisphere).

* :func:`stratified` -- jittered stratification of (cos theta, phi), unbiased
  Monte Carlo (Shirley & Chiu style equal-area strata).
* :func:`fibonacci` -- spherical Fibonacci points (Gonzalez 2010, "Measurement
  of areas on a sphere using Fibonacci and latitude-longitude lattices"),
  equal weights.
* :func:`gauss_legendre` -- product Gauss-Legendre x uniform-phi rule, exact
  for band-limited integrands of degree < 2 * n_theta (so exact for products of
  SH up to that degree).  The reference quadrature used in the tests.
* :func:`from_weighted` -- user-given directions and weights, checked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_dirs


@dataclass(frozen=True)
class SampleSet:
    """Directions (N, 3) and quadrature weights (N,) in steradians.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import SampleSet
    >>> s = SampleSet(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), np.full(2, 2 * np.pi))
    >>> len(s), bool(np.isclose(s.weights.sum(), 4 * np.pi))
    (2, True)
    """

    dirs: FloatArray
    weights: FloatArray

    def __len__(self) -> int:
        return int(self.dirs.shape[0])


def _from_angles(cos_t: FloatArray, phi: FloatArray) -> FloatArray:
    # theta from +Y, phi from +Z toward +X (docs/conventions.md).
    sin_t = np.sqrt(np.clip(1.0 - cos_t * cos_t, 0.0, None))
    return np.stack([sin_t * np.sin(phi), cos_t, sin_t * np.cos(phi)], axis=-1)


def _check_count(n: object, name: str = "n") -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name}: expected a positive integer sample count, got {n!r}")
    return int(n)


def stratified(n: int, rng: np.random.Generator | int | None = 0) -> SampleSet:
    """About ``n`` jittered samples on an s x 2s grid in (cos theta, phi), s = round(sqrt(n/2)).

    Equal-area strata, one uniform jittered point each, so every weight is
    4 pi / N exactly and the estimator is unbiased.

    Examples
    --------
    32 samples fill a 4 x 8 grid of equal-area strata.

    >>> import numpy as np
    >>> from prtkit.sh import stratified
    >>> s = stratified(32, rng=1)
    >>> len(s), bool(np.isclose(s.weights.sum(), 4 * np.pi))
    (32, True)
    >>> bool(np.allclose(np.linalg.norm(s.dirs, axis=1), 1))
    True
    """
    n = _check_count(n)
    rng = np.random.default_rng(rng)
    s = max(1, int(round(math.sqrt(n / 2.0))))
    i, j = np.meshgrid(np.arange(s), np.arange(2 * s), indexing="ij")
    u = (i.ravel() + rng.random(i.size)) / s
    v = (j.ravel() + rng.random(j.size)) / (2 * s)
    dirs = _from_angles(1.0 - 2.0 * u, 2.0 * math.pi * v)
    return SampleSet(dirs, np.full(dirs.shape[0], 4.0 * math.pi / dirs.shape[0]))


def fibonacci(n: int) -> SampleSet:
    """``n`` spherical Fibonacci points, each with weight 4 pi / n.

    Examples
    --------
    The integral of y**2 over the sphere is 4 pi / 3.

    >>> import numpy as np
    >>> from prtkit.sh import fibonacci
    >>> s = fibonacci(200)
    >>> bool(np.isclose(s.weights.sum(), 4 * np.pi))
    True
    >>> bool(abs(s.weights @ s.dirs[:, 1] ** 2 - 4 * np.pi / 3) < 1e-3)
    True
    """
    n = _check_count(n)
    k = np.arange(n) + 0.5
    golden = (1.0 + math.sqrt(5.0)) / 2.0
    cos_t = 1.0 - 2.0 * k / n
    phi = 2.0 * math.pi * np.mod(k / golden, 1.0)
    return SampleSet(_from_angles(cos_t, phi), np.full(n, 4.0 * math.pi / n))


def gauss_legendre(n_theta: int, n_phi: int | None = None) -> SampleSet:
    """Product rule: Gauss-Legendre in cos(theta) x ``n_phi`` uniform azimuths.

    Integrates exactly any spherical polynomial of degree <= 2*n_theta - 1
    when n_phi >= 2*n_theta (the default).  For the product of SH of orders
    a and b, use n_theta >= (a + b) / 2.

    Examples
    --------
    Exact (to rounding) for polynomials of degree <= 2 n_theta - 1: the integral of
    y**2 is 4 pi / 3 and of x**2 y**2 is 4 pi / 15.

    >>> import numpy as np
    >>> from prtkit.sh import gauss_legendre
    >>> q = gauss_legendre(3)
    >>> len(q), bool(np.isclose(q.weights.sum(), 4 * np.pi))
    (18, True)
    >>> x, y = q.dirs[:, 0], q.dirs[:, 1]
    >>> bool(np.isclose(q.weights @ y**2, 4 * np.pi / 3)), bool(np.isclose(q.weights @ (x * y) ** 2, 4 * np.pi / 15))
    (True, True)
    """
    n_theta = _check_count(n_theta, "n_theta")
    n_phi = 2 * n_theta if n_phi is None else _check_count(n_phi, "n_phi")
    x, w = np.polynomial.legendre.leggauss(n_theta)
    phi = (np.arange(n_phi) + 0.5) * (2.0 * math.pi / n_phi)
    ct, ph = np.meshgrid(x, phi, indexing="ij")
    wt = np.repeat(w, n_phi) * (2.0 * math.pi / n_phi)
    return SampleSet(_from_angles(ct.ravel(), ph.ravel()), wt)


def from_weighted(dirs: npt.ArrayLike, weights: npt.ArrayLike) -> SampleSet:
    """Wrap user-given unit directions (N, 3) and non-negative weights (N,) in steradians.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import from_weighted
    >>> s = from_weighted([[0.0, 1.0, 0.0]], [2 * np.pi])  # one sample for the upper hemisphere
    >>> len(s), s.weights.tolist()
    (1, [6.283185307179586])
    >>> from_weighted([[0.0, 2.0, 0.0]], [1.0])
    Traceback (most recent call last):
    ...
    ValueError: dirs: directions must be unit vectors (row 0 has length 2)
    """
    d, _ = check_dirs(dirs, "dirs")
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (d.shape[0],):
        raise ValueError(f"weights: expected shape ({d.shape[0]},), got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights: must be finite and non-negative")
    return SampleSet(d, w)
