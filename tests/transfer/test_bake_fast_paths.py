"""The faster paths of the bakes (issue 30) give the bits of the plain formulas they replace.

References, written out here: ``np.ldexp`` rounding for the fixed-point basis of ``exact_terms``; the numpy
strata of the glossy wavelet bake (``_Strata.directions`` + ``to_local``, every stratum, lit or not) for the
compiled ray loop that skips whole rows below the horizon; ``prtkit.wavelet.sparse_from_rows`` (a stable
argsort) for the threaded counting sort; the row-by-row float32 formula for the numpy ray making.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from prtkit import wavelet
from prtkit.geometry.raycast import RayScene
from prtkit.transfer.exact_sums import exact_terms
from prtkit.transfer.tracing import Tracer


def _ldexp_reference(b, terms):
    top = float(np.max(np.abs(b)))
    s = 52 - max(1, int(terms) - 1).bit_length() - math.frexp(top)[1]
    return np.ldexp(np.rint(np.ldexp(b, s)), -s)


@pytest.mark.parametrize("scale", [1.0, 1e-3, 3e5, 1e-290, 1e-310, 1e300, 2.0**-1000])
@pytest.mark.parametrize("terms", [1, 64, 1024, 1 << 20])
def test_exact_terms_is_the_ldexp_rounding(scale, terms):
    rng = np.random.default_rng(terms)
    b = rng.normal(size=(257, 9)) * scale
    b[0, :3] = [0.0, -0.0, 5e-324]  # zeros and the smallest subnormal
    b[1] *= rng.uniform(0, 1e-30, 9)  # entries far below the largest: rounded to the grid or to zero
    b[2, :3] = [1e-25 * scale, -3e-22 * scale, 7e-30]  # scaled below the normal range when s < 0
    got = exact_terms(b, terms)
    assert got.tobytes() == _ldexp_reference(b, terms).tobytes()


def test_tracer_numpy_rays_are_the_float32_formula():
    rng = np.random.default_rng(2)
    v, r = 37, 29
    frames = rng.normal(size=(v, 3, 3))
    pattern = rng.normal(size=(r, 3))
    pos, nrm = rng.normal(size=(v, 3)), rng.normal(size=(v, 3))
    scene = RayScene(np.eye(3), np.array([[0, 1, 2]]))
    t = Tracer(scene, pos, nrm, frames, pattern, 1e-3, None)
    assert t._kernels is None  # a small bake: numpy makes the rays
    f, p = frames.astype(np.float32), pattern.astype(np.float32)
    want = np.empty((v, r, 3), np.float32)
    for i in range(3):
        for k in range(r):  # one vertex frame row against one pattern row at a time, left to right
            want[:, k, i] = (f[:, i, 0] * p[k, 0] + f[:, i, 1] * p[k, 1]) + f[:, i, 2] * p[k, 2]
    o, d = t.rays(5, 30)
    assert d.tobytes() == want[5:30].reshape(-1, 3).tobytes()
    assert o.tobytes() == np.repeat((pos + 1e-3 * nrm).astype(np.float32)[5:30], r, axis=0).tobytes()


def _normals():
    """Random normals, the axes and their diagonals (rows of strata exactly at the horizon), near-axis ones."""
    rng = np.random.default_rng(7)
    n = [rng.normal(size=(40, 3))]
    axes = np.vstack([np.eye(3), -np.eye(3)])
    n.append(axes)
    n.append(np.array([[1.0, 1, 0], [0, 1, -1], [1, 0, 1], [1, 1, 1], [-1, 1, -1]]))
    n.append(axes + 1e-9 * rng.normal(size=axes.shape))
    n = np.vstack(n)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.mark.parametrize("size, sub", [(4, 2), (8, 1), (2, 5)])
def test_glossy_rays_kernel_is_the_numpy_strata(size, sub):
    pytest.importorskip("numba")
    from prtkit.transfer import trace_kernels
    from prtkit.transfer.tangent_frames import local_frames, to_local
    from prtkit.transfer.wavelet_glossy import _Strata
    from prtkit.transfer.wavelet_kernels import seed_key

    kern = trace_kernels.kernels(1 << 40)
    assert kern is not None
    normals = _normals()
    v = len(normals)
    frames = local_frames(normals)
    strata = _Strata(size, sub, 11)
    origins = np.arange(3 * v, dtype=np.float32).reshape(v, 3)
    m = strata.m
    d_ref = strata.directions(0, v)  # (v, 6, M, M, 3)
    loc_ref = to_local(frames, d_ref)
    lit = np.nonzero(loc_ref[..., 2] > 0)
    cap = v * 6 * m * m
    o, d = np.empty((cap, 3), np.float32), np.empty((cap, 3), np.float32)
    loc, index = np.empty((cap, 3)), np.empty(cap, np.int64)
    cnt = kern["glossy_rays"](seed_key(11), 0, v, m, strata.centres, frames, origins, o, d, loc, index)
    assert cnt == len(lit[0])
    assert index[:cnt].tobytes() == np.ravel_multi_index(lit, (v, 6, m, m)).astype(np.int64).tobytes()
    assert loc[:cnt].tobytes() == loc_ref[lit].tobytes()
    assert d[:cnt].tobytes() == d_ref[lit].astype(np.float32).tobytes()
    assert o[:cnt].tobytes() == origins[lit[0]].tobytes()


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("threads", [1, 2, 3])
def test_sparse_rows_is_the_stable_regrouping(bits, threads):
    pytest.importorskip("numba")
    from prtkit.transfer import trace_kernels
    from prtkit.transfer.wavelet_kernels import sparse_rows

    kern = trace_kernels.kernels(1 << 40)
    rng = np.random.default_rng(bits + threads)
    size, per_part = 2, 9
    m = 6 * size * size
    dt = wavelet.value_dtype(bits)
    parts, row0 = [], 0
    for p in range(11):
        k = 0 if p in (0, 4) else int(rng.integers(1, 60))  # empty parts too
        rows = np.sort(rng.integers(0, per_part, k)).astype(np.int32) + row0
        cols = rng.integers(0, m, k).astype(np.int64)
        parts.append((rows, cols, rng.integers(-100, 100, k).astype(dt)))
        row0 += per_part
    step = rng.uniform(0, 1, row0)
    got = sparse_rows(kern, size, row0, 1, bits, parts, step, threads)
    want = wavelet.sparse_from_rows(size, row0, 1, bits, parts, step)
    for name in ("indptr", "rows", "values", "step"):
        a, b = np.asarray(getattr(got, name)), np.asarray(getattr(want, name))
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
