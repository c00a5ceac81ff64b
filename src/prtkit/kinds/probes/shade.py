"""Shading anything in the volume from a probe grid: leak-aware trilinear interpolation, then irradiance.

For a point x with unit normal n (docs/probes.md, "Shading"):

1. Interpolation.  g = (x - lo) / cell - 1/2 in grid units (probe (i, j, k) sits at g = (i, j, k)),
   clamped to the probes' box; the 8 probes c of the cell around g get the trilinear weights
   t_c = prod_a (f_a or 1 - f_a).  With ``leak="validity"`` an invalid probe's weight is 0; with
   ``leak="chebyshev"`` (default) also, as DDGI (Majercik et al. 2019), for d = x - p_c, r = |d|, the mean
   mu and mean square mu2 of the probe's hit distances in the octahedral texel toward d/r:
   w_c *= (s^2 / (s^2 + (r - mu)^2))^3 when r > mu (s^2 = max(mu2 - mu^2, (mu / 50)^2)): a probe
   whose rays toward x stop before x (a wall between) fades out; and, given normals, the wrap term
   w_c *= ((1 + n . (p_c - x) / r) / 2)^2 + 0.2.  L(x) = sum_c w_c L_c / sum_c w_c (0 when every weight
   is 0).  ``leak="none"``: plain trilinear.
2. Irradiance (Ramamoorthi & Hanrahan 2001, eq. 7-9): E(x, n) = sum_lm h_l A_l L_lm(x) y_lm(n) with the
   clamped-cosine factors A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4, A_l (odd l > 1) = 0, and h_l a window
   against ringing (``prtkit.sh.window``: hanning, lanczos or none).  A white diffuse surface reflects E / pi.

Under a constant unit radiance in an open sky, E = pi (L_00 = 2 sqrt(pi), A_0 y_00 = pi / (2 sqrt(pi))).
"""

from __future__ import annotations

import numpy as np

from ... import sh
from ...errors import ParameterError
from ...transfer.probes import oct_texel
from .model import ProbeBake

LEAKS = ("chebyshev", "validity", "none")


def _check_points(points, name: str) -> np.ndarray:
    x = np.asarray(points, dtype=np.float64)
    x = x[None] if x.ndim == 1 else x
    if x.ndim != 2 or x.shape[1] != 3 or not np.all(np.isfinite(x)):
        raise ParameterError(name, f"expected finite (N, 3), got shape {np.shape(points)}")
    return x


def cell_weights(bake: ProbeBake, points) -> tuple[np.ndarray, np.ndarray]:
    """The plain trilinear weights: probe rows (N, 8) int64 and weights (N, 8) float64 (rows sum to 1)."""
    x = _check_points(points, "points")
    counts = np.asarray(bake.counts)
    cell = bake.cell()
    safe = np.where(cell > 0, cell, 1.0)
    g = np.where(cell > 0, (x - bake.bounds[0]) / safe - 0.5, 0.0)
    g = np.clip(g, 0.0, counts - 1.0)
    i0 = np.minimum(np.floor(g).astype(np.int64), np.maximum(counts - 2, 0))
    f = g - i0
    i1 = np.minimum(i0 + 1, counts - 1)
    rows, weights = [], []
    for c in range(8):
        bits = [(c >> a) & 1 for a in range(3)]
        ix = [np.where(bits[a], i1[:, a], i0[:, a]) for a in range(3)]
        w = np.ones(len(x))
        for a in range(3):
            w = w * np.where(bits[a], f[:, a], 1.0 - f[:, a])
        rows.append((ix[0] * counts[1] + ix[1]) * counts[2] + ix[2])
        weights.append(w)
    return np.stack(rows, 1), np.stack(weights, 1)


def probe_weights(bake: ProbeBake, points, normals=None, leak: str = "chebyshev"):
    """Probe rows (N, 8) and normalised weights (N, 8) for ``points`` (see the module docstring, step 1)."""
    if leak not in LEAKS:
        raise ParameterError("leak", f"unknown {leak!r} (expected one of {', '.join(LEAKS)})")
    x = _check_points(points, "points")
    rows, w = cell_weights(bake, x)
    if leak != "none":
        w = w * bake.valid[rows]
    if leak == "chebyshev":
        d = x[:, None, :] - bake.positions[rows]  # (N, 8, 3) from each probe to x
        r = np.sqrt((d * d).sum(2))
        unit = np.where(r[..., None] > 0, d / np.where(r > 0, r, 1.0)[..., None], [0.0, 1.0, 0.0])
        tex = oct_texel(unit.reshape(-1, 3), bake.depth_size).reshape(rows.shape)
        mu, mu2 = bake.depth[rows, tex, 0].astype(np.float64), bake.depth[rows, tex, 1].astype(np.float64)
        var = np.maximum(mu2 - mu * mu, (mu / 50.0) ** 2 + 1e-12)
        cheb = np.where(r > mu, var / (var + (r - mu) ** 2), 1.0)
        w = w * cheb**3
        if normals is not None:
            n = _check_points(normals, "normals")
            if n.shape != x.shape:
                raise ParameterError("normals", f"expected {x.shape} like the points, got {n.shape}")
            cos = -(unit * n[:, None, :]).sum(2)
            w = w * (((1.0 + cos) * 0.5) ** 2 + 0.2)
    total = w.sum(1, keepdims=True)
    return rows, np.where(total > 0, w / np.where(total > 0, total, 1.0), 0.0)


def interpolate(bake: ProbeBake, values, points, normals=None, leak: str = "chebyshev") -> np.ndarray:
    """Per-probe ``values`` (P, ...) interpolated at ``points`` (N, 3): (N, ...) float64."""
    v = np.asarray(values, dtype=np.float64)
    if v.shape[:1] != (bake.n_probes,):
        raise ParameterError("values", f"expected one row per probe ({bake.n_probes}), got shape {v.shape}")
    rows, w = probe_weights(bake, points, normals, leak)
    return np.einsum("nc,nc...->n...", w, v[rows])


def probe_irradiance(
    bake: ProbeBake,
    incident,
    points,
    normals,
    *,
    window: str = "none",
    width: float | None = None,
    leak: str = "chebyshev",
) -> np.ndarray:
    """Irradiance E (N, C) at ``points`` with unit ``normals`` from the probes' ``incident`` SH (P, n^2, C)
    (:func:`prtkit.kinds.probes.relight_probes`); see the module docstring, step 2."""
    inc = np.asarray(incident, dtype=np.float64)
    n2 = bake.order * bake.order
    if inc.ndim != 3 or inc.shape[:2] != (bake.n_probes, n2):
        raise ParameterError("incident", f"expected ({bake.n_probes}, {n2}, C), got shape {inc.shape}")
    n = _check_points(normals, "normals")
    length = np.sqrt((n * n).sum(1))
    if np.any(np.abs(length - 1.0) > 1e-3):
        raise ParameterError("normals", "must be unit vectors")
    lx = interpolate(bake, inc, points, n, leak)  # (N, n^2, C)
    factors = sh.clamped_cosine(bake.order) * sh.window(bake.order, window, width)
    e = sh.convolve(lx.transpose(1, 0, 2), factors)  # (n^2, N, C)
    y = sh.eval_basis(n / length[:, None], bake.order)  # (N, n^2)
    return np.einsum("nk,knc->nc", y, e)
