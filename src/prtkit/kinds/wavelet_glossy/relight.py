"""Relighting a glossy wavelet bake toward an eye point (docs/wavelet.md, "Glossy wavelet bakes")."""

from __future__ import annotations

import numpy as np

from ...compress.wavelet_cpca import relight_wavelet_cpca
from ...errors import ParameterError
from ...lights.wavelet import SparseLight, WaveletLight
from ...relight.glossy import view_directions
from ...relight.wavelet_glossy import relight_wavelet_glossy, row_radiance, shade_wavelet_glossy
from ..base import refuse_params
from ..wavelet.relight import resolve_wavelet_light
from .model import WaveletGlossyBake


def relight_wavelet_glossy_bake(
    bake: WaveletGlossyBake, light: SparseLight | WaveletLight, eye, *, brdf_terms: int | None = None, **kw
) -> np.ndarray:
    """Exit radiance (V, 3) float32 toward ``eye`` under a wavelet light of the bake's cube size; ``brdf_terms``
    keeps the first K' of the bake's K terms (``kw``: backend, threads).  A compressed bake is relit from its
    CPCA sets without decompressing them (:func:`prtkit.compress.wavelet_cpca.relight_wavelet_cpca`)."""
    _check_size(bake, light)
    if bake.compressed is not None:
        y = wavelet_glossy_rows(bake, light, **kw)
        view = view_directions(bake.positions, eye)
        return shade_wavelet_glossy(
            y, bake.brdf, bake.normals, view, bake.diffuse, bake.specular, diffuse_row=bake.diffuse_row,
            brdf_terms=brdf_terms,
        )  # fmt: skip
    return relight_wavelet_glossy(
        bake.transfer, light, bake.brdf, bake.normals, bake.positions, eye, bake.diffuse, bake.specular,
        diffuse_row=bake.diffuse_row, brdf_terms=brdf_terms, **kw,
    )  # fmt: skip


def wavelet_glossy_rows(bake: WaveletGlossyBake, light: SparseLight | WaveletLight, **kw) -> np.ndarray:
    """The view-independent half of the relight: row radiances y (V, R, 3) float32, y_r = T_r . L (``kw``:
    backend, threads); :func:`prtkit.relight.wavelet_glossy.shade_wavelet_glossy` turns them toward an eye."""
    _check_size(bake, light)
    if bake.compressed is not None:
        return relight_wavelet_cpca(bake.compressed, light, backend=kw.get("backend", "auto"))
    return row_radiance(bake.transfer, light, bake.rows_per_vertex, **kw)


def _check_size(bake: WaveletGlossyBake, light) -> None:
    if light.size != bake.cube_size:
        raise ParameterError(
            "light",
            f"cube size {light.size} does not match the bake's cube size {bake.cube_size}; "
            f"re-project the light at cube size {bake.cube_size} (basis wavelet)",
        )


def relight(bake: WaveletGlossyBake, light, *, rotate=None, eye=None, set_name=None, terms=None, weighting=None):
    """The kind's relight: ``light`` a map (resampled on the bake's cube after ``rotate``) or a wavelet light .npz,
    cut to ``terms`` by ``weighting`` (as for wavelet bakes); ``eye`` the eye point (required)."""
    refuse_params("glossy wavelet bake", "SH bakes", set_name=set_name)
    if weighting == "transport" and bake.compressed is not None:
        raise ParameterError("weighting", "transport ranks by the sparse rows, which a compressed bake no longer has")
    if eye is None:
        raise ParameterError("eye", "a glossy wavelet bake is view-dependent; give the eye point")
    # resolve_wavelet_light reads the cube size and the transfer, which a glossy wavelet bake has too.
    light = resolve_wavelet_light(light, bake, terms, weighting, rotate)  # type: ignore[arg-type]
    return relight_wavelet_glossy_bake(bake, light, eye)
