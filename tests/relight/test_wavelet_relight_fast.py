"""The fused wavelet relight kernel (numba) against a dense numpy product written here (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

from prtkit.lights.wavelet import SparseLight
from prtkit.relight import wavelet as rw
from prtkit.wavelet import sparse_from_dense

pytest.importorskip("numba")


def _transfer(v, c, n, seed):
    """Dense Haar coefficients (V, C, 6 N^2): coarse columns full, fine ones sparse (as a bake's are)."""
    rng = np.random.default_rng(seed)
    m = 6 * n * n
    fill = np.geomspace(1.0, 0.01, m)  # share of rows stored per coefficient
    x = rng.normal(size=(v, c, m)) * (rng.random((v, c, m)) < fill)
    return x


def _reference(x, bits, idx, lv):
    """B[v, c] = sum_k (q step)[v, c', idx_k] L[k, c]: quantised as docs/wavelet.md says, by hand."""
    v, c, m = x.shape
    rows = x.reshape(v * c, m)
    if bits == 32:
        t = rows.astype(np.float32).astype(np.float64)
    else:
        qmax = 2 ** (bits - 1) - 1
        step = np.abs(rows).max(axis=1) / qmax
        step32 = step.astype(np.float32).astype(np.float64)  # the file keeps steps as float32
        t = np.rint(rows / np.where(step > 0, step, 1)[:, None]) * step32[:, None]
    t = t.reshape(v, c, m)[:, :, idx]  # (V, C, K)
    if c == 1:
        return t[:, 0, :] @ lv
    return np.einsum("vck,kc->vc", t, lv)


@pytest.mark.parametrize("channels", [1, 3])
@pytest.mark.parametrize("bits", [7, 16, 32])
def test_fused_kernel_matches_dense_product(channels, bits):
    n = 4
    v = rw.CHUNK + 517  # two chunks, the second partial (and for colour not a multiple of the chunk)
    x = _transfer(v, channels, n, seed=bits + channels)
    t = sparse_from_dense(x, bits)
    f = t.relight_form
    assert (f.slot >= 0).any() and (f.slot < 0).any(), "the test must cover dense and sparse columns"
    rng = np.random.default_rng(1)
    for k in (1, 17, 6 * n * n):
        idx = np.sort(rng.choice(6 * n * n, k, replace=False))
        lv = rng.normal(size=(k, 3))
        ref = _reference(x, bits, idx, lv)
        got = rw.fused_dot(t, idx, lv)
        assert got.shape == (v, 3) and got.dtype == np.float32
        scale = np.abs(ref).max()
        np.testing.assert_allclose(got, ref, rtol=0, atol=2e-5 * scale * np.sqrt(k))
        light = SparseLight(n, idx, lv)
        np.testing.assert_allclose(rw.relight_wavelet(t, light, backend="numpy"), ref, atol=2e-5 * scale * np.sqrt(k))


def test_threads_do_not_change_the_result_and_empty_light_is_zero():
    n = 4
    x = _transfer(3 * rw.CHUNK + 5, 3, n, seed=3)
    t = sparse_from_dense(x, 8)
    idx = np.arange(0, 6 * n * n, 3)
    lv = np.random.default_rng(2).normal(size=(idx.size, 3))
    one = rw.fused_dot(t, idx, lv, threads=1)
    two = rw.fused_dot(t, idx, lv, threads=2)
    assert np.array_equal(one, two)
    zero = rw.fused_dot(t, np.zeros(0, np.int64), np.zeros((0, 3)))
    assert zero.shape == (t.n_vertices, 3) and not zero.any()


def test_backend_is_checked():
    t = sparse_from_dense(_transfer(10, 1, 2, seed=0), 7)
    light = SparseLight(2, np.arange(3), np.ones((3, 3)))
    with pytest.raises(ValueError, match="backend"):
        rw.relight_wavelet(t, light, backend="gpu")
    with pytest.raises(ValueError, match="indices"):
        rw.fused_dot(t, np.array([24]), np.ones((1, 3)))
