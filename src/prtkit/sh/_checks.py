"""Argument checks shared by the SH modules: every failure is a ValueError naming the argument."""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

#: The array type every SH routine computes in and returns.
FloatArray: TypeAlias = npt.NDArray[np.float64]

#: Tolerance on |d| - 1 for a direction to count as a unit vector.
UNIT_TOL = 1e-5


def check_order(order: object, name: str = "order", max_order: int | None = None) -> int:
    """``order`` as an int after checking it is an integer in 1 .. ``max_order``; ValueError naming ``name``.

    Examples
    --------
    >>> from prtkit.sh import check_order
    >>> check_order(3)
    3
    >>> check_order(0, "light order")
    Traceback (most recent call last):
    ...
    ValueError: light order: order must be 1 or more, got 0
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer order, got {order!r}")
    if order < 1 or (max_order is not None and order > max_order):
        hi = f"..{max_order}" if max_order is not None else " or more"
        raise ValueError(f"{name}: order must be 1{hi}, got {order}")
    return int(order)


def order_of(n_coefficients: int) -> int:
    """The SH order n of ``n_coefficients`` = n**2 coefficients (bands 0..n-1): the one place an order is
    derived from an array's shape.  ValueError naming the parameter when the count is not a positive square.

    >>> order_of(16), order_of(1)
    (4, 1)
    """
    n = int(n_coefficients)
    order = math.isqrt(n) if n > 0 else 0
    if order < 1 or order * order != n:
        raise ValueError(f"n_coefficients: {n} is not order**2 for an SH order >= 1")
    return order


def check_dirs(dirs: npt.ArrayLike, name: str = "dirs") -> tuple[FloatArray, bool]:
    """Return (dirs as (N,3) float64, was_single_vector)."""
    d = np.asarray(dirs, dtype=np.float64)
    single = d.ndim == 1
    if single:
        d = d[None, :]
    if d.ndim != 2 or d.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3) or (3,), got {np.shape(dirs)}")
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{name}: contains NaN or Inf")
    norm = np.linalg.norm(d, axis=1)
    bad = np.abs(norm - 1.0) > UNIT_TOL
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"{name}: directions must be unit vectors (row {i} has length {norm[i]:.6g})")
    return d, single


def check_coeffs(coeffs: npt.ArrayLike, name: str = "coeffs") -> tuple[FloatArray, int]:
    """Return (coeffs as float64 array with leading axis order**2, order)."""
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim < 1:
        raise ValueError(f"{name}: expected an array with a leading axis of length order**2")
    n = c.shape[0]
    try:
        order = order_of(n)
    except ValueError:
        raise ValueError(f"{name}: leading length {n} is not order**2 for any order") from None
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return c, order


def check_rotation(R: npt.ArrayLike, name: str = "R") -> FloatArray:
    """``R`` (3, 3) or a stack (..., 3, 3) as float64 after checking it is a proper rotation (det +1).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import check_rotation
    >>> check_rotation(np.eye(3)).shape
    (3, 3)
    >>> check_rotation(np.diag([1.0, 1.0, -1.0]))
    Traceback (most recent call last):
    ...
    ValueError: R: matrix is a reflection (det < 0), not a rotation
    """
    r = np.asarray(R, dtype=np.float64)
    if r.shape[-2:] != (3, 3):
        raise ValueError(f"{name}: expected a 3x3 rotation matrix (or a stack (..., 3, 3)), got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{name}: contains NaN or Inf")
    eye = np.eye(3)
    err = np.abs(np.einsum("...ji,...jk->...ik", r, r) - eye).max()
    if err > 1e-5:
        raise ValueError(f"{name}: matrix is not orthonormal (|R^T R - I| = {err:.3g})")
    if np.any(np.linalg.det(r) < 0):
        raise ValueError(f"{name}: matrix is a reflection (det < 0), not a rotation")
    return r
