"""Non-linear approximation of a wavelet light: keep its K largest terms (Ng 2003, section 5).

Each frame the light's Haar coefficients Lhat (C, 6 N^2) are ranked and
only the K best are kept, the rest set to zero.  The rank of coefficient i
is its colour magnitude ||Lhat_i||_2 (over channels) times a weight w_i:

* ``"none"``: w_i = 1 (the L2-optimal choice for the light alone);
* ``"area"``: w_i = solid angle (sr) of the support of basis function i,
  which favours coarse, wide features (Ng's best in practice: the relit
  error, not the light's error, is what is seen);
* ``"transport"``: w_i = the average magnitude of transport coefficient i
  over the mesh (given, e.g. :meth:`SparseTransfer.column_weights`), which
  favours the terms the scene actually responds to.

All channels share the K indices, so the sparse product touches K columns.
Ties are broken by the lower index (a stable sort), so the result is
deterministic.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..errors import ParameterError
from .cube import FloatArray, IntArray, check_cube_size
from .haar import support_solid_angles

WEIGHTINGS = ("none", "area", "transport")


def check_terms(terms: object, size: int) -> int:
    """``terms`` as an int in 1..6 N^2, else ValueError (a :class:`~prtkit.errors.ParameterError`).

    Examples
    --------
    A cube of size 2 has 6 x 2 x 2 = 24 coefficients.

    >>> from prtkit.wavelet import check_terms
    >>> check_terms(24, 2)
    24
    >>> check_terms(25, 2)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: terms: must be between 1 and 6 N^2 = 24 for cube size 2, got 25
    """
    total = 6 * check_cube_size(size) ** 2
    if isinstance(terms, bool) or not isinstance(terms, (int, np.integer)):
        raise ParameterError("terms", f"expected an integer in 1..{total}, got {terms!r}")
    if not 1 <= int(terms) <= total:
        raise ParameterError("terms", f"must be between 1 and 6 N^2 = {total} for cube size {size}, got {int(terms)}")
    return int(terms)


def selection_weights(size: int, weighting: str, transport: npt.ArrayLike | None = None) -> FloatArray:
    """Weights (6 N^2,) of the ranking for ``weighting`` (see the module docstring).

    Examples
    --------
    ``"area"`` weights are the support solid angles: the six scaling coefficients
    span a whole face, 4 pi / 6 sr each.

    >>> import numpy as np
    >>> from prtkit.wavelet import selection_weights
    >>> w = selection_weights(2, "area")
    >>> w.shape, bool(np.allclose(w.reshape(6, 4)[:, 0], 4 * np.pi / 6))
    ((24,), True)
    >>> selection_weights(2, "none").tolist() == [1.0] * 24
    True
    """
    n = check_cube_size(size)
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    if weighting == "none":
        return np.ones(6 * n * n)
    if weighting == "area":
        return support_solid_angles(n).reshape(-1)
    if transport is None:
        raise ValueError("weighting 'transport' needs the transport weights (e.g. SparseTransfer.column_weights())")
    w = np.asarray(transport, dtype=np.float64)
    if w.shape != (6 * n * n,):
        raise ValueError(f"transport weights: expected shape ({6 * n * n},) for cube size {n}, got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("transport weights: must be finite and >= 0")
    return w


def top_k(
    coeffs: npt.ArrayLike,
    terms: int,
    weighting: str = "area",
    transport: npt.ArrayLike | None = None,
) -> tuple[IntArray, FloatArray]:
    """The K best terms of a light: (indices (K,) int64 ascending, values (K, C)).

    coeffs : (C, 6 N^2) or (6 N^2,) Haar coefficients of the light (radiance).
    A 1-D input is one channel, values (K, 1).

    Examples
    --------
    The K terms of largest magnitude (unweighted here), returned in index order.

    >>> import numpy as np
    >>> from prtkit.wavelet import top_k
    >>> c = np.zeros(24)
    >>> c[[3, 10, 17]] = [0.5, -2.0, 1.0]
    >>> idx, val = top_k(c, 2, weighting="none")
    >>> idx.tolist(), val.tolist()
    ([10, 17], [[-2.0], [1.0]])
    """
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim == 1:
        c = c[None, :]
    if c.ndim != 2:
        raise ValueError(f"coeffs: expected shape (C, 6 N^2), got {c.shape}")
    n = _size_of(c.shape[1])
    k = check_terms(terms, n)
    w = selection_weights(n, weighting, transport)
    score = np.sqrt((c * c).sum(axis=0)) * w
    order = np.argsort(-score, kind="stable")[:k]
    idx = np.sort(order).astype(np.int64)
    return idx, np.ascontiguousarray(c[:, idx].T)


def truncate(
    coeffs: npt.ArrayLike, terms: int, weighting: str = "area", transport: npt.ArrayLike | None = None
) -> FloatArray:
    """Dense (C, 6 N^2) copy of ``coeffs`` with all but the K best terms set to zero.

    Examples
    --------
    All but the K best terms are zeroed; the kept ones are unchanged.

    >>> import numpy as np
    >>> from prtkit.wavelet import truncate
    >>> c = np.arange(24, dtype=float)
    >>> t = truncate(c, 3, weighting="none")
    >>> t.shape, np.nonzero(t)[0].tolist(), t[21:].tolist()
    ((24,), [21, 22, 23], [21.0, 22.0, 23.0])
    """
    c = np.asarray(coeffs, dtype=np.float64)
    c2 = c[None, :] if c.ndim == 1 else c
    idx, val = top_k(c2, terms, weighting, transport)
    out = np.zeros_like(c2)
    out[:, idx] = val.T
    return out.reshape(c.shape)


def _size_of(n_coeffs: int) -> int:
    n = int(round((n_coeffs / 6) ** 0.5))
    if 6 * n * n != n_coeffs:
        raise ValueError(f"coeffs: {n_coeffs} coefficients is not 6 N^2 for any cube size N")
    return check_cube_size(n, "cube size")


__all__ = ["WEIGHTINGS", "check_terms", "selection_weights", "top_k", "truncate"]
