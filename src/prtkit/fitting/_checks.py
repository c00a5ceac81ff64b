"""Argument checks shared by the fitting modules.

Every failure is a ``ValueError`` whose message starts with the argument's
name (``"g: contains NaN or Inf"``), the same style as :mod:`prtkit.sh`.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

#: The array type the fitting routines compute in and return.
FloatArray: TypeAlias = npt.NDArray[np.float64]


def check_int(value: object, name: str, lo: int = 1, hi: int | None = None) -> int:
    """Return ``value`` as int, requiring lo <= value (<= hi)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise ValueError(f"{name}: must be {rng}, got {v}")
    return v


def check_finite(arr: npt.ArrayLike, name: str, ndims: tuple[int, ...]) -> FloatArray:
    """Return ``arr`` as a float64 array whose ndim is one of ``ndims``, all finite, non-empty."""
    try:
        a = np.asarray(arr, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be read as a float array ({exc})") from None
    if a.ndim not in ndims:
        want = " or ".join(f"{d}-D" for d in ndims)
        raise ValueError(f"{name}: expected a {want} array, got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name}: is empty (shape {a.shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return a


def check_samples(x: npt.ArrayLike, name: str = "x") -> FloatArray:
    """Sample positions: shape (N,) or (N, d)."""
    return check_finite(x, name, (1, 2))


def check_values(g: npt.ArrayLike, n_samples: int, name: str = "g") -> FloatArray:
    """Sampled data: shape (N,) or (N, C) with N == ``n_samples``."""
    a = check_finite(g, name, (1, 2))
    if a.shape[0] != n_samples:
        raise ValueError(f"{name}: has {a.shape[0]} samples along axis 0, expected {n_samples}")
    return a


def check_weights(weights: npt.ArrayLike | None, n_samples: int, name: str = "weights") -> FloatArray | None:
    """Per-sample weights: None or shape (N,), finite, >= 0, not all zero."""
    if weights is None:
        return None
    w = check_finite(weights, name, (1,))
    if w.shape[0] != n_samples:
        raise ValueError(f"{name}: has length {w.shape[0]}, expected {n_samples} (one per sample)")
    if np.any(w < 0):
        raise ValueError(f"{name}: must be >= 0 (entry {int(np.argmin(w))} is {w.min():.6g})")
    if not np.any(w > 0):
        raise ValueError(f"{name}: all weights are zero")
    return w


def check_coeffs(coeffs: npt.ArrayLike, name: str = "coeffs", n: int | None = None) -> FloatArray:
    """Coefficients: shape (n,) or (n, C); if ``n`` is given the leading length must match."""
    c = check_finite(coeffs, name, (1, 2))
    if n is not None and c.shape[0] != n:
        raise ValueError(f"{name}: has {c.shape[0]} coefficients along axis 0, expected {n}")
    return c


def check_design(design: npt.ArrayLike, name: str = "design") -> FloatArray:
    """A ready design matrix F[k, t] = f_t(x_k): shape (N, n)."""
    return check_finite(design, name, (2,))
