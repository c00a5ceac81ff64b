"""CPCA of sparse wavelet transfer rows, one compression per row of a vertex (Liu, Sloan, Shum & Snyder 2004,
section 5: "we apply CPCA to each of the K transfer vector sets").

A glossy wavelet bake has R rows per vertex (an optional diffuse row, then the K BRDF terms), each a sparse
vector over the 6 N^2 Haar coefficients of the cube.  Row r of every vertex forms a set of V vectors; each set
is compressed on its own by :func:`prtkit.compress.compress_transfer` (Sloan 2003: x ~ m_c + sum_j w_j e_cj in
the vertex's cluster c), on the dense dequantised coefficients.  Relighting needs no decompression: per set
and cluster the mean and the principal vectors meet the top-K wavelet light once (only the light's K kept
coefficients are read), then per vertex M multiply-adds per colour (:func:`prtkit.relight.kernels.cpca`):

    y_r(v) = (m_c . L) + sum_j w_j(v) (e_cj . L).
"""

from __future__ import annotations

import numpy as np

from ..lights.wavelet import SparseLight, WaveletLight
from ..relight.kernels import cpca as cpca_relight
from ..wavelet import SparseTransfer
from .cpca import ITERATIONS, CompressedTransfer, compress_transfer


def row_set(transfer: SparseTransfer, rows_per_vertex: int, r: int) -> np.ndarray:
    """The dense dequantised coefficients (V, 6 N^2) float64 of row ``r`` of every vertex (rows v R + r).

    >>> from prtkit.wavelet import sparse_from_dense
    >>> dense = np.zeros((3, 2, 24))  # 3 vertices x 2 rows over the 6 x 2 x 2 coefficients
    >>> dense[:, 1, 5] = [1.0, 2.0, 3.0]
    >>> x = row_set(sparse_from_dense(dense.reshape(6, 1, 24), 32), 2, 1)
    >>> x.shape, x[:, 5].round(6).tolist(), float(abs(x).sum().round(6))
    ((3, 24), [1.0, 2.0, 3.0], 6.0)
    """
    big_r, m = int(rows_per_vertex), transfer.n_coefficients
    if transfer.channels != 1 or big_r < 1 or transfer.n_vertices % big_r or not 0 <= r < big_r:
        raise ValueError(f"transfer: expected V x {big_r} rows of one channel and 0 <= r < {big_r}, got r = {r}")
    cols = np.repeat(np.arange(m), np.diff(transfer.indptr))
    sel = transfer.rows % big_r == r
    rows = transfer.rows[sel]
    out = np.zeros((transfer.n_vertices // big_r, m))
    out[rows // big_r, cols[sel]] = transfer.values[sel].astype(np.float64) * transfer.step[rows]
    return out


def compress_wavelet_rows(
    transfer: SparseTransfer,
    rows_per_vertex: int,
    clusters: int,
    pca_components: int,
    *,
    bits: int = 32,
    iterations: int = ITERATIONS,
    seed: int = 0,
    on_iteration=None,
) -> tuple[CompressedTransfer, ...]:
    """One :class:`~prtkit.compress.CompressedTransfer` per row r of a vertex (R in all), each of shape
    (1, 6 N^2): row r's V vectors in ``clusters`` clusters of ``pca_components`` principal vectors.

    Examples
    --------
    Two rows per vertex, each set on a line through a point: one cluster and one vector reproduce it.

    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = np.linspace(0.0, 1.0, 6)[:, None]
    >>> dense = np.zeros((6, 2, 24))
    >>> dense[:, 0, 0], dense[:, 1, 3] = 1.0 + t[:, 0], 2.0 - t[:, 0]
    >>> sparse = sparse_from_dense(dense.reshape(12, 1, 24), 32)
    >>> cts = compress_wavelet_rows(sparse, 2, 1, 1)
    >>> len(cts), cts[0].shape, bool(np.allclose(cts[1].decompress()[:, 0, 3], 2.0 - t[:, 0], atol=1e-6))
    (2, (1, 24), True)
    """
    big_r = int(rows_per_vertex)
    out = []
    for r in range(big_r):
        x = row_set(transfer, big_r, r)
        ct = compress_transfer(
            x[:, None, :], clusters, pca_components, bits=bits, iterations=iterations, seed=seed,
            on_iteration=on_iteration,
        )  # fmt: skip
        out.append(ct)
    return tuple(out)


def cluster_light_wavelet(ct: CompressedTransfer, light: SparseLight | WaveletLight) -> tuple[np.ndarray, np.ndarray]:
    """Per-cluster products with the light's kept terms: mean (C, 3) and principal vectors (C, M, 3) float32,
    the weight scales folded in.  Summed over the terms in their order in float64, elementwise (no BLAS).

    One cluster of constant rows (mean e_0 scaled by 2), a light of radiance (1, 2, 3) on coefficient 0:

    >>> from prtkit.compress import compress_transfer
    >>> ct = compress_transfer(np.tile(np.eye(24)[0] * 2.0, (4, 1, 1)), 1, 0)
    >>> mean_l, basis_l = cluster_light_wavelet(ct, SparseLight(2, np.array([0]), np.array([[1.0, 2.0, 3.0]])))
    >>> mean_l.tolist(), basis_l.shape
    ([[2.0, 4.0, 6.0]], (1, 0, 3))
    """
    sparse = light.all_terms() if isinstance(light, WaveletLight) else light
    d = ct.dim
    if ct.shape != (1, d) or d != 6 * sparse.size * sparse.size:
        raise ValueError(f"light: cube size {sparse.size} does not match the compressed rows of length {d}")
    vecs = np.concatenate([ct.cluster_means()[:, None], ct.cluster_bases()], axis=1)  # (C, M + 1, D)
    cols = np.ascontiguousarray(vecs[:, :, sparse.indices].astype(np.float64))  # (C, M + 1, T)
    vals = np.asarray(sparse.values, dtype=np.float64)
    acc = np.zeros(cols.shape[:2] + (3,))
    for i in range(sparse.terms):
        acc += cols[:, :, i, None] * vals[i]
    mean_l, basis_l = acc[:, 0], acc[:, 1:]
    if ct.weight_scale is not None:
        basis_l = basis_l * ct.weight_scale[:, :, None]
    return mean_l.astype(np.float32), basis_l.astype(np.float32)


def relight_wavelet_cpca(cts, light: SparseLight | WaveletLight, backend: str = "auto") -> np.ndarray:
    """Row radiances y (V, R, 3) float32 straight from R compressed row sets (module docstring, Sloan 2003 eq. 4
    per set); ``backend`` of :func:`prtkit.relight.kernels.cpca`.

    >>> from prtkit.compress import compress_transfer
    >>> ct = compress_transfer(np.tile(np.eye(24)[0] * 2.0, (4, 1, 1)), 1, 0)
    >>> y = relight_wavelet_cpca([ct, ct], SparseLight(2, np.array([0]), np.array([[1.0, 2.0, 3.0]])))
    >>> y.shape, y[3, 1].tolist()
    ((4, 2, 3), [2.0, 4.0, 6.0])
    """
    out = []
    for ct in cts:
        mean_l, basis_l = cluster_light_wavelet(ct, light)
        out.append(cpca_relight(ct.labels, ct.weights, mean_l, basis_l, backend=backend))
    return np.stack(out, axis=1)


__all__ = ["cluster_light_wavelet", "compress_wavelet_rows", "relight_wavelet_cpca", "row_set"]
