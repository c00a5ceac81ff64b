"""CPCA of a glossy wavelet bake, one compression per row of a vertex (Liu et al. 2004, section 5;
:mod:`prtkit.compress.wavelet_cpca`): the ``prtkit compress`` of this kind."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...compress.cpca import ITERATIONS
from ...compress.wavelet_cpca import compress_wavelet_rows
from ...errors import ParameterError
from ...wavelet import SparseTransfer, value_dtype
from .model import WaveletGlossyBake, validate_wavelet_glossy


def empty_rows(t: SparseTransfer) -> SparseTransfer:
    """A transfer of ``t``'s cube size, bits and row count with no entries (what a compressed bake keeps)."""
    m = 6 * t.size * t.size
    return SparseTransfer(
        t.size, t.n_vertices, t.channels, t.bits, np.zeros(m + 1, np.int64), np.zeros(0, np.int32),
        np.zeros(0, value_dtype(t.bits)), np.zeros(t.n_vertices * t.channels, np.float32),
    )  # fmt: skip


def compress_wavelet_glossy_bake(
    bake: WaveletGlossyBake,
    clusters: int,
    pca_components: int,
    *,
    bits: int = 16,
    iterations: int = ITERATIONS,
    seed: int = 0,
    on_iteration=None,
) -> WaveletGlossyBake:
    """The bake with each of its R row sets CPCA-compressed (``clusters`` clusters of ``pca_components``
    vectors; ``bits`` 8, 16 or 32); its sparse rows are dropped.  ParameterError (``clusters``, ``pca``) when
    they exceed the vertices or the 6 N^2 coefficients; already compressed: ParameterError (``bake``).

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh
    >>> from prtkit.transfer import BakeOptions
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_glossy_mesh(quad, BakeOptions(mode="unshadowed", quiet=True), brdf_terms=2,
    ...                              brdf_resolution=8, cube_size=4)
    >>> small = compress_wavelet_glossy_bake(b, 2, 1)
    >>> len(small.compressed), small.compressed[0].n_clusters, small.transfer.nnz
    (3, 2, 0)
    """
    if bake.compressed is not None:
        raise ParameterError("bake", "is already compressed; compress the original bake")
    v, m = bake.n_vertices, bake.transfer.n_coefficients
    if isinstance(clusters, bool) or not 1 <= int(clusters) <= v:
        raise ParameterError("clusters", f"expected 1..{v} (the bake's vertices), got {clusters!r}")
    if isinstance(pca_components, bool) or not 0 <= int(pca_components) <= m:
        raise ParameterError("pca", f"expected 0..{m} (the cube's coefficients), got {pca_components!r}")
    cts = compress_wavelet_rows(
        bake.transfer, bake.rows_per_vertex, int(clusters), int(pca_components), bits=bits,
        iterations=iterations, seed=seed, on_iteration=on_iteration,
    )  # fmt: skip
    cpca = {"clusters": int(clusters), "pca": int(pca_components), "bits": int(bits), "seed": int(seed)}
    meta = {**bake.meta, "cpca": cpca}
    out = replace(bake, transfer=empty_rows(bake.transfer), compressed=cts, meta=meta)
    return validate_wavelet_glossy(out)
