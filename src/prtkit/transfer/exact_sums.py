"""Sums over a vertex's rays that are exact, so their bytes depend on no block size, thread count or CPU.

Each ray's basis values are rounded once onto a fixed-point grid (:func:`exact_terms`) on which every sum of
up to ``terms`` of them is exactly representable in float64; :func:`ray_sums` then adds what the rays
return in any order (a BLAS product, whatever its kernel) and gets the same bits.
"""

from __future__ import annotations

import math

import numpy as np


def exact_terms(basis: np.ndarray, terms: int) -> np.ndarray:
    """``basis`` (float64) rounded to multiples of one power of two, 2**-s with the largest s for which
    every sum of up to ``terms`` of its entries is an integer multiple of 2**-s below 2**52 * 2**-s:
    exactly representable in float64, so every such sum is exact, in any order.

    The rounding moves an entry by at most 2**-(s+1) < max|basis| * terms * 2**-51 (1e-13 of the largest
    for 256 rays): far below float32's resolution, where the transfer is stored.

    Examples
    --------
    On the fixed-point grid sums are exact, so their order does not matter.

    >>> import numpy as np
    >>> from prtkit.transfer.exact_sums import exact_terms
    >>> b = exact_terms(np.array([0.1, 0.2, 0.3, 1e-20]), 4)
    >>> bool(np.all(np.abs(b - [0.1, 0.2, 0.3, 0.0]) < 1e-15)), bool((b[0] + b[1]) + b[2] == b[0] + (b[1] + b[2]))
    (True, True)
    >>> 0.1 + 0.2 + 0.3 == 0.1 + (0.2 + 0.3)  # unlike plain floats
    False
    """
    b = np.asarray(basis, dtype=np.float64)
    top = float(np.max(np.abs(b))) if b.size else 0.0
    if top == 0.0 or not math.isfinite(top):
        return b
    # |entry| < 2**e and a sum of `terms` entries < 2**(t + e): s = 52 - t - e keeps 2**52 units.
    s = 52 - max(1, int(terms) - 1).bit_length() - math.frexp(top)[1]
    if -1022 <= s <= 1022:
        # Scaling by a power of two that is itself a normal float: each product is the exact value
        # b 2**s correctly rounded (exact unless it falls below the normal range), as ldexp's is: the same
        # bits without np.ldexp's slow loop (this runs once per traced block, for every block).
        return np.rint(b * math.ldexp(1.0, s)) * math.ldexp(1.0, -s)
    return np.ldexp(np.rint(np.ldexp(b, s)), -s)


def ray_sums(vis: np.ndarray, basis: np.ndarray, *, on_grid: bool = False) -> np.ndarray:
    """Each vertex's sum of the ``basis`` rows (R, K) of its visible rays, ``vis`` (V, R): (V, K) float64.

    The sum is exact: the basis is first rounded to a fixed-point grid (:func:`exact_terms`) on which
    every partial sum of up to R terms is representable in float64, so each addition is exact and the
    result is the same whatever the summation order.  A vertex's sum is thus a function of its own
    rays alone: not of the other vertices of the call (how the vertices were cut into blocks, how many
    workers traced them), nor of the CPU, the BLAS library or its threads, though a BLAS product does
    the work.  The plain product ``vis @ basis`` in float32 (what the bakers did before) is not: BLAS
    picks its summation order by the matrix shape and the CPU's kernels, so a vertex's float32 sum
    changed with the block it was traced in.  Every diffuse baker (in memory, streamed, distributed)
    sums with this.

    ``on_grid=True``: ``basis`` is ``exact_terms(basis, R)`` already, used as it is (a baker rounds its
    basis once, not once per block; rounding a rounded basis again need not leave it unchanged).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.exact_sums import exact_terms, ray_sums
    >>> vis = np.array([[True, False, True], [False, False, False]])
    >>> b = np.array([[1.0, 2.0], [10.0, 20.0], [100.0, 200.0]])
    >>> ray_sums(vis, b).tolist()
    [[101.0, 202.0], [0.0, 0.0]]
    >>> bool(np.array_equal(ray_sums(vis, exact_terms(b, 3), on_grid=True), ray_sums(vis, b)))
    True
    """
    v = np.asarray(vis, dtype=bool)
    b = np.asarray(basis, dtype=np.float64)
    if v.ndim != 2 or b.ndim != 2 or v.shape[1] != b.shape[0]:
        raise ValueError(f"ray_sums: expected vis (V, R) and basis (R, K), got {v.shape} and {b.shape}")
    return v.astype(np.float64) @ (b if on_grid else exact_terms(b, b.shape[0]))


__all__ = ["exact_terms", "ray_sums"]
