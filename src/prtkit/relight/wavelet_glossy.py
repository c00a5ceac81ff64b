"""Relighting a glossy wavelet bake (separable BRDF, Liu et al. 2004; docs/wavelet.md, "Glossy wavelet bakes").

Per vertex, the R rows of its transfer (:mod:`prtkit.transfer.wavelet_glossy`) meet the K-term wavelet light
in the sparse dot product of the diffuse path (:func:`prtkit.relight.wavelet.relight_wavelet`), giving
y_r = T_r . L (3 colours each); then, with wo the unit direction toward the eye in the vertex's local frame,

    B = D y_0 + S sum_{k < K'} g_k(wo) y_{d + k}        (d = 1 with a diffuse row, else 0; K' <= K)

summed in the order of k.  ``brdf_terms`` K' keeps the first K' terms of the factorisation (its best
rank-K' approximation: the SVD's terms are nested).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..lights.wavelet import SparseLight, WaveletLight
from ..transfer.separable_brdf import SeparableBRDF
from ..transfer.tangent_frames import local_frames, to_local
from ..wavelet import SparseTransfer
from .glossy import view_directions
from .wavelet import relight_wavelet


def row_radiance(transfer: SparseTransfer, light: SparseLight | WaveletLight, rows_per_vertex: int, **kw) -> np.ndarray:
    """y (V, R, 3) float32: every row's dot product with the light (``kw``: backend, threads of relight_wavelet)."""
    r = int(rows_per_vertex)
    if r < 1 or transfer.n_vertices % r or transfer.channels != 1:
        raise ValueError(f"transfer: expected V x {r} rows of one channel, got {transfer.n_vertices} rows")
    return relight_wavelet(transfer, light, **kw).reshape(-1, r, 3)


def shade_wavelet_glossy(
    y: np.ndarray,
    brdf: SeparableBRDF,
    normals,
    view,
    diffuse,
    specular,
    *,
    diffuse_row: bool = True,
    brdf_terms: int | None = None,
) -> np.ndarray:
    """Exit radiance (V, 3) float32 from the row radiances ``y`` (V, R, 3) and unit view directions (V, 3)."""
    k_all = brdf.terms
    k = k_all if brdf_terms is None else brdf_terms
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= k_all:
        raise ParameterError("brdf_terms", f"expected an integer in 1..{k_all} (the bake's terms), got {brdf_terms!r}")
    d0 = int(bool(diffuse_row))
    if y.ndim != 3 or y.shape[1] != k_all + d0 or y.shape[2] != 3:
        raise ValueError(f"y: expected shape (V, {k_all + d0}, 3), got {y.shape}")
    frames = local_frames(np.asarray(normals, dtype=np.float32).astype(np.float64))
    wo = to_local(frames, np.asarray(view, dtype=np.float64))
    g = brdf.view(wo)  # (V, K)
    spec = np.zeros((y.shape[0], 3))
    for j in range(int(k)):
        spec += g[:, j : j + 1] * y[:, d0 + j].astype(np.float64)
    out = np.asarray(specular, dtype=np.float64).reshape(1, 3) * spec
    if d0:
        out += np.asarray(diffuse, dtype=np.float64).reshape(1, 3) * y[:, 0].astype(np.float64)
    return out.astype(np.float32)


def relight_wavelet_glossy(
    transfer: SparseTransfer,
    light: SparseLight | WaveletLight,
    brdf: SeparableBRDF,
    normals,
    positions,
    eye,
    diffuse,
    specular,
    *,
    diffuse_row: bool = True,
    brdf_terms: int | None = None,
    backend: str = "auto",
    threads: int | None = None,
) -> np.ndarray:
    """Exit radiance (V, 3) float32 toward the eye point ``eye`` (3,) of a glossy wavelet transfer (module docstring).

    transfer : V (K + diffuse_row) rows of one channel; light : the wavelet light (its K terms, or all);
    diffuse, specular : D and S, 3 linear values each; brdf_terms : use the first K' <= K BRDF terms.
    """
    view = view_directions(positions, eye)
    y = row_radiance(transfer, light, brdf.terms + int(bool(diffuse_row)), backend=backend, threads=threads)
    return shade_wavelet_glossy(
        y, brdf, normals, view, diffuse, specular, diffuse_row=diffuse_row, brdf_terms=brdf_terms
    )


__all__ = ["relight_wavelet_glossy", "row_radiance", "shade_wavelet_glossy"]
