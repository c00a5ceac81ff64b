"""Quantised sparse wavelet transfer and its dot product with a K-term light (Ng 2003, sections 5-6).

Quantisation: each row r of the transfer (one vertex and channel, 6 N^2
Haar coefficients) gets a step Delta_r = max_i |T_ri| / q_max with
q_max = 2^(bits-1) - 1, and T_ri is stored as the integer q = rint(T_ri /
Delta_r), so |T_ri - q Delta_r| <= Delta_r / 2 and |q| <= q_max.  Entries
with q = 0 are dropped: that is where the sparsity comes from (Ng reports
about 10 % non-zero at 7 bits, 3 % at 6 bits for 6 x 64 x 64 cubes).
``bits`` is 6, 7 or 8 (int8 storage), 16 (int16) or 32 (float32 values,
Delta = 1, only exact zeros dropped).

Storage is by coefficient (compressed sparse columns): the entries of
coefficient i are ``rows[indptr[i]:indptr[i+1]]`` (row = vertex * C +
channel, ascending) and ``values[...]``.  Relighting with a K-term light
then reads exactly the K columns it needs, nothing else (Ng 2003 section
6 stores the transport matrix the same way):

    B[v, c] = Delta_{v,c'} * sum_{i in K} q[v c', i] Lhat[i, c]

with c' = c for 3-channel transfer and c' = 0 for 1-channel transfer.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt
from scipy import sparse as sp

from .approx import _size_of
from .cube import FloatArray, IntArray, check_cube_size

BITS = (6, 7, 8, 16, 32)


def check_bits(bits: object) -> int:
    """``bits`` as an int if it is one of :data:`BITS`, else ValueError."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or int(bits) not in BITS:
        raise ValueError(f"bits: expected one of {', '.join(map(str, BITS))}, got {bits!r}")
    return int(bits)


def value_dtype(bits: int) -> np.dtype[np.generic]:
    """Storage dtype of quantised values: int8 up to 8 bits, int16 for 16, float32 for 32."""
    b = check_bits(bits)
    return np.dtype(np.int8 if b <= 8 else np.int16 if b == 16 else np.float32)


def quantize(x: npt.ArrayLike, bits: int) -> tuple[npt.NDArray[np.generic], FloatArray]:
    """Quantise rows: (q (R, M) of :func:`value_dtype`, step (R,) float64) with x ~= q * step[:, None].

    x : (R, M) real.  For ``bits`` = 32 the values are float32 and the step is 1.
    """
    b = check_bits(bits)
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"x: expected shape (rows, coefficients), got {a.shape}")
    if b == 32:
        return a.astype(np.float32), np.ones(a.shape[0])
    qmax = 2 ** (b - 1) - 1
    peak = np.abs(a).max(axis=1) if a.shape[1] else np.zeros(a.shape[0])
    step = peak / qmax
    safe = np.where(step > 0, step, 1.0)
    q = np.clip(np.rint(a / safe[:, None]), -qmax, qmax).astype(value_dtype(b))
    return q, step


@dataclass(frozen=True)
class SparseTransfer:
    """Quantised wavelet transfer of V vertices x C channels, stored by coefficient (CSC).

    size: cube face size N; channels: C (1 or 3); bits: see :data:`BITS`;
    indptr: (6 N^2 + 1,) int64; rows: (nnz,) int32 (vertex * C + channel);
    values: (nnz,) int8 | int16 | float32 (q); step: (V * C,) float32,
    the quantisation step of each row (the transfer is q * step,
    dimensionless: albedo/pi x visibility x cosine integrated over texels,
    then Haar-transformed).
    """

    size: int
    n_vertices: int
    channels: int
    bits: int
    indptr: IntArray
    rows: npt.NDArray[np.int32]
    values: npt.NDArray[np.generic]
    step: npt.NDArray[np.float32]

    def __post_init__(self) -> None:
        n = check_cube_size(self.size)
        check_bits(self.bits)
        m = 6 * n * n
        if self.channels not in (1, 3):
            raise ValueError(f"channels: must be 1 or 3, got {self.channels!r}")
        if self.indptr.shape != (m + 1,) or self.indptr[0] != 0 or np.any(np.diff(self.indptr) < 0):
            raise ValueError(
                f"indptr: expected a non-decreasing ({m + 1},) array from 0, got shape {self.indptr.shape}"
            )
        nnz = int(self.indptr[-1])
        if self.rows.shape != (nnz,) or self.values.shape != (nnz,):
            raise ValueError(f"rows, values: expected shape ({nnz},), got {self.rows.shape}, {self.values.shape}")
        if self.step.shape != (self.n_vertices * self.channels,):
            raise ValueError(f"step: expected shape ({self.n_vertices * self.channels},), got {self.step.shape}")

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1])

    @property
    def n_coefficients(self) -> int:
        return 6 * self.size * self.size

    @property
    def nonzero_fraction(self) -> float:
        """Stored entries / dense entries (V C 6 N^2)."""
        return self.nnz / max(1, self.n_vertices * self.channels * self.n_coefficients)

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays (indptr, rows, values, step)."""
        return int(self.indptr.nbytes + self.rows.nbytes + self.values.nbytes + self.step.nbytes)

    def to_dense(self) -> FloatArray:
        """Dequantised dense coefficients (V, C, 6 N^2) float64 (for tests and small meshes)."""
        out = np.zeros((self.n_vertices * self.channels, self.n_coefficients))
        cols = np.repeat(np.arange(self.n_coefficients), np.diff(self.indptr))
        out[self.rows, cols] = self.values.astype(np.float64) * self.step[self.rows]
        return out.reshape(self.n_vertices, self.channels, self.n_coefficients)

    def column_weights(self) -> FloatArray:
        """Mean |T_ri| over rows (6 N^2,): the weights of ``weighting="transport"``."""
        cols = np.repeat(np.arange(self.n_coefficients), np.diff(self.indptr))
        mag = np.abs(self.values.astype(np.float64)) * self.step[self.rows]
        out: FloatArray = np.bincount(cols, weights=mag, minlength=self.n_coefficients) / max(
            1, self.n_vertices * self.channels
        )
        return out

    @cached_property
    def _relight_form(self) -> tuple[IntArray, npt.NDArray[np.float32], sp.csc_matrix]:
        """The dequantised form the dot product reads, built once: dense columns apart.

        Coefficients stored for at least a quarter of the rows (the coarse ones, which a
        top-K light picks first) are kept as dense float32 rows of ``dense`` (one per
        such coefficient, ``slot[i]`` its row or -1); the others stay a float32 CSC matrix.
        """
        counts = np.diff(self.indptr)
        n_rows = self.n_vertices * self.channels
        is_dense = counts * 4 >= max(1, n_rows)
        slot = np.full(self.n_coefficients, -1, np.int64)
        slot[is_dense] = np.arange(int(is_dense.sum()))
        vals = self.values.astype(np.float32) * self.step[self.rows]
        cols = np.repeat(np.arange(self.n_coefficients), counts)
        keep = ~is_dense[cols]
        dense = np.zeros((int(is_dense.sum()), n_rows), np.float32)
        dense[slot[cols[~keep]], self.rows[~keep]] = vals[~keep]
        csc = sp.csc_matrix(
            (vals[keep], self.rows[keep], np.r_[0, np.cumsum(np.where(is_dense, 0, counts))]),
            shape=(n_rows, self.n_coefficients),
        )
        return slot, dense, csc

    def dot(self, indices: npt.ArrayLike, values: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Exit radiance (V, 3) float32 = sum over the given terms of T[:, i] * Lhat[i] (see module docstring).

        indices : (K,) distinct coefficient indices; values : (K, 3) or (K, 1) light coefficients.
        The first call builds the dequantised form (:attr:`_relight_form`); later calls read only
        the K coefficients' entries.
        """
        idx = np.asarray(indices)
        lv = np.asarray(values, dtype=np.float32)
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"indices: expected a 1-D integer array, got shape {idx.shape} {idx.dtype}")
        if lv.ndim == 1:
            lv = lv[:, None]
        if lv.ndim != 2 or lv.shape[0] != idx.shape[0] or lv.shape[1] not in (1, 3):
            raise ValueError(f"values: expected shape ({idx.shape[0]}, 1|3), got {lv.shape}")
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_coefficients):
            raise ValueError(f"indices: must lie in 0..{self.n_coefficients - 1} for cube size {self.size}")
        lv = np.ascontiguousarray(np.broadcast_to(lv, (lv.shape[0], 3)))
        slot, dense, csc = self._relight_form
        s = slot[idx]
        d = s >= 0
        out = np.zeros((self.n_vertices * self.channels, 3), np.float32)
        if d.any():
            out += dense[s[d]].T @ lv[d]
        if (~d).any():
            out += np.asarray(csc[:, idx[~d]] @ lv[~d], dtype=np.float32)
        if self.channels == 1:
            return out
        # Row v*3 + c carries channel c of vertex v: keep the light's channel c of it.
        return np.ascontiguousarray(out.reshape(self.n_vertices, 3, 3).diagonal(axis1=1, axis2=2))


def sparse_from_rows(
    size: int,
    n_vertices: int,
    channels: int,
    bits: int,
    parts: list[tuple[IntArray, IntArray, npt.NDArray[np.generic]]],
    step: npt.ArrayLike,
) -> SparseTransfer:
    """Assemble a :class:`SparseTransfer` from row-major COO parts [(rows, cols, q), ...] (rows ascending)."""
    n = check_cube_size(size)
    m = 6 * n * n
    rows = np.concatenate([p[0] for p in parts]).astype(np.int32) if parts else np.zeros(0, np.int32)
    cols = np.concatenate([p[1] for p in parts]).astype(np.int64) if parts else np.zeros(0, np.int64)
    vals = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0, value_dtype(bits))
    order = np.argsort(cols, kind="stable")  # rows stay ascending inside each column
    indptr = np.zeros(m + 1, np.int64)
    indptr[1:] = np.cumsum(np.bincount(cols, minlength=m))
    return SparseTransfer(
        n,
        int(n_vertices),
        int(channels),
        check_bits(bits),
        indptr,
        rows[order],
        vals[order].astype(value_dtype(bits)),
        np.asarray(step, dtype=np.float32),
    )


def sparse_from_dense(coeffs: npt.ArrayLike, bits: int) -> SparseTransfer:
    """Quantise and sparsify dense Haar coefficients (V, C, 6 N^2) of a transfer."""
    t = np.asarray(coeffs, dtype=np.float64)
    if t.ndim != 3 or t.shape[1] not in (1, 3):
        raise ValueError(f"coeffs: expected shape (V, 1|3, 6 N^2), got {t.shape}")
    n = _size_of(t.shape[2])
    q, step = quantize(t.reshape(-1, t.shape[2]), bits)
    r, col = np.nonzero(q)
    return sparse_from_rows(n, t.shape[0], t.shape[1], bits, [(r, col, q[r, col])], step)


__all__ = ["BITS", "check_bits", "value_dtype", "quantize", "SparseTransfer", "sparse_from_rows", "sparse_from_dense"]
