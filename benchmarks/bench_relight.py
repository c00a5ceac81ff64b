"""Relight bandwidth (issue 19): the fused kernels against numpy and against a plain read of the transfer.

Side by side in one run, calls interleaved, best of several repeats (these machines are shared):

* dense transfer, 1.8M vertices x 16 coefficients, 1 and 3 channels: GB/s of the transfer read by
  the numba kernel, by numpy's product (prtkit's previous path), and by a plain read of the same
  array -- numpy's ``sum`` and a numba ``prange`` sum (the plain read with the kernels' threads);
  the target is >= 80 % of the faster plain read;
* CPCA in mesh order against dense order-5 RGB at 1M and 100k vertices (K = 256 clusters, M = 8,
  16-bit weights): the target is >= 5x faster (issue 30); CPCA is also timed against a plain read of its
  own labels and weights (the bandwidth floor of its one pass), and its kernel alone (light products given).

Synthetic random transfer: the products' cost does not depend on the values.
"""

from __future__ import annotations

import numpy as np

from .timing import best_interleaved


def _read_kernel():
    import numba

    @numba.njit(parallel=True, fastmath=True)
    def read(a):  # a (N, D): every value read once, summed so the reads cannot be skipped
        s = np.float32(0.0)
        for v in numba.prange(a.shape[0]):
            for k in range(a.shape[1]):
                s += a[v, k]
        return s

    return read


def _read_cpca_kernel():
    import numba

    @numba.njit(parallel=True)
    def read(labels, weights):  # labels (N,), weights flat (N*M,): each stored byte read once, integer sums
        s = 0
        for i in numba.prange(labels.shape[0]):
            s += labels[i]
        for i in numba.prange(weights.shape[0]):
            s += weights[i]
        return s

    return read


def _threads_like_the_kernel(fn, labels, weights):
    """``fn(labels, weights)`` on the threads the CPCA kernel uses for this size (one below SERIAL_VALUES)."""
    import numba

    from prtkit.relight import kernels

    if labels.size + weights.size >= kernels.SERIAL_VALUES:
        return fn(labels, weights)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return fn(labels, weights)
    finally:
        numba.set_num_threads(before)


def _cpca_vs_dense(rng, n: int) -> dict:
    """CPCA in mesh order (K 256, M 8, 16-bit) against the fused dense product and a plain read of its own data."""
    from prtkit.compress import CompressedTransfer
    from prtkit.relight import kernels

    k, m, order = 256, 8, 5
    t = rng.random((n, 3, order * order), dtype=np.float32)
    L = rng.normal(size=(order * order, 3)).astype(np.float32)
    ct = CompressedTransfer(
        labels=rng.integers(0, k, n).astype(np.uint8),
        weights=rng.integers(-32767, 32768, (n, m)).astype(np.int16),
        means=rng.integers(-32767, 32768, (k, 3 * order * order)).astype(np.int16),
        bases=rng.integers(-32767, 32768, (k, m, 3 * order * order)).astype(np.int16),
        shape=(3, order * order),
        bits=16,
        weight_scale=np.full((k, m), 1 / 32767, np.float32),
        mean_scale=np.full(k, 1 / 32767, np.float32),
        basis_scale=np.full(k, 1 / 32767, np.float32),
    )
    read = _read_cpca_kernel()
    A, E = ct.cluster_light(L)
    flat_w = ct.weights.reshape(-1)
    dense_fused, dense_numpy, cpca_relight, cpca_kernel, cpca_numpy, plain = best_interleaved(
        [
            lambda: kernels.dense(t, L, "numba"),
            lambda: kernels.dense(t, L, "numpy"),
            lambda: ct.relight(L),  # mesh order: the per-cluster light products, then the fused kernel
            lambda: kernels.cpca(ct.labels, ct.weights, A, E, "numba"),  # the kernel alone
            lambda: kernels.cpca_numpy(ct.labels, ct.weights, A, E),
            lambda: _threads_like_the_kernel(read, ct.labels, flat_w),
        ],
        repeats=15,
    )
    stored = ct.labels.nbytes + ct.weights.nbytes
    size = f"{n / 1e6:g}M" if n >= 1_000_000 else f"{n // 1000}k"
    row = {
        "dense_fused_ms": 1e3 * dense_fused,
        "dense_numpy_ms": 1e3 * dense_numpy,
        "cpca_fused_ms": 1e3 * cpca_relight,
        "cpca_kernel_ms": 1e3 * cpca_kernel,
        "cpca_numpy_ms": 1e3 * cpca_numpy,
        "cpca_plain_read_ms": 1e3 * plain,
        "cpca_speedup_vs_dense_fused": dense_fused / cpca_relight,
        "cpca_speedup_vs_dense_numpy": dense_numpy / cpca_relight,
        "cpca_over_plain_read": cpca_relight / plain,
        "cpca_kernel_over_plain_read": cpca_kernel / plain,
        "bytes_per_vertex_dense_over_cpca": t.nbytes / stored,
    }
    print(
        f"  {size} x 3x25, K={k} M={m} 16-bit, mesh order: dense fused {row['dense_fused_ms']:.1f} ms "
        f"(numpy {row['dense_numpy_ms']:.1f} ms); CPCA relight {row['cpca_fused_ms']:.2f} ms (kernel alone "
        f"{row['cpca_kernel_ms']:.2f}, numpy {row['cpca_numpy_ms']:.1f}); plain read of its labels + weights "
        f"({stored / 1e6:.0f} MB) {row['cpca_plain_read_ms']:.2f} ms: CPCA {row['cpca_speedup_vs_dense_fused']:.1f}x "
        f"faster than the fused dense ({row['bytes_per_vertex_dense_over_cpca']:.0f}x fewer bytes), "
        f"{row['cpca_over_plain_read']:.1f}x its plain read (kernel {row['cpca_kernel_over_plain_read']:.1f}x)",
        flush=True,
    )
    return {f"cpca vs dense {size} order 5 RGB": row}


def run() -> dict:
    from prtkit.relight import kernels

    rng = np.random.default_rng(0)
    read = _read_kernel()
    out: dict = {}
    for channels in (1, 3):
        t = rng.random((1_800_000, channels, 16), dtype=np.float32)
        L = rng.normal(size=(16, 3)).astype(np.float32)
        flat = t.reshape(len(t), -1)
        fused, numpy_, read_np, read_nb = best_interleaved(
            [
                lambda: kernels.dense(t, L, "numba"),
                lambda: kernels.dense(t, L, "numpy"),
                lambda: t.sum(),
                lambda: read(flat),
            ]
        )
        gb = t.nbytes / 1e9
        plain = min(read_np, read_nb)
        row = {
            "fused_GBps": gb / fused,
            "numpy_GBps": gb / numpy_,
            "read_numpy_sum_GBps": gb / read_np,
            "read_numba_GBps": gb / read_nb,
            "fused_over_read": plain / fused,
            "fused_ms": 1e3 * fused,
            "numpy_ms": 1e3 * numpy_,
        }
        out[f"dense 1.8M x {channels}x16"] = row
        print(
            f"  dense 1.8M x {channels}x16 ({gb * 1e3:.0f} MB): fused {row['fused_GBps']:5.1f} GB/s "
            f"({row['fused_ms']:.1f} ms), numpy {row['numpy_GBps']:5.1f} GB/s ({row['numpy_ms']:.1f} ms); "
            f"plain read {gb / read_np:5.1f} (numpy sum) / {gb / read_nb:5.1f} (numba) GB/s: "
            f"fused = {100 * row['fused_over_read']:.0f} % of the faster read",
            flush=True,
        )

    for n in (1_000_000, 100_000):
        out.update(_cpca_vs_dense(rng, n))
    return out


if __name__ == "__main__":
    run()
