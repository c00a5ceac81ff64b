"""Fitting SH vectors with N zonal-harmonic lobes: axes by L-BFGS from good starts, coefficients by least squares.

For each vertex, minimise over the N unit axes

    E(a_1 .. a_N) = min_z || f - sum_i zh(a_i, z_i) ||^2                 (2)

(Sloan, Luna & Snyder 2005, section 4.2), the inner minimum being the
linear least squares of :func:`prtkit.sh.zonal.solve_coeffs`.  Because the
coefficients are optimal, the gradient of (2) with respect to an axis is
the partial derivative at fixed z (variable projection, Golub & Pereyra
1973): dE/da_i = -2 sum_k r_k sqrt(4 pi / (2l+1)) z_il dY_k/da.

Lobes are added one at a time.  Lobe k starts at the best of: the
single-lobe optimum of the residual of the first k-1 lobes, searched over a
fixed set of directions with the closed form (the band-1 direction of f for
the first lobe, Sloan et al. 2005 section 4.1), and the normal; then all k
axes are refined together by scipy's L-BFGS-B.  Each vertex keeps the
better of its start and its refined axes, and lobe k's start contains the
fit with k-1 lobes, so the error never increases with N and never exceeds
the normal-aligned lobe's.

Vertices are optimised in chunks (one L-BFGS-B call minimises the sum of
their errors, whose gradient separates by vertex); each vertex's f is
normalised to unit length for the optimisation, so no vertex dominates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, order_of
from .basis import bands, eval_basis
from .params import FIT_ITERATIONS
from .sampling import fibonacci
from .zonal import (
    _zh_to_sh,
    band1_axis,
    band_scale,
    band_sum,
    eval_axes,
    single_lobe_coeffs,
    solve_coeffs,
    unit_axes,
    zh_to_sh,
)

#: Most lobes :func:`fit_zonal` fits.
MAX_LOBES = 4
#: Directions searched for the single-lobe optimum of a residual (a start, refined by L-BFGS).
SEARCH_DIRECTIONS = 256
_FD_STEP = 1e-6


@dataclass
class ZonalFit:
    """Result of :func:`fit_zonal`.

    axes (V, N, 3) unit; coeffs (V, N, order, C); error (V,) squared L2 error of the fit;
    energy (V,) squared L2 norm of the input (so error / energy is the relative squared error).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import ZonalFit
    >>> fit = ZonalFit(np.zeros((2, 1, 3)), np.zeros((2, 1, 2)), np.array([1.0, 0.0]), np.array([3.0, 1.0]))
    >>> fit.relative_rms  # sqrt(1 / 4)
    0.5
    """

    axes: FloatArray
    coeffs: FloatArray
    error: FloatArray
    energy: FloatArray

    @property
    def relative_rms(self) -> float:
        """sqrt(sum error / sum energy) over all vertices (0 for an all-zero input).

        >>> ZonalFit(np.zeros((1, 1, 3)), np.zeros((1, 1, 2)), np.array([0.0]), np.array([0.0])).relative_rms
        0.0
        """
        e = float(self.energy.sum())
        return math.sqrt(float(self.error.sum()) / e) if e > 0 else 0.0


def tangent_basis(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors (..., 3) completing the unit vectors ``a`` to an orthonormal basis.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh.zonal_fit import tangent_basis
    >>> a = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, 0.8]])
    >>> t1, t2 = tangent_basis(a)
    >>> B = np.stack([a, t1, t2], axis=1)  # (2, 3, 3) rows a, t1, t2
    >>> bool(np.allclose(B @ B.transpose(0, 2, 1), np.eye(3)))
    True
    """
    helper = np.where(np.abs(a[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    t1 = np.cross(a, helper)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    return t1, np.cross(a, t1)


def objective(f: FloatArray, axes: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Error (2) per vertex (V,), its gradient (V, N, 3) along the sphere at each axis, and the coefficients.

    f : (V, order**2, C); axes : (V, N, 3) unit.  The gradient is tangent to
    the sphere; its Y_lm derivatives are central differences along two
    tangent directions (step 1e-6, error ~1e-10 relative).

    Examples
    --------
    At the axis of an exact single lobe the error and its gradient vanish.

    >>> import numpy as np
    >>> from prtkit.sh import zh_to_sh
    >>> from prtkit.sh.zonal_fit import objective
    >>> a = np.array([[[0.6, 0.0, 0.8]]])
    >>> f = zh_to_sh(a, np.array([[[[1.0], [0.5], [0.25]]]]))  # (1, 9, 1)
    >>> err, grad, z = objective(f, a)
    >>> err.shape, grad.shape, z.shape
    ((1,), (1, 1, 3), (1, 1, 3, 1))
    >>> bool(err[0] < 1e-12), bool(np.abs(grad).max() < 1e-6)
    (True, True)
    """
    order = order_of(f.shape[1])
    s1, s2 = tangent_basis(axes)
    h = _FD_STEP
    # One basis evaluation for the axes and the four finite-difference points.
    y_all = eval_axes(np.stack([axes, axes + h * s1, axes - h * s1, axes + h * s2, axes - h * s2]), order)
    y = y_all[0]
    z = solve_coeffs(f, axes, y)
    r = f - _zh_to_sh(axes, z, y)
    err = np.einsum("vkc,vkc->v", r, r)
    k_band = bands(order)
    # w[v, i, k] = sum_c r_kc z_i,l(k),c sqrt(4pi/(2l+1))
    w = np.einsum("vkc,vikc->vik", r, z[:, :, k_band, :]) * band_scale(order)[k_band]
    grad = np.zeros_like(axes)
    for j, s in enumerate((s1, s2)):
        dy = (y_all[1 + 2 * j] - y_all[2 + 2 * j]) / (2 * h)
        grad += (-2.0 * np.einsum("vik,vik->vi", w, dy))[..., None] * s
    return err, grad, z


def _errors(f: FloatArray, axes: FloatArray) -> FloatArray:
    z = solve_coeffs(f, axes)
    r = f - zh_to_sh(axes, z)
    out: FloatArray = np.einsum("vkc,vkc->v", r, r)
    return out


def best_single_axis(f: FloatArray, normals: FloatArray) -> FloatArray:
    """The best of a fixed search set of directions, the band-1 direction (both signs) and the normal
    for ONE lobe fitting f (V, order**2, C), by the closed form: maximise
    sum_l (4 pi / (2l+1)) sum_c (sum_m f_lm Y_lm(a))^2.  Returns (V, 3).

    Examples
    --------
    For one exact lobe the band-1 candidate is the best direction.

    >>> import numpy as np
    >>> from prtkit.sh import zh_to_sh
    >>> from prtkit.sh.zonal_fit import best_single_axis
    >>> a = np.array([[[0.6, 0.0, 0.8]]])
    >>> f = zh_to_sh(a, np.array([[[[1.0], [0.5], [0.25]]]]))
    >>> bool(np.allclose(best_single_axis(f, np.array([[0.0, 1.0, 0.0]])), [[0.6, 0.0, 0.8]]))
    True
    """
    order = order_of(f.shape[1])
    v = f.shape[0]
    dirs = fibonacci(SEARCH_DIRECTIONS).dirs
    cands = [np.broadcast_to(dirs[None], (v,) + dirs.shape)]
    if order > 1:
        b = band1_axis(f, normals)
        cands += [b[:, None], -b[:, None]]
    cands.append(normals[:, None])
    cand = np.concatenate(cands, axis=1)  # (V, D, 3)
    y = eval_basis(cand.reshape(-1, 3), order).reshape(v, cand.shape[1], order * order)
    proj = np.einsum("vdk,vkc,kl->vdlc", y, f, band_sum(order))
    gain = np.einsum("vdlc,l->vd", proj**2, band_scale(order) ** 2)
    best: FloatArray = cand[np.arange(v), np.argmax(gain, axis=1)]
    return best


def _refine(f: FloatArray, axes0: FloatArray, iterations: int) -> FloatArray:
    """L-BFGS-B on the axes of one chunk, in a chart around the start: a = normalize(a0 + d1 t1 + d2 t2)."""
    from scipy.optimize import minimize

    t1, t2 = tangent_basis(axes0)
    shape = axes0.shape[:2] + (2,)

    def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
        d = x.reshape(shape)
        u = axes0 + d[..., :1] * t1 + d[..., 1:] * t2
        nu = np.linalg.norm(u, axis=-1, keepdims=True)
        err, grad, _ = objective(f, u / nu)
        g = np.stack([np.einsum("vij,vij->vi", grad, t1), np.einsum("vij,vij->vi", grad, t2)], -1) / nu
        return float(err.sum()), g.ravel()

    res = minimize(
        fun,
        np.zeros(int(np.prod(shape))),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": iterations, "gtol": 1e-11, "ftol": 1e-15, "maxcor": 20},
    )
    d = res.x.reshape(shape)
    u = axes0 + d[..., :1] * t1 + d[..., 1:] * t2
    out: FloatArray = u / np.linalg.norm(u, axis=-1, keepdims=True)
    return out


def fit_zonal(
    f: npt.ArrayLike,
    lobes: int,
    normals: npt.ArrayLike | None = None,
    *,
    iterations: int = FIT_ITERATIONS,
    chunk: int = 512,
    callback: Callable[[int], None] | None = None,
) -> ZonalFit:
    """Fit each SH vector with ``lobes`` zonal-harmonic lobes (Sloan, Luna & Snyder 2005, section 4).

    Parameters
    ----------
    f : (V, order**2) or (V, order**2, C) SH vectors (e.g. transfer in each vertex's local frame).
    lobes : 1 .. MAX_LOBES.
    normals : (V, 3) unit vectors, a start for every lobe (default +Y: the normal of a local frame).
    iterations : L-BFGS-B iterations per lobe added and chunk.
    chunk : vertices optimised together in one L-BFGS-B call.
    callback : called with the number of vertices done after each chunk of each lobe (progress).

    Returns
    -------
    ZonalFit; coeffs (V, N, order) for 2-D input, (V, N, order, C) otherwise.

    Examples
    --------
    One lobe fits a single zonal lobe exactly: its axis and coefficients come
    back (``iterations=0`` keeps this fast; the closed-form start is already exact).

    >>> import numpy as np
    >>> from prtkit.sh import fit_zonal, zh_to_sh
    >>> f = zh_to_sh([[[0.6, 0.0, 0.8]]], [[[1.0, 0.5, 0.25]]])  # (V=1, 9)
    >>> fit = fit_zonal(f, 1, iterations=0)
    >>> fit.axes.shape, fit.coeffs.shape
    ((1, 1, 3), (1, 1, 3))
    >>> bool(np.allclose(fit.axes[0, 0], [0.6, 0.0, 0.8])), bool(np.allclose(fit.coeffs[0, 0], [1.0, 0.5, 0.25]))
    (True, True)
    >>> fit.relative_rms < 1e-6
    True
    """
    fa = np.asarray(f, dtype=np.float64)
    flat = fa.ndim == 2
    if flat:
        fa = fa[..., None]
    try:
        ok = fa.ndim == 3 and fa.shape[0] > 0 and order_of(fa.shape[1]) > 0
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"f: expected shape (V, order**2[, C]) with V >= 1, got {np.shape(f)}")
    if not np.all(np.isfinite(fa)):
        raise ValueError("f: contains NaN or Inf")
    if isinstance(lobes, bool) or not isinstance(lobes, (int, np.integer)) or not 1 <= lobes <= MAX_LOBES:
        raise ValueError(f"lobes: must be 1..{MAX_LOBES}, got {lobes!r}")
    if not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise ValueError(f"iterations: must be an integer >= 0, got {iterations!r}")
    if not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk: must be a positive integer, got {chunk!r}")
    v = fa.shape[0]
    nrm = np.tile([0.0, 1.0, 0.0], (v, 1)) if normals is None else unit_axes(normals, "normals")
    if nrm.shape != (v, 3):
        raise ValueError(f"normals: expected shape ({v}, 3), got {nrm.shape}")
    energy = np.einsum("vkc,vkc->v", fa, fa)
    scale = np.sqrt(np.where(energy > 0, energy, 1.0))
    fn = fa / scale[:, None, None]
    axes = np.zeros((v, 0, 3))
    for k in range(1, lobes + 1):
        if k == 1:
            resid = fn
        else:
            resid = fn - zh_to_sh(axes, solve_coeffs(fn, axes))
        cand = [best_single_axis(resid, nrm), nrm]
        errs = [_errors(fn, np.concatenate([axes, c[:, None]], 1)) for c in cand]
        pick = np.argmin(np.stack(errs), axis=0)
        start = np.concatenate([axes, np.where((pick == 0)[:, None], cand[0], cand[1])[:, None]], 1)
        start_err = np.minimum(errs[0], errs[1])
        refined = start.copy()
        if iterations > 0:
            for s in range(0, v, chunk):
                sl = slice(s, min(v, s + chunk))
                refined[sl] = _refine(fn[sl], start[sl], int(iterations))
                if callback is not None:
                    callback(sl.stop - sl.start)
        better = _errors(fn, refined) < start_err
        axes = np.where(better[:, None, None], refined, start)
    z = solve_coeffs(fa, axes)
    err = np.einsum("vkc,vkc->v", fa - zh_to_sh(axes, z), fa - zh_to_sh(axes, z))
    if flat:
        z = z[..., 0]
    return ZonalFit(axes, z, err, energy)


def normal_aligned_fit(f: npt.ArrayLike, normals: npt.ArrayLike | None = None) -> ZonalFit:
    """One lobe along the normal (+Y by default) with its closed-form coefficients: the baseline of
    :func:`fit_zonal` (what a fit without axis optimisation gives).

    Examples
    --------
    A lobe along the normal fits exactly; a tilted one leaves an error.

    >>> import numpy as np
    >>> from prtkit.sh import normal_aligned_fit, zh_to_sh
    >>> up = normal_aligned_fit(zh_to_sh([[[0.0, 1.0, 0.0]]], [[[1.0, 0.5, 0.25]]]))
    >>> up.axes.tolist(), up.relative_rms < 1e-12
    ([[[0.0, 1.0, 0.0]]], True)
    >>> tilted = normal_aligned_fit(zh_to_sh([[[1.0, 0.0, 0.0]]], [[[1.0, 0.5, 0.25]]]))
    >>> bool(tilted.relative_rms > 0.1)
    True
    """
    fa = np.asarray(f, dtype=np.float64)
    flat = fa.ndim == 2
    if flat:
        fa = fa[..., None]
    v = fa.shape[0]
    nrm = np.tile([0.0, 1.0, 0.0], (v, 1)) if normals is None else unit_axes(normals, "normals")
    z = single_lobe_coeffs(fa, nrm)[:, None]
    d = fa - zh_to_sh(nrm[:, None], z)
    err = np.einsum("vkc,vkc->v", d, d)
    return ZonalFit(nrm[:, None].copy(), z[..., 0] if flat else z, err, np.einsum("vkc,vkc->v", fa, fa))
