"""The CPCA relight kernel (issue 30): exact to float32 rounding, and the same bits everywhere.

B[v, c] = A[l_v, c] + sum_j w[v, j] E[l_v, j, c] (Sloan 2003, eq. 4), summed in float32 in a fixed order.

* against a float64 reference written here: the radiance of the dense transfer decompressed in float64
  from the stored integers and scales, within the float32 rounding of the kernel's M + 1 terms;
* numba and numpy (``PRTKIT_NUMBA=0``) give the same bits, for 8/16/32-bit weights (int8, int16, float32,
  and float64 given by a caller), M = 0 (VQ) to 13, any label dtype;
* the kernel alone, for every size around its groups of vertices and its blocks and M = 0 to 17, gives the
  bits of a plain float32 loop written here and writes no float outside its output;
* child processes with 1 or 2 numba threads, numba compiled for the generic x86-64 CPU (no AVX), numpy on
  its baseline SIMD, OpenBLAS forced to its narrowest kernel, and numba switched off all give the bytes of
  the default run (tests/transfer/test_cpu_kernels.py does the same for the bakes).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from prtkit.compress import CompressedTransfer, compress_transfer
from prtkit.relight import kernels

EPS32 = 2.0**-24


def decompressed64(ct: CompressedTransfer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Means (K, D), bases (K, M, D) and per-vertex weights (N, M) in float64 from the stored values."""
    means = ct.means.astype(np.float64)
    bases = ct.bases.astype(np.float64)
    weights = ct.weights.astype(np.float64)
    if ct.mean_scale is not None:
        means *= ct.mean_scale[:, None]
        bases *= ct.basis_scale[:, None, None]
        weights *= ct.weight_scale[ct.labels]
    return means, bases, weights


def reference(ct: CompressedTransfer, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (N, 3) of the float64 dense transfer, and a float32 rounding bound per value."""
    means, bases, w = decompressed64(ct)
    c, n2 = ct.shape
    L = np.asarray(L, np.float64)
    lab = ct.labels.astype(np.int64)
    dense = (means[lab] + np.einsum("nm,nmd->nd", w, bases[lab])).reshape(-1, c, n2)
    ref = np.stack([dense[:, 0 if c == 1 else ch] @ L[:, ch] for ch in range(3)], axis=1)

    def absdot(v):  # sum_k |v_k| |L_k| per colour: v (..., C*n2) -> (..., 3)
        v = np.abs(v).reshape(v.shape[:-1] + (c, n2))
        return np.stack([v[..., 0 if c == 1 else ch, :] @ np.abs(L[:, ch]) for ch in range(3)], axis=-1)

    size = absdot(means)[lab] + np.einsum("nm,nmc->nc", np.abs(w), absdot(bases)[lab])
    return ref, (ct.weights.shape[1] + 3) * EPS32 * size


def small_transfer(n=3000, channels=3, order=4, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.normal(size=(n, channels, order * order)) * np.linspace(1, 0.1, order * order)
    t += 2 * (np.arange(n) % 5)[:, None, None]  # five loose clusters
    return t.astype(np.float32), rng.normal(size=(order * order, 3)).astype(np.float32)


@pytest.mark.parametrize("bits", (8, 16, 32))
@pytest.mark.parametrize("m", (0, 1, 6))
@pytest.mark.parametrize("channels", (1, 3))
def test_kernel_matches_the_float64_dense_radiance(bits, m, channels):
    t, L = small_transfer(channels=channels, seed=bits + m)
    ct = compress_transfer(t, 7, m, bits=bits, iterations=3)
    assert ct.weights.shape[1] == m
    assert m == 0 or ct.weights.dtype == {8: np.int8, 16: np.int16, 32: np.float32}[bits]
    ref, tol = reference(ct, L)
    A, E = ct.cluster_light(L)
    got = kernels.cpca(ct.labels, ct.weights, A, E, "numba")
    assert got.dtype == np.float32 and got.shape == ref.shape
    err = np.abs(got - ref)
    assert (err <= tol).all(), f"worst {float((err / tol).max()):.2f} x the float32 bound"
    assert kernels.cpca(ct.labels, ct.weights, A, E, "numpy").tobytes() == got.tobytes()
    assert ct.relight(L).tobytes() == got.tobytes()


@pytest.mark.parametrize("weight_dtype", (np.int8, np.int16, np.float32, np.float64))
@pytest.mark.parametrize("label_dtype", (np.uint8, np.int16, np.int64))
@pytest.mark.parametrize("m", (0, 1, 8, 13))
def test_numba_and_numpy_give_the_same_bits(weight_dtype, label_dtype, m):
    rng = np.random.default_rng(m)
    n, k = 50_001, 97  # a ragged last block
    labels = rng.integers(0, k, n).astype(label_dtype)
    scale = 100 if np.issubdtype(weight_dtype, np.integer) else 1
    w = (rng.normal(size=(n, m)) * scale).astype(weight_dtype)
    A = rng.normal(size=(k, 3)).astype(np.float32)
    E = (rng.normal(size=(k, m, 3)) / scale).astype(np.float32)
    got = kernels.cpca(labels, w, A, E, "numba")
    assert got.tobytes() == kernels.cpca(labels, w, A, E, "numpy").tobytes()
    assert got.tobytes() == kernels.cpca_numpy(labels, w, A, E, chunk=4097).tobytes()


def plain_loop(labels, w, A, E):
    """Eq. 4 vertex-array-wise in float32, the mean first, then j = 0..M-1, each product and sum rounded."""
    acc = A[labels].astype(np.float32)
    for j in range(w.shape[1]):
        acc = acc + w[:, j].astype(np.float32)[:, None] * E[labels, j].astype(np.float32)
    return acc


@pytest.mark.parametrize("weight_dtype", (np.int8, np.int16, np.float32))
def test_every_size_around_groups_and_blocks_writes_its_rows_only(weight_dtype):
    """The kernel works on groups of 2 * CPCA_PAIRS vertices and blocks of CPCA_BLOCK, and writes each row as
    four floats while the next row follows in its block: for sizes around both, every row has the plain loop's
    bits and the floats around the output (guards) are untouched."""
    from prtkit.relight.cpca_kernel import CPCA_BLOCK

    kernel = kernels._kernels()["cpca"]
    rng = np.random.default_rng(5)
    k = 11
    for n in (1, 2, 3, 4, 5, 7, 9, CPCA_BLOCK - 1, CPCA_BLOCK, CPCA_BLOCK + 1, 2 * CPCA_BLOCK + 3):
        for m in (0, 1, 7, 8, 9, 17):
            labels = rng.integers(0, k, n).astype(np.uint16)
            w = (rng.normal(size=(n, m)) * 50).astype(weight_dtype)
            A = rng.normal(size=(k, 3)).astype(np.float32)
            E = (rng.normal(size=(k, m, 3)) / 50).astype(np.float32)
            table = np.zeros((k, m + 1, 4), np.float32)
            table[:, 0, :3], table[:, 1:, :3] = A, E
            buf = np.full(3 * n + 8, -7.5, np.float32)
            out = buf[4 : 4 + 3 * n].reshape(n, 3)
            kernel(labels, w.reshape(-1), m, table.reshape(-1), out)
            assert out.tobytes() == plain_loop(labels, w, A, E).tobytes(), (n, m)
            assert (buf[:4] == -7.5).all() and (buf[4 + 3 * n :] == -7.5).all(), (n, m)


def test_uint8_labels_of_256_clusters_skip_the_range_check():
    A, E = np.zeros((256, 3), np.float32), np.zeros((256, 2, 3), np.float32)
    A[255] = 1
    out = kernels.cpca(np.array([255, 0], np.uint8), np.zeros((2, 2), np.int16), A, E, "numba")
    assert out.tolist() == [[1, 1, 1], [0, 0, 0]]
    with pytest.raises(ValueError, match="out of range"):
        kernels.cpca(np.array([255], np.uint8), np.zeros((1, 2), np.int16), A[:255], E[:255], "numba")


CHILD = r"""
import hashlib, os
import numpy as np
from prtkit.compress import CompressedTransfer
from prtkit.relight import kernels
rng = np.random.default_rng(0)
n, k, order = 150_000, 256, 5  # above kernels.SERIAL_VALUES: the parallel path
h = hashlib.sha256()
for bits, m, channels in ((8, 8, 3), (16, 8, 3), (32, 8, 3), (16, 0, 3), (16, 5, 1)):
    d = channels * order * order
    L = rng.normal(size=(order * order, 3)).astype(np.float32)
    labels = rng.integers(0, k, n).astype(np.uint8)
    if bits == 32:
        q = dict(weights=rng.normal(size=(n, m)).astype(np.float32), means=rng.normal(size=(k, d)).astype(np.float32),
                 bases=rng.normal(size=(k, m, d)).astype(np.float32))
    else:
        top, it = 2 ** (bits - 1) - 1, np.int8 if bits == 8 else np.int16
        q = dict(weights=rng.integers(-top, top + 1, (n, m)).astype(it),
                 means=rng.integers(-top, top + 1, (k, d)).astype(it),
                 bases=rng.integers(-top, top + 1, (k, m, d)).astype(it),
                 weight_scale=rng.random((k, m)).astype(np.float32) / top,
                 mean_scale=rng.random(k).astype(np.float32) / top,
                 basis_scale=rng.random(k).astype(np.float32) / top)
    ct = CompressedTransfer(labels=labels, shape=(channels, order * order), bits=bits, **q)
    out = kernels.cpca(ct.labels, ct.weights, *ct.cluster_light(L), "numba")
    assert (kernels._KERNELS is None) == (os.environ.get("PRTKIT_NUMBA") == "0")
    assert out.tobytes() == ct.relight(L).tobytes()
    h.update(out.tobytes())
print(h.hexdigest())
"""

#: Each child changes several things at once (a child compiles the kernels again: about 15 s each here).
VARIANTS = {
    "numba-1-thread-baseline-simd-prescott": {
        "NUMBA_NUM_THREADS": "1",
        "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
        "OPENBLAS_CORETYPE": "Prescott",
    },
    "numba-2-threads-generic-cpu": {"NUMBA_NUM_THREADS": "2", "NUMBA_CPU_NAME": "generic"},
    "numpy-fallback": {"PRTKIT_NUMBA": "0"},
}


def _digest(extra: dict[str, str]) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_NUM_THREADS", "NUMBA_CPU_NAME", "PRTKIT_NUMBA")}
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env={**env, **extra}, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


@pytest.fixture(scope="module")
def default_digest() -> str:
    return _digest({})


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_the_same_bytes_on_every_cpu_path_and_thread_count(variant, default_digest):
    assert _digest(VARIANTS[variant]) == default_digest
