"""Fused relight kernels (prtkit.relight.kernels) against float64 references written here.

Dense: B[v, c] = sum_k T[v, c', k] L[k, c] (c' = c, or 0 for 1-channel transfer).
CPCA:  B[v, c] = A[l_v, c] + sum_j w[v, j] E[l_v, j, c].
Both backends (numba, numpy), both channel counts, odd sizes and dtypes, and the fallback
when numba is missing, fails to compile or is switched off.
"""

from __future__ import annotations

import numpy as np
import pytest

from prtkit.compress import compress_transfer
from prtkit.relight import kernels, relight

BACKENDS = ("numba", "numpy")


def dense_reference(t, L):
    t = np.asarray(t, np.float64)
    L = np.asarray(L, np.float64)
    v, c, n2 = t.shape
    out = np.zeros((v, 3))
    for ch in range(3):
        src = t[:, 0 if c == 1 else ch, :]
        for k in range(n2):
            out[:, ch] += src[:, k] * L[k, ch]
    return out


def cpca_reference(labels, weights, A, E):
    out = np.zeros((len(labels), 3))
    w = np.asarray(weights, np.float64)
    for i, lab in enumerate(np.asarray(labels, np.int64)):
        out[i] = np.asarray(A[lab], np.float64)
        for j in range(w.shape[1]):
            out[i] += w[i, j] * np.asarray(E[lab, j], np.float64)
    return out


def close(got, ref, rtol=2e-5):
    assert got.dtype == np.float32 and got.shape == ref.shape
    scale = np.abs(ref).max() + 1e-30
    np.testing.assert_allclose(got, ref, rtol=0, atol=rtol * scale)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("channels", (1, 3))
@pytest.mark.parametrize("n, order", ((1, 1), (7, 3), (1001, 5), (333, 4)))
def test_dense_matches_reference(backend, channels, n, order):
    rng = np.random.default_rng(n * 10 + channels)
    t = rng.normal(size=(n, channels, order * order)).astype(np.float32)
    L = rng.normal(size=(order * order, 3)).astype(np.float32)
    close(kernels.dense(t, L, backend), dense_reference(t, L))
    close(relight(t, L, backend), dense_reference(t, L))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("channels", (1, 3))
def test_dense_float64_and_strided_input(backend, channels):
    rng = np.random.default_rng(3)
    t64 = rng.normal(size=(2 * 517, channels, 16))
    L = rng.normal(size=(16, 3))
    for t in (t64, t64[::2]):  # float64 as given, and a non-contiguous view
        close(kernels.dense(t, L, backend), dense_reference(t, L), rtol=1e-5)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "label_dtype, weight_dtype, m",
    ((np.uint8, np.float32, 4), (np.uint16, np.int16, 8), (np.int64, np.int8, 3), (np.uint8, np.float32, 0)),
)
def test_cpca_matches_reference(backend, label_dtype, weight_dtype, m):
    rng = np.random.default_rng(m)
    n, k = 1003, 17
    labels = rng.integers(0, k, n).astype(label_dtype)
    if np.issubdtype(weight_dtype, np.integer):
        hi = np.iinfo(weight_dtype).max
        weights = rng.integers(-hi, hi + 1, (n, m)).astype(weight_dtype)
    else:
        weights = rng.normal(size=(n, m)).astype(weight_dtype)
    A = rng.normal(size=(k, 3)).astype(np.float32)
    E = (rng.normal(size=(k, m, 3)) / (np.abs(weights.astype(float)).max(initial=0) + 1)).astype(np.float32)
    close(kernels.cpca(labels, weights, A, E, backend), cpca_reference(labels, weights, A, E))


@pytest.mark.parametrize("channels", (1, 3))
@pytest.mark.parametrize("bits", (32, 16, 8))
def test_compressed_relight_in_mesh_order_is_the_decompressed_product(channels, bits):
    # The compressed form's exit radiance is the dense product of its own reconstruction (Sloan 2003 eq. 4).
    rng = np.random.default_rng(bits + channels)
    t = rng.normal(size=(600, channels, 9)).astype(np.float32)
    ct = compress_transfer(t, 5, 3, bits=bits)
    L = rng.normal(size=(9, 3))
    ref = dense_reference(ct.decompress(), L)
    close(ct.relight(L), ref, rtol=1e-4)
    perm = ct.cluster_permutation()
    close(ct.relight(L, cluster_order=True), ref[perm], rtol=1e-4)


def test_cpca_refuses_labels_out_of_range():
    A = np.zeros((3, 3), np.float32)
    E = np.zeros((3, 2, 3), np.float32)
    with pytest.raises(ValueError, match="out of range"):
        kernels.cpca(np.array([0, 3], np.uint8), np.zeros((2, 2), np.float32), A, E, "numba")


def test_auto_uses_numpy_for_small_arrays():
    assert kernels.backend_for(1000) == "numpy"
    assert kernels.backend_for(1000, "numpy") == "numpy"
    with pytest.raises(ValueError, match="backend"):
        kernels.backend_for(1000, "gpu")


@pytest.fixture
def fresh_kernels(monkeypatch):
    """The module as on first use (no kernels compiled, nothing failed)."""
    monkeypatch.setattr(kernels, "_KERNELS", None)
    monkeypatch.setattr(kernels, "_FAILED", None)
    return monkeypatch


def test_falls_back_to_numpy_without_numba(fresh_kernels):
    def missing():
        raise ImportError("No module named 'numba'")

    fresh_kernels.setattr(kernels, "_compile", missing)
    rng = np.random.default_rng(5)
    t = rng.normal(size=(50, 3, 4)).astype(np.float32)
    L = rng.normal(size=(4, 3))
    with pytest.warns(RuntimeWarning, match="numba unavailable"):
        assert kernels.backend_for(10**9) == "numpy"
    close(kernels.dense(t, L, "numba"), dense_reference(t, L))
    labels = rng.integers(0, 4, 50)
    w = rng.normal(size=(50, 2)).astype(np.float32)
    A, E = rng.normal(size=(4, 3)), rng.normal(size=(4, 2, 3))
    close(kernels.cpca(labels, w, A, E, "numba"), cpca_reference(labels, w, A, E))


def test_falls_back_to_numpy_when_a_kernel_fails(fresh_kernels):
    def broken(*args):
        raise RuntimeError("numba: cannot compile")

    fresh_kernels.setattr(kernels, "_compile", lambda: {"dense1": broken, "dense3": broken, "cpca": broken})
    rng = np.random.default_rng(6)
    t = rng.normal(size=(40, 1, 9)).astype(np.float32)
    L = rng.normal(size=(9, 3))
    with pytest.warns(RuntimeWarning, match="kernel failed"):
        got = kernels.dense(t, L, "numba")
    close(got, dense_reference(t, L))
    assert kernels.backend_for(10**9) == "numpy"  # and numpy from then on


def test_numba_switched_off_by_environment(fresh_kernels):
    fresh_kernels.setenv("PRTKIT_NUMBA", "0")
    fresh_kernels.setattr(kernels, "_compile", lambda: pytest.fail("numba must not be compiled"))
    assert kernels.backend_for(10**9) == "numpy"
    t = np.ones((3, 1, 4), np.float32)
    close(kernels.dense(t, np.eye(4, 3), "numba"), dense_reference(t, np.eye(4, 3)))


def test_read_only_install_compiles_in_memory(fresh_kernels):
    # No writable cache location (a read-only install, no user cache): numba refuses cache=True at
    # decoration; the kernels are then compiled without a cache instead of falling back to numpy.
    caching = pytest.importorskip("numba.core.caching")
    fresh_kernels.setattr(caching.CacheImpl, "_locator_classes", [])
    rng = np.random.default_rng(7)
    t = rng.normal(size=(30, 3, 9)).astype(np.float32)
    L = rng.normal(size=(9, 3))
    close(kernels.dense(t, L, "numba"), dense_reference(t, L))
    assert kernels._KERNELS is not None and kernels._FAILED is None


def test_parallel_kernels_match_reference(monkeypatch):
    # The tests above are small enough to run on one thread; force the prange path.
    monkeypatch.setattr(kernels, "SERIAL_VALUES", 0)
    rng = np.random.default_rng(8)
    for channels in (1, 3):
        t = rng.normal(size=(2049, channels, 16)).astype(np.float32)
        L = rng.normal(size=(16, 3)).astype(np.float32)
        close(kernels.dense(t, L, "numba"), dense_reference(t, L))
    labels = rng.integers(0, 9, 2049).astype(np.uint8)
    w = rng.integers(-32767, 32768, (2049, 8)).astype(np.int16)
    A = rng.normal(size=(9, 3)).astype(np.float32)
    E = (rng.normal(size=(9, 8, 3)) / 32767).astype(np.float32)
    close(kernels.cpca(labels, w, A, E, "numba"), cpca_reference(labels, w, A, E))
