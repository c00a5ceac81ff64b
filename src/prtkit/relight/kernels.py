"""Fused relight kernels: the diffuse dot product in one pass over the transfer (numba, else numpy).

Two products, both in the mesh's vertex order:

* dense -- B[v, c] = sum_k T[v, c', k] L[k, c], c' = c for 3-channel transfer,
  c' = 0 for 1-channel (Sloan, Kautz & Snyder 2002, eq. 2);
* CPCA -- B[v, c] = A[l_v, c] + sum_j w[v, j] E[l_v, j, c], where
  A (K, 3) and E (K, M, 3) are the per-cluster light products (the mean and
  the principal vectors dotted with the light once per frame) and l_v, w[v]
  the vertex's cluster label and weights (Sloan, Hall, Hart & Snyder 2003,
  eq. 4).  Only the label and M weights are read per vertex.

Both are bound by memory bandwidth: the transfer is read once and the
output written once.  The CPCA kernel lives in :mod:`prtkit.relight.cpca_kernel`; its sums run
in a fixed order in strict float32, so its bits match :func:`cpca_numpy` on any CPU and thread
count.  numpy's product of a skinny (V, n^2) matrix runs well
below the read bandwidth (and the CPCA grouping needs a gather and a
scatter), so the numba kernels read each vertex's row straight into three
accumulators, with ``prange`` over vertices.

numba is imported only on the first large call (its import and the
compilation cost about a second, more than numpy needs for a small mesh:
below :data:`MIN_KERNEL_VALUES` transfer values numpy is used, until the kernels
are loaded).  Compiled
kernels are cached on disk when the package's cache directory is writable;
on a read-only install they are compiled in memory instead.  When numba is
missing or fails, or ``PRTKIT_NUMBA=0`` is set, the same products run in
numpy (:func:`dense_numpy`, :func:`cpca_numpy`).
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from .cpca_kernel import CPCA_BLOCK, compile_cpca  # noqa: F401 (CPCA_BLOCK: this module's name for it)

#: Below this many transfer values (V * C * n^2, or V * M for CPCA) numpy is used: the kernels'
#: first-call cost (importing numba, compiling or loading the cache) outweighs the gain.
MIN_KERNEL_VALUES = 1 << 21
#: ... and once the kernels are loaded (a viewer relighting every frame), below this many.
MIN_LOADED_VALUES = 1 << 14
#: Below this many values a kernel runs on the calling thread only (see :func:`_run`).
SERIAL_VALUES = 1 << 20

BACKENDS = ("auto", "numba", "numpy")

_KERNELS: dict | None = None
_FAILED: str | None = None


def _compile() -> dict:
    import numba

    def jit(fn):
        # No fastmath: reassociating a vertex's sum into SIMD partial sums (8 lanes with AVX2, 16 with
        # AVX-512) or contracting it into FMAs would make the bits depend on the CPU.  Each vertex sums its
        # coefficients in order, in float32, exactly as dense_numpy does.
        try:
            return numba.njit(parallel=True, cache=True)(fn)
        except Exception:  # no writable cache location: compile in memory
            return numba.njit(parallel=True)(fn)

    prange = numba.prange

    # The light is passed transposed, (3, n^2), so every colour's coefficients are contiguous.  Three
    # channels: one reduction per colour over its contiguous row, in order.
    def dense1(t, light_t, out):
        n, n2 = t.shape
        for v in prange(n):
            a0 = np.float32(0.0)
            a1 = np.float32(0.0)
            a2 = np.float32(0.0)
            for k in range(n2):  # one pass over the row (three passes measured 20 % slower here)
                x = np.float32(t[v, k])
                a0 += x * light_t[0, k]
                a1 += x * light_t[1, k]
                a2 += x * light_t[2, k]
            out[v, 0] = a0
            out[v, 1] = a1
            out[v, 2] = a2

    def dense3(t, light_t, out):
        n, _, n2 = t.shape
        for v in prange(n):
            a0 = np.float32(0.0)
            a1 = np.float32(0.0)
            a2 = np.float32(0.0)
            for k in range(n2):
                a0 += np.float32(t[v, 0, k]) * light_t[0, k]
            for k in range(n2):
                a1 += np.float32(t[v, 1, k]) * light_t[1, k]
            for k in range(n2):
                a2 += np.float32(t[v, 2, k]) * light_t[2, k]
            out[v, 0] = a0
            out[v, 1] = a1
            out[v, 2] = a2

    return {"dense1": jit(dense1), "dense3": jit(dense3), "cpca": compile_cpca(numba)}


def _kernels() -> dict | None:
    """The compiled kernels, or None when numba is off, missing or failed (the reason is warned once)."""
    global _KERNELS, _FAILED
    if os.environ.get("PRTKIT_NUMBA", "1") == "0":
        return None
    if _KERNELS is None and _FAILED is None:
        try:
            _KERNELS = _compile()
        except Exception as exc:  # ImportError, or a numba that does not work here
            _FAILED = f"{type(exc).__name__}: {exc}"
            warnings.warn(f"prtkit: numba unavailable ({_FAILED}); relighting in numpy", RuntimeWarning, stacklevel=3)
    return _KERNELS


def _run(name: str, args, values: int) -> bool:
    """Call kernel ``name``; False (numpy should do it) when numba is unavailable or the call fails."""
    global _FAILED
    k = _kernels()
    if k is None:
        return False
    try:
        if values < SERIAL_VALUES:
            # A small product on one thread: a parallel region waits for every worker, and on a busy
            # machine one descheduled worker turned 0.3 ms into 20 ms (measured, bunny-sized transfer).
            import numba

            before = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                k[name](*args)
            finally:
                numba.set_num_threads(before)
        else:
            k[name](*args)
    except Exception as exc:  # a compile error for these dtypes: numpy does it, and keeps doing it
        _FAILED = f"{type(exc).__name__}: {exc}"
        warnings.warn(f"prtkit: numba kernel failed ({_FAILED}); relighting in numpy", RuntimeWarning, stacklevel=3)
        globals()["_KERNELS"] = None
        return False
    return True


def backend_for(values: int, backend: str = "auto") -> str:
    """The backend a product of ``values`` transfer values runs on: "numba" or "numpy".

    Examples
    --------
    Tiny products stay in numpy; "numpy" is always honoured.

    >>> from prtkit.relight.kernels import backend_for
    >>> backend_for(12), backend_for(10**9, "numpy")
    ('numpy', 'numpy')
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    # Once the kernels are loaded they cost nothing more to call: then only tiny products stay in numpy.
    small = MIN_LOADED_VALUES if _KERNELS is not None else MIN_KERNEL_VALUES
    if backend == "numpy" or (backend == "auto" and values < small):
        return "numpy"
    return "numba" if _kernels() is not None else "numpy"


_KERNEL_DTYPES = (np.float32, np.float64, np.int8, np.int16, np.int32)


def _native(a: np.ndarray) -> np.ndarray:
    # The kernels read float and integer arrays as they are stored (converting per value); other types,
    # and byte-swapped data, are converted once.
    if a.dtype.type in _KERNEL_DTYPES and a.dtype.isnative:
        return a
    return a.astype(np.float32)


def dense_numpy(transfer: np.ndarray, light: np.ndarray) -> np.ndarray:
    """B (V, 3) float32 of transfer (V, C, n^2), C in {1, 3}, under light (n^2, 3): numpy's products.

    Examples
    --------
    Each colour of a 3-channel transfer meets the same colour of the light.

    >>> import numpy as np
    >>> from prtkit.relight.kernels import dense_numpy
    >>> T = np.zeros((1, 3, 4), np.float32)
    >>> T[0, :, 0] = [1.0, 2.0, 3.0]
    >>> dense_numpy(T, np.ones((4, 3))).tolist()
    [[1.0, 2.0, 3.0]]
    """
    t = transfer
    L = np.asarray(light, np.float32)
    # Elementwise float32 products added coefficient by coefficient, in order: the numba kernels' sums,
    # bit for bit, on any CPU (a BLAS product sums in an order its CPU-specific kernels choose).
    out = np.zeros((t.shape[0], 3), np.float32)
    for k in range(t.shape[2]):
        x = t[:, :, k].astype(np.float32, copy=False)  # (V, C): C = 1 meets every colour, C = 3 its own
        out += x * L[k]
    return out


def dense(transfer: np.ndarray, light: np.ndarray, backend: str = "auto") -> np.ndarray:
    """Exit radiance B (V, 3) float32 of transfer (V, C, n^2), C in {1, 3}, under light (n^2, 3).

    Shapes are the caller's to check (:func:`prtkit.relight.relight` does).  Accumulates in
    float32, like the numpy product.  ``backend``: "auto" (numba for large arrays), "numba"
    (numba whenever it works) or "numpy".

    Examples
    --------
    The product is B[v, c] = sum_k T[v, c', k] L[k, c], whatever the backend.

    >>> import numpy as np
    >>> from prtkit.relight.kernels import dense
    >>> T = np.arange(8, dtype=np.float32).reshape(2, 1, 4)
    >>> L = np.ones((4, 3), np.float32)
    >>> dense(T, L, "numpy").tolist()  # row sums 0+1+2+3 and 4+5+6+7
    [[6.0, 6.0, 6.0], [22.0, 22.0, 22.0]]
    """
    t = np.asarray(transfer)
    L = np.ascontiguousarray(light, dtype=np.float32)
    if backend_for(t.size, backend) == "numpy":
        return dense_numpy(t, L)
    out = np.empty((t.shape[0], 3), np.float32)
    t = _native(t)
    lt = np.ascontiguousarray(L.T)
    ok = _run("dense1", (t[:, 0, :], lt, out), t.size) if t.shape[1] == 1 else _run("dense3", (t, lt, out), t.size)
    return out if ok else dense_numpy(t, L)


def cpca_numpy(labels, weights, mean_l, basis_l, chunk: int = 1 << 14) -> np.ndarray:
    """B (N, 3) float32 in mesh order from CPCA labels (N,), weights (N, M), A (K, 3), E (K, M, 3): numpy.

    Per chunk of vertices: each vertex's cluster mean product, then its weights' products added in
    order j = 0..M-1, in float32 with every product and sum rounded: the bits of the numba kernel.

    Examples
    --------
    B = A[label] + sum_m w_m E[label, m] per vertex.

    >>> import numpy as np
    >>> from prtkit.relight.kernels import cpca_numpy
    >>> A = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    >>> E = np.array([[[1.0, 0.0, 0.0]], [[0.0, 2.0, 0.0]]])  # (K=2, M=1, 3)
    >>> cpca_numpy(np.array([0, 1]), np.array([[0.5], [3.0]]), A, E).tolist()
    [[1.5, 1.0, 1.0], [0.0, 6.0, 0.0]]
    """
    n, m = weights.shape
    out = np.empty((n, 3), np.float32)
    A = np.asarray(mean_l, np.float32)
    E = np.asarray(basis_l, np.float32).reshape(A.shape[0], m, 3)
    for s in range(0, n, chunk):
        lab = labels[s : s + chunk]
        acc = out[s : s + chunk]
        np.take(A, lab, axis=0, out=acc)
        if m:
            g = np.take(E, lab, axis=0)  # (chunk, M, 3): one gather of the chunk's cluster products
            w = weights[s : s + chunk].astype(np.float32)
            for j in range(m):
                acc += w[:, j, None] * g[:, j]
    return out


def _labels_in_range(lab: np.ndarray, k: int) -> bool:
    if lab.dtype.kind == "u" and np.iinfo(lab.dtype).max < k:  # uint8 labels of 256 clusters: nothing to check
        return True
    return not lab.size or (int(lab.min()) >= 0 and int(lab.max()) < k)


def cpca(labels, weights, mean_l, basis_l, backend: str = "auto") -> np.ndarray:
    """Exit radiance B (N, 3) float32 in mesh order straight from the CPCA form (Sloan 2003, eq. 4).

    labels (N,) integer cluster of each vertex (0..K-1, checked here); weights (N, M)
    float or integer (quantised: the weight scales folded into ``basis_l``), read as stored; mean_l (K, 3)
    and basis_l (K, M, 3) the per-cluster light products.  The sums run in float32 in a fixed order
    (the mean, then j = 0..M-1), so both backends give the same bits on any CPU and thread count.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight.kernels import cpca
    >>> A = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])
    >>> E = np.array([[[1.0, 0.0, 0.0]], [[0.0, 2.0, 0.0]]])
    >>> cpca(np.array([0, 1]), np.array([[0.5], [3.0]]), A, E, backend="numpy").tolist()
    [[1.5, 1.0, 1.0], [0.0, 6.0, 0.0]]
    >>> cpca(np.array([2]), np.zeros((1, 1)), A, E)
    Traceback (most recent call last):
    ...
    ValueError: cpca: cluster label out of range 0..1
    """
    lab = np.asarray(labels)
    w = np.asarray(weights)
    A = np.ascontiguousarray(mean_l, dtype=np.float32)
    E = np.ascontiguousarray(basis_l, dtype=np.float32).reshape(A.shape[0], w.shape[1], 3)
    if lab.shape != (w.shape[0],):
        raise ValueError(f"cpca: labels {lab.shape} do not match weights {w.shape}")
    # The kernel does not check bounds: a label past the cluster table would read stray memory.
    if not _labels_in_range(lab, A.shape[0]):
        raise ValueError(f"cpca: cluster label out of range 0..{A.shape[0] - 1}")
    if backend_for(max(w.size, lab.size), backend) == "numpy":
        return cpca_numpy(lab, w, A, E)
    out = np.empty((lab.shape[0], 3), np.float32)
    if not (lab.dtype.kind in "iu" and lab.dtype.isnative):
        lab = lab.astype(np.int64)
    w = np.ascontiguousarray(_native(w))
    table = np.zeros((A.shape[0], w.shape[1] + 1, 4), np.float32)  # (K, M+1, 4): see prtkit.relight.cpca_kernel
    table[:, 0, :3] = A
    table[:, 1:, :3] = E
    args = (np.ascontiguousarray(lab), w.reshape(-1), w.shape[1], table.reshape(-1), out)
    return out if _run("cpca", args, w.size + lab.size) else cpca_numpy(lab, w, A, E)
