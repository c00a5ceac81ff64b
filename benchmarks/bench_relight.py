"""Relight bandwidth (issue 19): the fused kernels against numpy and against a plain read of the transfer.

Side by side in one run, calls interleaved, best of several repeats (these machines are shared):

* dense transfer, 1.8M vertices x 16 coefficients, 1 and 3 channels: GB/s of the transfer read by
  the numba kernel, by numpy's product (prtkit's previous path), and by a plain read of the same
  array -- numpy's ``sum`` and a numba ``prange`` sum (the plain read with the kernels' threads);
  the target is >= 80 % of the faster plain read;
* CPCA in mesh order against dense order-5 RGB at 1M and 100k vertices (K = 256 clusters, M = 8,
  16-bit weights): the target is >= 5x faster (issue 30); CPCA is also timed against a plain read of its
  own labels and weights and a plain write of its output (the floors of its one pass), and split into its
  per-cluster light products and its kernel alone (light products given).  Best and median wall times, and
  the best CPU times of the main ones on one thread (what a loaded machine disturbs least).

Synthetic random transfer: the products' cost does not depend on the values.
"""

from __future__ import annotations

import time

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


def _write_kernel():
    import numba

    @numba.njit(parallel=True)
    def write(n):  # a fresh (N, 3) float32 output filled, as the relight allocates and writes its own
        out = np.empty((n, 3), np.float32)
        for v in numba.prange(n):
            out[v, 0] = 1.0
            out[v, 1] = 2.0
            out[v, 2] = 3.0
        return out

    return write


def _threads_like_the_kernel(fn, *args):
    """``fn(*args)`` on the threads the CPCA kernel uses for this size (one below SERIAL_VALUES)."""
    import numba

    from prtkit.relight import kernels

    labels, weights = args[0], args[1]
    if labels.size + weights.size >= kernels.SERIAL_VALUES:
        return fn(*args)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return fn(*args)
    finally:
        numba.set_num_threads(before)


def _times_interleaved(fns, repeats: int) -> list[list[float]]:
    """Every wall time of each function, calls alternated so machine noise hits all alike (one warm-up each)."""
    for f in fns:
        f()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for i, f in enumerate(fns):
            t = time.perf_counter()
            f()
            times[i].append(time.perf_counter() - t)
    return times


def _one_thread_cpu(fns, repeats: int) -> list[float]:
    """Best CPU seconds of each function on one numba thread, alternated: the calling thread's own time
    (``time.thread_time``), which a shared machine's other jobs do not add to, as they do to wall time."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for f in fns:
            f()
        best = [float("inf")] * len(fns)
        for _ in range(repeats):
            for i, f in enumerate(fns):
                t = time.thread_time()
                f()
                best[i] = min(best[i], time.thread_time() - t)
    finally:
        numba.set_num_threads(before)
    return best


def _cpca_vs_dense(rng, n: int) -> dict:
    """CPCA in mesh order (K 256, M 8, 16-bit) against the fused dense product and a plain read of its own data.

    Also the split of the CPCA relight: its per-cluster light products (``cluster_light``), its kernel alone,
    and the floors of its one pass: a plain read of its labels and weights and a plain write of its output.
    """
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
    read, write = _read_cpca_kernel(), _write_kernel()
    A, E = ct.cluster_light(L)
    flat_w = ct.weights.reshape(-1)
    names = (
        "dense_fused dense_numpy cpca_fused cpca_cluster_light cpca_kernel cpca_numpy cpca_plain_read cpca_plain_write"
    )
    times = _times_interleaved(
        [
            lambda: kernels.dense(t, L, "numba"),
            lambda: kernels.dense(t, L, "numpy"),
            lambda: ct.relight(L),  # mesh order: the per-cluster light products, then the fused kernel
            lambda: ct.cluster_light(L),  # the per-cluster light products alone
            lambda: kernels.cpca(ct.labels, ct.weights, A, E, "numba"),  # the kernel alone
            lambda: kernels.cpca_numpy(ct.labels, ct.weights, A, E),
            lambda: _threads_like_the_kernel(read, ct.labels, flat_w),
            lambda: _threads_like_the_kernel(lambda lab, w: write(lab.shape[0]), ct.labels, flat_w),
        ],
        repeats=15,
    )
    cpu = _one_thread_cpu(
        [
            lambda: kernels.dense(t, L, "numba"),
            lambda: ct.relight(L),
            lambda: ct.cluster_light(L),
            lambda: kernels.cpca(ct.labels, ct.weights, A, E, "numba"),
            lambda: read(ct.labels, flat_w),
        ],
        repeats=9,
    )
    best = {nm: 1e3 * min(ts) for nm, ts in zip(names.split(), times)}
    med = {nm: 1e3 * float(np.median(ts)) for nm, ts in zip(names.split(), times)}
    stored = ct.labels.nbytes + ct.weights.nbytes
    size = f"{n / 1e6:g}M" if n >= 1_000_000 else f"{n // 1000}k"
    floor = best["cpca_plain_read"] + best["cpca_plain_write"]
    row = {f"{nm}_ms": v for nm, v in best.items()}
    row.update({f"{nm}_median_ms": v for nm, v in med.items()})
    row.update(
        {
            "cpca_speedup_vs_dense_fused": best["dense_fused"] / best["cpca_fused"],
            "cpca_speedup_vs_dense_fused_median": med["dense_fused"] / med["cpca_fused"],
            "cpca_speedup_vs_dense_numpy": best["dense_numpy"] / best["cpca_fused"],
            "cpca_over_plain_read": best["cpca_fused"] / best["cpca_plain_read"],
            "cpca_kernel_over_plain_read": best["cpca_kernel"] / best["cpca_plain_read"],
            "cpca_kernel_over_read_plus_write": best["cpca_kernel"] / floor,
            "bytes_per_vertex_dense_over_cpca": t.nbytes / stored,
        }
    )
    one = dict(zip(("dense_fused", "cpca_fused", "cpca_cluster_light", "cpca_kernel", "cpca_plain_read"), cpu))
    row.update({f"one_thread_cpu_{nm}_ms": 1e3 * v for nm, v in one.items()})
    row["one_thread_cpu_cpca_speedup_vs_dense_fused"] = one["dense_fused"] / one["cpca_fused"]
    print(
        f"  {size} x 3x25, K={k} M={m} 16-bit, mesh order: dense fused {best['dense_fused']:.1f} ms "
        f"(numpy {best['dense_numpy']:.1f} ms); CPCA relight {best['cpca_fused']:.2f} ms (light products alone "
        f"{best['cpca_cluster_light']:.2f}, kernel alone {best['cpca_kernel']:.2f}, numpy {best['cpca_numpy']:.1f}): "
        f"{row['cpca_speedup_vs_dense_fused']:.1f}x faster than the fused dense "
        f"(medians {row['cpca_speedup_vs_dense_fused_median']:.1f}x; {row['bytes_per_vertex_dense_over_cpca']:.0f}x "
        f"fewer bytes)\n    plain read of its labels + weights ({stored / 1e6:.0f} MB) {best['cpca_plain_read']:.2f} ms, "
        f"plain write of its output ({12 * n / 1e6:.0f} MB) {best['cpca_plain_write']:.2f} ms: CPCA "
        f"{row['cpca_over_plain_read']:.1f}x its plain read (kernel {row['cpca_kernel_over_plain_read']:.1f}x, "
        f"{row['cpca_kernel_over_read_plus_write']:.1f}x read + write)\n    one thread, its CPU time: dense fused "
        f"{1e3 * one['dense_fused']:.1f} ms, CPCA relight {1e3 * one['cpca_fused']:.2f} ms (light products "
        f"{1e3 * one['cpca_cluster_light']:.2f}, kernel {1e3 * one['cpca_kernel']:.2f}, plain read "
        f"{1e3 * one['cpca_plain_read']:.2f}): {row['one_thread_cpu_cpca_speedup_vs_dense_fused']:.1f}x",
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
