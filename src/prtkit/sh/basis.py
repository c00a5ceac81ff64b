"""Real, orthonormal spherical harmonics in prtkit's convention.

Convention (written down once in docs/conventions.md and tested in
tests/sh/test_sh_basis.py):

* Frame: glTF's, right-handed, +Y up.  The SH polar axis is +Y, so zonal
  harmonics are symmetric about "up" and a rotation about the up axis only
  mixes the m / -m pair of each band.
* Spherical angles: theta = acos(y) from +Y, phi = atan2(x, z) measured from
  +Z towards +X.  In the usual z-up "math" frame this is the cyclic relabelling
  (x_m, y_m, z_m) = (z, x, y).
* Index k = l * (l + 1) + m for band l >= 0 and -l <= m <= l.  An SH of
  *order* n holds bands 0 .. n-1, i.e. n**2 coefficients.
* Sign: no Condon-Shortley phase.  Every function is positive along the
  direction where its Cartesian monomial is positive:

      Y_0   = 0.282095
      Y_1   = 0.488603 x            (l=1, m=-1)
      Y_2   = 0.488603 y            (l=1, m= 0)
      Y_3   = 0.488603 z            (l=1, m=+1)
      Y_4   = 1.092548 x z          (l=2, m=-2)
      Y_5   = 1.092548 x y          (l=2, m=-1)
      Y_6   = 0.315392 (3 y^2 - 1)  (l=2, m= 0)
      Y_7   = 1.092548 y z          (l=2, m=+1)
      Y_8   = 0.546274 (z^2 - x^2)  (l=2, m=+2)

  which is the common graphics convention (Ramamoorthi & Hanrahan 2001,
  three.js, Sloan's "Stupid SH tricks" up to the CS phase) in the relabelled
  frame.  Relative to scipy's complex Y_l^m (which carries the CS phase):
  Y_{l,m>0} = sqrt(2) (-1)^m Re Y_l^m, Y_{l,m<0} = sqrt(2) (-1)^m Im Y_l^|m|.

Evaluation uses the fully normalised associated-Legendre recurrence (no
factorials, stable to high order) with the azimuthal part kept as the
polynomial Re/Im (x_m + i y_m)^m, so there is no division by sin(theta) and
no atan2.  References: Press et al., Numerical Recipes 3rd ed. section 6.7;
Sloan, "Stupid Spherical Harmonics (SH) Tricks", GDC 2008, appendix.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_dirs, check_order

#: Largest order supported by :func:`eval_basis` (bands 0..MAX_ORDER-1).
MAX_ORDER = 32


def sh_index(l: int, m: int) -> int:
    """Flat index k = l(l+1)+m of band ``l``, degree ``m``.

    Examples
    --------
    >>> from prtkit.sh import sh_index
    >>> sh_index(0, 0), sh_index(1, -1), sh_index(2, 2)  # k = l(l+1)+m
    (0, 1, 8)
    """
    if l < 0 or abs(m) > l:
        raise ValueError(f"sh_index: need l >= 0 and |m| <= l, got l={l}, m={m}")
    return l * (l + 1) + m


@overload
def band_of(k: int | np.integer) -> int: ...
@overload
def band_of(k: npt.NDArray[np.integer]) -> npt.NDArray[np.int_] | int: ...
def band_of(k: npt.NDArray[np.integer] | int | np.integer) -> npt.NDArray[np.int_] | int:
    """Band l of flat index k (inverse of :func:`sh_index` for l).

    An int for a scalar k (or a 0-d array), an int array of k's shape otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import band_of, sh_index
    >>> band_of(sh_index(3, -2))
    3
    >>> band_of(np.arange(9)).tolist()
    [0, 1, 1, 1, 2, 2, 2, 2, 2]
    """
    return np.floor(np.sqrt(np.asarray(k))).astype(int) if np.ndim(k) else int(math.isqrt(int(k)))


def bands(order: int) -> npt.NDArray[np.int_]:
    """Array (order**2,) holding the band l of every coefficient.

    Examples
    --------
    >>> from prtkit.sh import bands
    >>> bands(3).tolist()  # band l repeats 2l+1 times
    [0, 1, 1, 1, 2, 2, 2, 2, 2]
    """
    check_order(order, "order")
    return np.repeat(np.arange(order), 2 * np.arange(order) + 1)


def eval_basis(dirs: npt.ArrayLike, order: int) -> FloatArray:
    """Evaluate all real SH of ``order`` at unit directions.

    Parameters
    ----------
    dirs : array_like (N, 3) or (3,)
        Unit vectors in the glTF frame.  Non-unit input raises ValueError.
    order : int
        1 .. MAX_ORDER; returns order**2 functions (bands 0..order-1).

    Returns
    -------
    ndarray (N, order**2) float64 (or (order**2,) for a single direction),
    column k = l(l+1)+m.

    Examples
    --------
    Y_00 = 1 / sqrt(4 pi) everywhere and band 1 is 0.488603 (x, y, z); by the
    addition theorem each band sums to (2l+1) / (4 pi) in squares.

    >>> import numpy as np
    >>> from prtkit.sh import eval_basis
    >>> y = eval_basis([0.0, 1.0, 0.0], 2)
    >>> y.shape, np.round(y, 6).tolist()
    ((4,), [0.282095, 0.0, 0.488603, 0.0])
    >>> d = np.array([[0.6, 0.0, 0.8], [0.0, -1.0, 0.0]])
    >>> y = eval_basis(d, 3)
    >>> y.shape
    (2, 9)
    >>> bool(np.allclose((y[:, 4:9] ** 2).sum(1), 5 / (4 * np.pi)))
    True
    """
    check_order(order, "order", MAX_ORDER)
    d, single = check_dirs(dirs, "dirs")
    # Cyclic relabel into the math frame whose polar axis is glTF +Y.
    xm, ym, zm = d[:, 2], d[:, 0], d[:, 1]
    n = d.shape[0]
    out = np.empty((n, order * order))
    inv4pi = 1.0 / (4.0 * math.pi)

    # cm, sm = Re, Im of (xm + i ym)^m, updated as m grows.
    cm = np.ones(n)
    sm = np.zeros(n)
    # qmm = normalised P_m^m / sin^m(theta) (kept without the sin^m factor).
    qmm = np.full(n, math.sqrt(inv4pi))
    for m in range(order):
        if m > 0:
            qmm = qmm * math.sqrt((2 * m + 1) / (2.0 * m))
            cm, sm = xm * cm - ym * sm, xm * sm + ym * cm
        scale_c = cm * math.sqrt(2.0) if m else None
        scale_s = sm * math.sqrt(2.0) if m else None
        # q_prev2 is first read at l = m + 2, after the shift at l = m + 1 has set it.
        q_prev2 = q_prev = qmm
        for l in range(m, order):
            if l == m:
                q = qmm
            elif l == m + 1:
                q = math.sqrt(2 * m + 3) * zm * qmm
            else:
                a = math.sqrt((4.0 * l * l - 1.0) / (l * l - m * m))
                b = math.sqrt(((l - 1.0) ** 2 - m * m) / (4.0 * (l - 1.0) ** 2 - 1.0))
                q = a * (zm * q_prev - b * q_prev2)
            if l > m:
                q_prev2, q_prev = q_prev, q
            base = l * (l + 1)
            if m == 0:
                out[:, base] = q
            else:
                out[:, base + m] = q * scale_c
                out[:, base - m] = q * scale_s
    return out[0] if single else out


def reconstruct(coeffs: npt.ArrayLike, dirs: npt.ArrayLike) -> FloatArray:
    """Evaluate the SH expansion ``coeffs`` at ``dirs``.

    coeffs : (order**2,) or (order**2, C); dirs : (N, 3) unit vectors.
    Returns (N,) or (N, C).

    Examples
    --------
    Reconstructing the coefficients of Y_2 (0.488603 y) gives that function back.

    >>> import numpy as np
    >>> from prtkit.sh import reconstruct
    >>> c = np.array([0.0, 0.0, 1.0, 0.0])
    >>> np.round(reconstruct(c, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]), 6).tolist()
    [0.488603, -0.488603, 0.0]
    >>> reconstruct(np.ones((4, 3)), [[0.0, 0.0, 1.0]]).shape  # (N, C)
    (1, 3)
    """
    c, order = check_coeffs(coeffs, "coeffs")
    if c.ndim not in (1, 2):
        raise ValueError(f"coeffs: expected shape (order**2,) or (order**2, C), got {c.shape}")
    y = eval_basis(dirs, order)
    return y @ c


def project(values: npt.ArrayLike, dirs: npt.ArrayLike, weights: npt.ArrayLike, order: int) -> FloatArray:
    """Project sampled values onto SH by quadrature: c_k = sum_i w_i f_i Y_k(d_i).

    values : (N,) or (N, C); dirs : (N, 3) unit vectors; weights : (N,)
    quadrature weights in steradians (they should sum to ~4 pi over the sphere,
    or to the measure of the sampled region); order : 1..MAX_ORDER.
    Returns (order**2,) or (order**2, C).

    Examples
    --------
    The constant 1 projects onto Y_00 = 1 / sqrt(4 pi) alone: c_0 = sqrt(4 pi).

    >>> import numpy as np
    >>> from prtkit.sh import gauss_legendre, project
    >>> q = gauss_legendre(4)
    >>> c = project(np.ones(len(q.dirs)), q.dirs, q.weights, order=2)
    >>> bool(np.isclose(c[0], np.sqrt(4 * np.pi))), bool(np.allclose(c[1:], 0))
    (True, True)
    """
    v = np.asarray(values, dtype=np.float64)
    d, _ = check_dirs(dirs, "dirs")
    w = np.asarray(weights, dtype=np.float64)
    if v.ndim not in (1, 2) or v.shape[0] != d.shape[0]:
        raise ValueError(f"values: expected shape ({d.shape[0]},) or ({d.shape[0]}, C), got {v.shape}")
    if w.shape != (d.shape[0],):
        raise ValueError(f"weights: expected shape ({d.shape[0]},), got {w.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("values: contains NaN or Inf")
    if not np.all(np.isfinite(w)):
        raise ValueError("weights: contains NaN or Inf")
    y = eval_basis(d, order)
    if v.ndim == 1:
        return y.T @ (w * v)
    return y.T @ (w[:, None] * v)
