# mypy: ignore-errors
"""A fused numba kernel for the summed log-visibility of blocker spheres (orders <= 4).

The numpy path of :func:`prtkit.sh.sphere_log_visibility` makes a dozen (V,)-sized temporaries per
blocker; per receiver and blocker the work is only ~100 flops (direction, angular radius, a table
lookup, 16 polynomial SH values), so the temporaries dominate.  This kernel does it in one pass per
receiver, in parallel over receivers, with the same formulas (the table interpolation of
``LogVisibilityTable.lookup`` and the Cartesian SH of ``_fast_basis``).  numba is imported on first
use; without it (or with ``PRTKIT_NUMBA=0``) :func:`sphere_log_sum` returns None and the caller
keeps the numpy path.  Checked against that path in tests/sh/test_sh_exponentiation.py.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

_KERNEL = None
_FAILED: str | None = None


def _compile():
    import numba

    def kernel(points, centers, radii, table, step, scale, out):
        n_recv = points.shape[0]
        n_blk = centers.shape[0]
        rows = table.shape[0]
        order = table.shape[1]
        a_max = step * (rows - 1)
        for v in numba.prange(n_recv):
            px, py, pz = points[v, 0], points[v, 1], points[v, 2]
            for k in range(n_blk):
                vx = centers[k, 0] - px
                vy = centers[k, 1] - py
                vz = centers[k, 2] - pz
                d = max(np.sqrt(vx * vx + vy * vy + vz * vz), 1e-300)
                alpha = min(np.arcsin(min(radii[k] / d, 1.0)), a_max)
                t = alpha / step
                i = min(int(t), rows - 2)
                w = t - i
                # The math frame (xm, ym, zm) = (z, x, y) of docs/conventions.md, as in _fast_basis.
                xm, ym, zm = vz / d, vx / d, vy / d
                # Defined before the branches: numba 0.68's parfor pass mis-compiled a square first
                # assigned inside ``if order > 2`` and read in ``if order > 3`` (tested against numpy).
                x2, y2, zz = xm * xm, ym * ym, zm * zm
                z0 = ((1.0 - w) * table[i, 0] + w * table[i + 1, 0]) * scale[0]
                out[v, 0] += 0.28209479177387814 * z0
                if order > 1:
                    z1 = ((1.0 - w) * table[i, 1] + w * table[i + 1, 1]) * scale[1]
                    c1 = 0.4886025119029199 * z1
                    out[v, 1] += c1 * ym
                    out[v, 2] += c1 * zm
                    out[v, 3] += c1 * xm
                if order > 2:
                    z2 = ((1.0 - w) * table[i, 2] + w * table[i + 1, 2]) * scale[4]
                    c2 = 1.0925484305920792 * z2
                    out[v, 4] += c2 * xm * ym
                    out[v, 5] += c2 * ym * zm
                    out[v, 7] += c2 * xm * zm
                    out[v, 6] += 0.31539156525252005 * (3.0 * zz - 1.0) * z2
                    out[v, 8] += 0.5462742152960396 * (x2 - y2) * z2
                if order > 3:
                    z3 = ((1.0 - w) * table[i, 3] + w * table[i + 1, 3]) * scale[9]
                    e3 = 0.5900435899266435 * z3
                    g3 = 0.4570457994644658 * z3 * (5.0 * zz - 1.0)
                    out[v, 9] += e3 * ym * (3.0 * x2 - y2)
                    out[v, 10] += 2.890611442640554 * z3 * xm * ym * zm
                    out[v, 11] += g3 * ym
                    out[v, 12] += 0.3731763325901154 * zm * (5.0 * zz - 3.0) * z3
                    out[v, 13] += g3 * xm
                    out[v, 14] += 1.445305721320277 * zm * (x2 - y2) * z3
                    out[v, 15] += e3 * xm * (x2 - 3.0 * y2)

    try:
        return numba.njit(parallel=True, cache=True)(kernel)
    except Exception:  # no writable cache location: compile in memory
        return numba.njit(parallel=True)(kernel)


def sphere_log_sum(
    points: np.ndarray, centers: np.ndarray, radii: np.ndarray, table: np.ndarray, step: float, scale: np.ndarray
) -> np.ndarray | None:
    """Summed zonal log-visibility rotated to each sphere, (V, order**2) float64; None without numba.

    points (V, 3), centers (K, 3), radii (K,) float64; ``table`` (rows, order) the zonal log* at
    angular radii ``step * i``; ``scale`` (order**2,) sqrt(4 pi / (2l + 1)) per coefficient.

    Examples
    --------
    Orders above 4 are left to numpy (the caller falls back when it returns None).

    >>> import numpy as np
    >>> from prtkit.sh.exponentiation_kernel import sphere_log_sum
    >>> z = np.zeros((4, 5))
    >>> print(sphere_log_sum(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1), z, 0.5, np.ones(25)))
    None
    """
    global _KERNEL, _FAILED
    order = table.shape[1]
    if order > 4 or os.environ.get("PRTKIT_NUMBA", "1") == "0" or _FAILED is not None:
        return None
    out = np.zeros((points.shape[0], order * order))
    try:
        if _KERNEL is None:
            _KERNEL = _compile()
        _KERNEL(points, centers, radii, np.ascontiguousarray(table), float(step), scale, out)
    except Exception as exc:  # ImportError, or a numba that does not work here: numpy does it
        _FAILED = f"{type(exc).__name__}: {exc}"
        warnings.warn(
            f"prtkit: numba unavailable ({_FAILED}); SH exponentiation in numpy", RuntimeWarning, stacklevel=2
        )
        return None
    return out
