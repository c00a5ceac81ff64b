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

from .approx import _size_of
from .cube import FloatArray, IntArray, check_cube_size
from .params import BITS


def check_bits(bits: object) -> int:
    """``bits`` as an int if it is one of :data:`BITS`, else ValueError.

    Examples
    --------
    >>> from prtkit.wavelet import check_bits
    >>> check_bits(7)
    7
    >>> check_bits(12)
    Traceback (most recent call last):
    ...
    ValueError: bits: expected one of 6, 7, 8, 16, 32, got 12
    """
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or int(bits) not in BITS:
        raise ValueError(f"bits: expected one of {', '.join(map(str, BITS))}, got {bits!r}")
    return int(bits)


def value_dtype(bits: int) -> np.dtype[np.generic]:
    """Storage dtype of quantised values: int8 up to 8 bits, int16 for 16, float32 for 32.

    Examples
    --------
    >>> from prtkit.wavelet import value_dtype
    >>> [str(value_dtype(b)) for b in (6, 8, 16, 32)]
    ['int8', 'int8', 'int16', 'float32']
    """
    b = check_bits(bits)
    return np.dtype(np.int8 if b <= 8 else np.int16 if b == 16 else np.float32)


def quantize(x: npt.ArrayLike, bits: int) -> tuple[npt.NDArray[np.generic], FloatArray]:
    """Quantise rows: (q (R, M) of :func:`value_dtype`, step (R,) float64) with x ~= q * step[:, None].

    x : (R, M) real.  For ``bits`` = 32 the values are float32 and the step is 1.

    Examples
    --------
    At 8 bits the step is the row's peak / 127 and the round trip is within half a step.

    >>> import numpy as np
    >>> from prtkit.wavelet import quantize
    >>> x = np.array([[1.27, -0.5, 0.004], [0.0, 0.0, 0.0]])
    >>> q, step = quantize(x, 8)
    >>> q.dtype, q.tolist(), np.round(step, 6).tolist()
    (dtype('int8'), [[127, -50, 0], [0, 0, 0]], [0.01, 0.0])
    >>> bool(np.all(np.abs(q * step[:, None] - x) <= step[:, None] / 2 + 1e-12))
    True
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

    Examples
    --------
    Small entries quantise to 0 and are dropped; a K-term dot product is the
    dense one restricted to those terms.

    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((2, 1, 24))  # 2 vertices, 1 channel, cube size 2
    >>> T[0, 0, [0, 5]] = [1.27, 0.5]  # step 0.01: both exact multiples
    >>> T[1, 0, [0, 7]] = [2.0, 1e-4]
    >>> t = sparse_from_dense(T, 8)
    >>> t.nnz, t.n_coefficients, t.nonzero_fraction  # 1e-4 < half a step: dropped
    (3, 24, 0.0625)
    >>> bool(np.allclose(t.to_dense(), T, atol=2.0 / 127 / 2))
    True
    >>> light = np.array([[1.0, 2.0, 3.0], [4.0, 4.0, 4.0]])  # terms 0 and 5, RGB
    >>> b = t.dot([0, 5], light)  # (V, 3) float32: 1.27 (1, 2, 3) + 0.5 (4, 4, 4), and 2 (1, 2, 3)
    >>> b.dtype, np.round(b.astype(float), 4).tolist()
    (dtype('float32'), [[3.27, 4.54, 5.81], [2.0, 4.0, 6.0]])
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
        """Bytes of the arrays (indptr, rows, values, step).

        >>> T = np.zeros((2, 1, 24))
        >>> T[:, 0, 3] = [1.0, -3.0]
        >>> sparse_from_dense(T, 32).nbytes  # indptr 25 x 8 bytes; rows, values (float32) and step 2 x 4 each
        224
        """
        return int(self.indptr.nbytes + self.rows.nbytes + self.values.nbytes + self.step.nbytes)

    def to_dense(self) -> FloatArray:
        """Dequantised dense coefficients (V, C, 6 N^2) float64 (for tests and small meshes).

        >>> T = np.zeros((2, 1, 24))
        >>> T[:, 0, 3] = [1.0, -3.0]
        >>> bool(np.array_equal(sparse_from_dense(T, 32).to_dense(), T))  # float32 values: exact
        True
        """
        out = np.zeros((self.n_vertices * self.channels, self.n_coefficients))
        cols = np.repeat(np.arange(self.n_coefficients), np.diff(self.indptr))
        out[self.rows, cols] = self.values.astype(np.float64) * self.step[self.rows]
        return out.reshape(self.n_vertices, self.channels, self.n_coefficients)

    def column_weights(self) -> FloatArray:
        """Mean |T_ri| over rows (6 N^2,): the weights of ``weighting="transport"``.

        >>> T = np.zeros((2, 1, 24))
        >>> T[:, 0, 3] = [1.0, -3.0]
        >>> sparse_from_dense(T, 32).column_weights()[[0, 3]].tolist()  # mean |T| over the 2 rows
        [0.0, 2.0]
        """
        cols = np.repeat(np.arange(self.n_coefficients), np.diff(self.indptr))
        mag = np.abs(self.values.astype(np.float64)) * self.step[self.rows]
        out: FloatArray = np.bincount(cols, weights=mag, minlength=self.n_coefficients) / max(
            1, self.n_vertices * self.channels
        )
        return out

    @cached_property
    def relight_form(self) -> RelightForm:
        """The split form the dot product reads (:class:`RelightForm`), built once per transfer.

        >>> t = sparse_from_dense(np.ones((4, 1, 6)), 8)  # every row stores every coefficient: all dense
        >>> t.relight_form.slot.tolist(), t.relight_form is t.relight_form
        ([0, 1, 2, 3, 4, 5], True)
        """
        return _split(self)

    def dot(self, indices: npt.ArrayLike, values: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Exit radiance (V, 3) float32 = sum over the given terms of T[:, i] * Lhat[i] (see module docstring).

        indices : (K,) distinct coefficient indices; values : (K, 3) or (K, 1) light coefficients.
        numpy only (the fused, threaded kernel is :func:`prtkit.relight.relight_wavelet`).  The
        first call builds :attr:`relight_form`; later calls read only the K coefficients' entries.

        >>> T = np.zeros((2, 1, 24))
        >>> T[:, 0, 3] = [1.0, -3.0]
        >>> sparse_from_dense(T, 32).dot([3, 4], [[1.0, 2.0, 3.0], [9.0, 9.0, 9.0]]).tolist()  # term 4 is zero
        [[1.0, 2.0, 3.0], [-3.0, -6.0, -9.0]]
        """
        idx, lv = check_terms_arrays(self, indices, values)
        f = self.relight_form
        s = f.slot[idx]
        d = s >= 0
        out = np.zeros((f.n_rows, 3), np.float32)
        if d.any():
            out += f.dense[s[d]].astype(np.float32).T @ lv[d]
        if (~d).any():
            from scipy import sparse as sp  # here: scipy at the top slows every CLI start

            csc = sp.csc_matrix((f.values, f.rows, f.indptr), shape=(f.n_rows, self.n_coefficients))
            out += np.asarray(csc[:, idx[~d]] @ lv[~d], dtype=np.float32)
        out *= f.step[:, None]
        if self.channels == 1:
            return out
        # Row c V + v carries channel c of vertex v: keep the light's channel c of it.
        return np.ascontiguousarray(out.reshape(3, self.n_vertices, 3).diagonal(axis1=0, axis2=2))


#: A coefficient stored for at least this share of the rows is kept as a dense row of q.
DENSE_FILL = 0.2


@dataclass(frozen=True)
class RelightForm:
    """A :class:`SparseTransfer` split for relighting: dense rows for full coefficients, CSC for the rest.

    The coarse coefficients that a top-K light picks first are stored for most rows; for those
    a dense row of q (1 byte a row at 6-8 bits) is smaller and faster than (row, value) pairs.

    Rows are channel-major here (row c V + v is channel c of vertex v), unlike the file's v C + c.

    slot : (6 N^2,) int64, the dense row of coefficient i or -1;
    dense : (D, V C) q (the transfer's value dtype), zero where nothing is stored;
    indptr (6 N^2 + 1,) int64, rows (nnz',) int32, values (nnz',) q: the other coefficients by
    coefficient (empty columns for the dense ones);
    step : (V C,) float32, channel-major -- the transfer is q * step[row], so a kernel sums q * Lhat and
    scales each row once at the end.

    Examples
    --------
    A coefficient stored for most rows becomes a dense row; the rest stay sparse.

    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((10, 1, 6))  # cube size 1
    >>> T[:, 0, 0] = 1.0  # every vertex: dense
    >>> T[3, 0, 2] = 1.0  # one vertex in ten: below DENSE_FILL, sparse
    >>> f = sparse_from_dense(T, 8).relight_form
    >>> f.slot.tolist(), f.dense.shape, f.n_rows, np.diff(f.indptr).tolist()
    ([0, -1, -1, -1, -1, -1], (1, 10), 10, [0, 0, 1, 0, 0, 0])
    """

    slot: IntArray
    dense: npt.NDArray[np.generic]
    indptr: IntArray
    rows: npt.NDArray[np.int32]
    values: npt.NDArray[np.generic]
    step: npt.NDArray[np.float32]

    @property
    def n_rows(self) -> int:
        return int(self.step.shape[0])


def _split(t: SparseTransfer) -> RelightForm:
    counts = np.diff(t.indptr)
    n_rows = t.n_vertices * t.channels
    is_dense = counts >= DENSE_FILL * max(1, n_rows)
    slot = np.full(t.n_coefficients, -1, np.int64)
    slot[is_dense] = np.arange(int(is_dense.sum()))
    cols = np.repeat(np.arange(t.n_coefficients), counts)
    # Channel-major rows (c V + v): each channel is one contiguous slab that meets one light channel.
    rows = t.rows.astype(np.int64)
    rows = (rows % t.channels) * t.n_vertices + rows // t.channels
    step = t.step.reshape(t.n_vertices, t.channels).T.ravel()
    keep = ~is_dense[cols]
    dense = np.zeros((int(is_dense.sum()), n_rows), t.values.dtype)
    dense[slot[cols[~keep]], rows[~keep]] = t.values[~keep]
    order = np.lexsort((rows[keep], cols[keep]))  # ascending rows within each column
    indptr = np.r_[0, np.cumsum(np.where(is_dense, 0, counts))].astype(np.int64)
    return RelightForm(
        slot,
        dense,
        indptr,
        rows[keep][order].astype(np.int32),
        t.values[keep][order],
        np.ascontiguousarray(step, dtype=np.float32),
    )


def check_terms_arrays(
    t: SparseTransfer, indices: npt.ArrayLike, values: npt.ArrayLike
) -> tuple[IntArray, npt.NDArray[np.float32]]:
    """(indices (K,) int64, values (K, 3) float32 C-contiguous) checked against ``t``, else ValueError.

    Examples
    --------
    A one-channel light is broadcast to RGB.

    >>> import numpy as np
    >>> from prtkit.wavelet import check_terms_arrays, sparse_from_dense
    >>> t = sparse_from_dense(np.ones((1, 1, 6)), 8)
    >>> idx, lv = check_terms_arrays(t, np.array([0, 3]), [1.0, 2.0])
    >>> idx.dtype, lv.tolist()
    (dtype('int64'), [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    """
    idx = np.asarray(indices)
    lv = np.asarray(values, dtype=np.float32)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"indices: expected a 1-D integer array, got shape {idx.shape} {idx.dtype}")
    if lv.ndim == 1:
        lv = lv[:, None]
    if lv.ndim != 2 or lv.shape[0] != idx.shape[0] or lv.shape[1] not in (1, 3):
        raise ValueError(f"values: expected shape ({idx.shape[0]}, 1|3), got {lv.shape}")
    if idx.size and (idx.min() < 0 or idx.max() >= t.n_coefficients):
        raise ValueError(f"indices: must lie in 0..{t.n_coefficients - 1} for cube size {t.size}")
    return idx.astype(np.int64), np.ascontiguousarray(np.broadcast_to(lv, (lv.shape[0], 3)))


def sparse_from_rows(
    size: int,
    n_vertices: int,
    channels: int,
    bits: int,
    parts: list[tuple[IntArray, IntArray, npt.NDArray[np.generic]]],
    step: npt.ArrayLike,
) -> SparseTransfer:
    """Assemble a :class:`SparseTransfer` from row-major COO parts [(rows, cols, q), ...] (rows ascending).

    Examples
    --------
    COO parts (rows, cols, q) are regrouped by coefficient (CSC).

    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_rows
    >>> part = (np.array([0, 0, 1]), np.array([4, 1, 1]), np.array([10, 20, 30], np.int8))
    >>> t = sparse_from_rows(1, 2, 1, 8, [part], step=[0.5, 0.25])
    >>> t.indptr.tolist(), t.rows.tolist(), t.values.tolist()
    ([0, 0, 2, 2, 2, 3, 3], [0, 1, 0], [20, 30, 10])
    >>> t.to_dense()[:, 0].tolist()
    [[0.0, 10.0, 0.0, 0.0, 5.0, 0.0], [0.0, 7.5, 0.0, 0.0, 0.0, 0.0]]
    """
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
    """Quantise and sparsify dense Haar coefficients (V, C, 6 N^2) of a transfer.

    Examples
    --------
    At 32 bits values are float32 with step 1: only exact zeros are dropped.

    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((1, 3, 6))
    >>> T[0, :, 0] = [0.25, 0.5, 0.75]
    >>> t = sparse_from_dense(T, 32)
    >>> t.values.dtype, t.nnz, bool(np.array_equal(t.to_dense(), T))
    (dtype('float32'), 3, True)
    """
    t = np.asarray(coeffs, dtype=np.float64)
    if t.ndim != 3 or t.shape[1] not in (1, 3):
        raise ValueError(f"coeffs: expected shape (V, 1|3, 6 N^2), got {t.shape}")
    n = _size_of(t.shape[2])
    q, step = quantize(t.reshape(-1, t.shape[2]), bits)
    r, col = np.nonzero(q)
    return sparse_from_rows(n, t.shape[0], t.shape[1], bits, [(r, col, q[r, col])], step)


__all__ = [
    "BITS",
    "DENSE_FILL",
    "check_bits",
    "check_terms_arrays",
    "value_dtype",
    "quantize",
    "RelightForm",
    "SparseTransfer",
    "sparse_from_rows",
    "sparse_from_dense",
]
