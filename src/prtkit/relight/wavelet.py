"""Wavelet relighting on the CPU: the sparse dot product of Ng, Ramamoorthi & Hanrahan 2003 (section 6).

For a sparse quantised transfer That (V x C rows, 6 N^2 Haar coefficients,
stored by coefficient) and a K-term light Lhat (:class:`prtkit.lights.wavelet.SparseLight`)
the exit radiance of vertex v in colour c is

    B[v, c] = sum_{i in K} That[v, c', i] Lhat[i, c]    (c' = c for 3-channel transfer, 0 for 1-channel)

(Ng 2003 eq. 3 restricted to the kept terms); only the K columns the light
keeps are read.  With all 6 N^2 terms it equals the pixel-basis product
sum_p T_p L_p (the transform is orthonormal).

The fast path is one fused numba kernel over the transfer's
:class:`prtkit.wavelet.RelightForm` (the K columns by coefficient, coarse
ones as dense rows of int8 q): the rows are cut into chunks, one thread per
chunk sums q x Lhat over all K terms into an accumulator that stays in
cache, then scales each row by its quantisation step once.  A chunk is
always summed in the same order by one thread, so the result does not depend
on the thread count.  numba is imported on first use; without it (or for
small problems, where compiling would cost more than it saves) the numpy
product :meth:`prtkit.wavelet.SparseTransfer.dot` is used.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from ..lights.wavelet import SparseLight, WaveletLight
from ..wavelet import SparseTransfer, check_terms_arrays

BACKENDS = ("auto", "numba", "numpy")

#: Rows per chunk: the accumulators (3 x CHUNK float32) stay in the L1/L2 cache.
CHUNK = 2048

#: ``backend="auto"`` uses numba when rows x K reaches this (below it the product takes ~1 ms in numpy).
AUTO_MIN_WORK = 1 << 21


def relight_wavelet(
    transfer: SparseTransfer, light: SparseLight | WaveletLight, backend: str = "auto", threads: int | None = None
) -> np.ndarray:
    """Exit radiance (V, 3) float32 from a sparse wavelet transfer and a wavelet light.

    light : a :class:`SparseLight` (K terms) or a whole :class:`WaveletLight`
    (all 6 N^2 terms, the untruncated product).  The cube sizes must match:
    a light of another size is an error (re-project it), not a resampling.
    backend : ``"numba"`` (the fused kernel; ValueError if numba is missing), ``"numpy"``
    or ``"auto"`` (numba when installed and the product is large, see :data:`AUTO_MIN_WORK`).
    threads : numba threads (default: numba's, i.e. the cores); the result does not depend on it.

    Examples
    --------
    All terms of the light give the dense dot product of transfer and light.

    >>> import numpy as np
    >>> from prtkit.lights import cube_light
    >>> from prtkit.relight import relight_wavelet
    >>> from prtkit.wavelet import sparse_from_dense
    >>> light = cube_light(np.full((6, 1, 1, 3), 2.0))  # size 1: coefficients = face means
    >>> T = sparse_from_dense(np.full((1, 1, 6), 0.5), 8)
    >>> relight_wavelet(T, light, backend="numpy").tolist()  # 6 faces x 0.5 x 2
    [[6.0, 6.0, 6.0]]
    """
    if not isinstance(transfer, SparseTransfer):
        raise ValueError(f"transfer: expected a wavelet SparseTransfer, got {type(transfer).__name__}")
    if isinstance(light, WaveletLight):
        light = light.all_terms()
    if not isinstance(light, SparseLight):
        raise ValueError(f"light: expected a wavelet light (SparseLight or WaveletLight), got {type(light).__name__}")
    if light.size != transfer.size:
        raise ValueError(f"light: cube size {light.size} does not match the transfer's cube size {transfer.size}")
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    n_rows = transfer.n_vertices * transfer.channels
    if backend == "numpy" or (backend == "auto" and (n_rows * light.terms < AUTO_MIN_WORK or _kernels() is None)):
        return transfer.dot(light.indices, light.values)
    k = _kernels()
    if k is None:
        raise ValueError("backend: 'numba' needs the numba package, which is not installed")
    return fused_dot(transfer, light.indices, light.values, threads)


def fused_dot(transfer: SparseTransfer, indices, values, threads: int | None = None) -> np.ndarray:
    """The numba kernel behind :func:`relight_wavelet`: (V, 3) float32, same contract as ``SparseTransfer.dot``.

    Examples
    --------
    The numba kernel agrees with :meth:`prtkit.wavelet.SparseTransfer.dot`
    (the first call loads the compiled kernel, about a second).

    >>> import numpy as np
    >>> from prtkit.relight.wavelet import fused_dot
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = sparse_from_dense(np.random.default_rng(0).random((4, 3, 6)), 8)
    >>> idx, val = np.array([0, 2, 5]), np.random.default_rng(1).random((3, 3))
    >>> bool(np.allclose(fused_dot(T, idx, val), T.dot(idx, val), atol=1e-5))
    True
    """
    kern = _kernels()
    if kern is None:
        raise ValueError("the fused wavelet kernel needs the numba package, which is not installed")
    idx, lv = check_terms_arrays(transfer, indices, values)
    f = transfer.relight_form
    s = f.slot[idx]
    d = s >= 0
    args = (f.dense, s[d], lv[d], f.indptr, f.rows, f.values, idx[~d], lv[~d], f.step, CHUNK)
    import numba

    old = numba.get_num_threads()
    if threads is not None:
        most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        numba.set_num_threads(max(1, min(int(threads), most)))
    try:
        if transfer.channels == 1:
            out = np.empty((transfer.n_vertices, 3), np.float32)
            kern["mono"](*args, out)
            return out
        out = np.empty((transfer.n_vertices, 3), np.float32)
        kern["colour"](*args, out)
        return out
    finally:
        numba.set_num_threads(old)


@cache
def _kernels() -> dict[str, Any] | None:
    """Compile (or load from numba's cache) the two kernels; None without numba."""
    try:
        import numba as nb
    except ImportError:  # pragma: no cover - numba is in the lock file
        return None
    jit = nb.njit(parallel=True, fastmath=True, cache=True, nogil=True)

    def mono(dense, dslot, dl, indptr, rows, values, scol, sl, step, chunk, out):
        # 1-channel transfer: row r is vertex r; out[r, c] = step[r] sum_k q[r, k] L[k, c].
        n_rows = step.shape[0]
        nd = dslot.shape[0]
        for ci in nb.prange((n_rows + chunk - 1) // chunk):
            lo = ci * chunk
            hi = min(lo + chunk, n_rows)
            a0 = np.zeros(hi - lo, np.float32)
            a1 = np.zeros(hi - lo, np.float32)
            a2 = np.zeros(hi - lo, np.float32)
            # Four dense terms per pass (a quarter of the accumulator traffic), the light read into
            # scalars first and the rows sliced to the chunk: then LLVM vectorises the loop (the
            # accumulator stores could alias dl, which blocks hoisting its loads out of it).
            m = hi - lo
            for k in range(0, nd - nd % 4, 4):
                r0, r1 = dense[dslot[k], lo:hi], dense[dslot[k + 1], lo:hi]
                r2, r3 = dense[dslot[k + 2], lo:hi], dense[dslot[k + 3], lo:hi]
                l00, l01, l02 = dl[k, 0], dl[k, 1], dl[k, 2]
                l10, l11, l12 = dl[k + 1, 0], dl[k + 1, 1], dl[k + 1, 2]
                l20, l21, l22 = dl[k + 2, 0], dl[k + 2, 1], dl[k + 2, 2]
                l30, l31, l32 = dl[k + 3, 0], dl[k + 3, 1], dl[k + 3, 2]
                for r in range(m):
                    q0, q1, q2, q3 = np.float32(r0[r]), np.float32(r1[r]), np.float32(r2[r]), np.float32(r3[r])
                    a0[r] += q0 * l00 + q1 * l10 + q2 * l20 + q3 * l30
                    a1[r] += q0 * l01 + q1 * l11 + q2 * l21 + q3 * l31
                    a2[r] += q0 * l02 + q1 * l12 + q2 * l22 + q3 * l32
            for k in range(nd - nd % 4, nd):
                row = dense[dslot[k], lo:hi]
                l0, l1, l2 = dl[k, 0], dl[k, 1], dl[k, 2]
                for r in range(m):
                    q = np.float32(row[r])
                    a0[r] += q * l0
                    a1[r] += q * l1
                    a2[r] += q * l2
            for k in range(scol.shape[0]):
                i = scol[k]
                b = indptr[i + 1]
                j = indptr[i] + np.searchsorted(rows[indptr[i] : b], lo)
                l0, l1, l2 = sl[k, 0], sl[k, 1], sl[k, 2]
                while j < b and rows[j] < hi:
                    q = np.float32(values[j])
                    r = rows[j] - lo
                    a0[r] += q * l0
                    a1[r] += q * l1
                    a2[r] += q * l2
                    j += 1
            for r in range(lo, hi):
                s = step[r]
                out[r, 0] = a0[r - lo] * s
                out[r, 1] = a1[r - lo] * s
                out[r, 2] = a2[r - lo] * s

    def colour(dense, dslot, dl, indptr, rows, values, scol, sl, step, chunk, out):
        # 3-channel transfer, channel-major rows r = c V + v, each slab meeting light channel c:
        # out[v, c] = step[r] sum_k q[r, k] L[k, c].
        nv = out.shape[0]
        per = (nv + chunk - 1) // chunk
        nd = dslot.shape[0]
        for ci in nb.prange(3 * per):
            c = ci // per
            lo = c * nv + (ci % per) * chunk
            hi = min(lo + chunk, (c + 1) * nv)
            acc = np.zeros(hi - lo, np.float32)
            m = hi - lo
            for k in range(0, nd - nd % 4, 4):
                r0, r1 = dense[dslot[k], lo:hi], dense[dslot[k + 1], lo:hi]
                r2, r3 = dense[dslot[k + 2], lo:hi], dense[dslot[k + 3], lo:hi]
                l0, l1, l2, l3 = dl[k, c], dl[k + 1, c], dl[k + 2, c], dl[k + 3, c]
                for r in range(m):
                    q0, q1, q2, q3 = np.float32(r0[r]), np.float32(r1[r]), np.float32(r2[r]), np.float32(r3[r])
                    acc[r] += q0 * l0 + q1 * l1 + q2 * l2 + q3 * l3
            for k in range(nd - nd % 4, nd):
                row = dense[dslot[k], lo:hi]
                lk = dl[k, c]
                for r in range(m):
                    acc[r] += np.float32(row[r]) * lk
            for k in range(scol.shape[0]):
                i = scol[k]
                b = indptr[i + 1]
                j = indptr[i] + np.searchsorted(rows[indptr[i] : b], lo)
                lk = sl[k, c]
                while j < b and rows[j] < hi:
                    acc[rows[j] - lo] += np.float32(values[j]) * lk
                    j += 1
            for r in range(lo, hi):
                out[r - c * nv, c] = acc[r - lo] * step[r]

    return {"mono": jit(mono), "colour": jit(colour)}


__all__ = ["BACKENDS", "relight_wavelet", "fused_dot"]
