"""The compiled bake loops (prtkit.transfer.trace_kernels, wavelet_kernels) give the numpy path's bytes.

Each loop replaces a numpy formula for large bakes; a bake's bytes must not depend on which ran (nor on
the threads or the blocks).  References: the ray directions written out here in float32, the unshadowed
texel integrals summed here one sub-sample at a time, forward_haar + quantize + np.nonzero for the encoder,
and whole bakes with numba switched off (PRTKIT_NUMBA=0) for the rest.
"""

from __future__ import annotations

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit import sh, wavelet
from prtkit.geometry import combine, finish_mesh
from prtkit.geometry.raycast import RayScene
from prtkit.transfer import BakeOptions, trace_kernels
from prtkit.transfer.sampling import hemisphere_pattern, vertex_frames
from prtkit.transfer.separable_brdf import Lobe, factor_brdf
from prtkit.transfer.tracing import Tracer
from prtkit.transfer.wavelet import bake_wavelet, transfer_cubes, unshadowed_cubes
from prtkit.transfer.wavelet_glossy import bake_wavelet_glossy, glossy_transfer_cubes
from prtkit.transfer.wavelet_kernels import encode_rows

pytest.importorskip("numba")


@pytest.fixture
def compiled(monkeypatch):
    """Bakes of any size use the compiled loops."""
    for name in ("MIN_KERNEL_RAYS", "MIN_TRACER_RAYS", "MIN_LOADED_RAYS"):
        monkeypatch.setattr(trace_kernels, name, 0)
    monkeypatch.setenv("PRTKIT_NUMBA", "1")
    assert trace_kernels.kernels(1) is not None
    return monkeypatch


def _numpy(monkeypatch, fn):
    monkeypatch.setenv("PRTKIT_NUMBA", "0")
    try:
        return fn()
    finally:
        monkeypatch.setenv("PRTKIT_NUMBA", "1")


def _scene():
    """A sphere over a plane: rays blocked, free and grazing."""
    parts = [icosphere(2, 0.5, (0.0, 0.6, 0.0)), grid_plane(6, 3.0)]
    p, f, _ = combine(parts)
    n = np.vstack([m.normals for m in parts])
    return finish_mesh("scene", p, f, n)


def _sparse_bytes(t):
    return [np.asarray(getattr(t, k)).tobytes() for k in ("indptr", "rows", "values", "step")]


def test_tracer_rays_are_the_float32_formula(compiled):
    mesh = _scene()
    a, b, g = vertex_frames(mesh.normals, 5)
    frames, pattern = sh.euler_yxy_matrix(a, b, g), hemisphere_pattern(37, 5)
    args = (RayScene(mesh.positions, mesh.faces), mesh.positions, mesh.normals, frames, pattern, 1e-4, None)
    fast = Tracer(*args)
    assert fast._kernels is not None
    f32, p32 = frames.astype(np.float32), pattern.astype(np.float32)
    ref = np.empty((mesh.n_vertices, 37, 3), np.float32)
    for i in range(3):  # one float32 multiply per product, the adds left to right (Tracer.rays' contract)
        ref[:, :, i] = (np.outer(f32[:, i, 0], p32[:, 0]) + np.outer(f32[:, i, 1], p32[:, 1])) + np.outer(
            f32[:, i, 2], p32[:, 2]
        )
    origins = np.repeat((mesh.positions + 1e-4 * mesh.normals).astype(np.float32), 37, axis=0)
    slow = _numpy(compiled, lambda: Tracer(*args))
    assert slow._kernels is None
    for t in (fast, slow):
        for lo, hi in ((0, mesh.n_vertices), (3, 11)):
            o, d = t.rays(lo, hi)
            assert d.tobytes() == ref[lo:hi].reshape(-1, 3).tobytes()
            assert o.tobytes() == origins[lo * 37 : hi * 37].tobytes()
            bo, bd = t._block_rays(lo, hi)
            assert bd.tobytes() == d.tobytes() and bo.tobytes() == o.tobytes()
        assert np.array_equal(t.visibility(0, mesh.n_vertices), fast.visibility(0, mesh.n_vertices))


def test_unshadowed_cubes_sum_in_order(compiled):
    nrm = np.random.default_rng(3).normal(size=(5, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    dirs, om = wavelet.supersample(2, 3)
    d, w = dirs.reshape(24, 9, 3), om.reshape(24, 9)
    ref = np.zeros((5, 24))
    for v in range(5):
        for t in range(24):
            for k in range(9):
                c = (nrm[v, 0] * d[t, k, 0] + nrm[v, 1] * d[t, k, 1]) + nrm[v, 2] * d[t, k, 2]
                ref[v, t] += max(c, 0.0) * w[t, k]
    assert unshadowed_cubes(nrm, 2, 3).tobytes() == ref.tobytes()
    assert _numpy(compiled, lambda: unshadowed_cubes(nrm, 2, 3)).tobytes() == ref.tobytes()


@pytest.mark.parametrize("bits", [6, 7, 8, 16, 32])
def test_encode_is_haar_quantize_nonzero(compiled, bits):
    rng = np.random.default_rng(bits)
    x = rng.normal(size=(7, 6 * 16)) * np.exp(rng.uniform(-30, 3, (7, 1)))
    x[2] = 0.0  # an empty row: step 0, no entries
    x[3] = np.round(rng.normal(size=96) * 4) / 2  # halves: rint's ties to even, after the transform
    x[4, ::5] = 0.0
    q, step = wavelet.quantize(wavelet.cube_to_wavelet(x.reshape(7, 6, 4, 4)), bits)
    r, c = np.nonzero(q)
    (rows, cols, vals), st = encode_rows(trace_kernels.kernels(1), x.copy(), 4, bits, 10)
    assert rows.dtype == np.int32 and rows.astype(np.int64).tobytes() == (r + 10).tobytes()
    assert cols.tobytes() == c.tobytes()
    assert vals.dtype == q.dtype and vals.tobytes() == q[r, c].tobytes() and st.tobytes() == step.tobytes()


@pytest.mark.parametrize(
    "size, rays, bits, mode",
    [(4, None, 8, "shadowed"), (2, 500, 32, "shadowed"), (4, 100, 7, "shadowed"), (8, None, 16, "unshadowed")],
)
def test_diffuse_wavelet_bake_same_bytes(compiled, size, rays, bits, mode):
    mesh = _scene()
    opt = BakeOptions(mode=mode, threads=2, quiet=True, seed=4)
    fast = bake_wavelet(mesh, size, opt, rays=rays, bits=bits).transfer
    slow = _numpy(compiled, lambda: bake_wavelet(mesh, size, opt, rays=rays, bits=bits).transfer)
    assert _sparse_bytes(fast) == _sparse_bytes(slow)
    if mode == "shadowed":
        cubes = transfer_cubes(mesh, size, opt, rays=rays)
        assert cubes.tobytes() == _numpy(compiled, lambda: transfer_cubes(mesh, size, opt, rays=rays)).tobytes()


@pytest.mark.parametrize(
    "size, rays, bits, mode, diffuse_row",
    [(4, None, 8, "shadowed", True), (2, 2000, 32, "shadowed", False), (4, None, 16, "unshadowed", True)],
)
def test_glossy_wavelet_bake_same_bytes(compiled, size, rays, bits, mode, diffuse_row):
    mesh = _scene()
    brdf = factor_brdf(Lobe("phong", 30.0), 3, 16)
    opt = BakeOptions(mode=mode, threads=2, quiet=True, seed=9)

    def bake(**kw):
        return bake_wavelet_glossy(mesh, brdf, size, opt, rays=rays, bits=bits, diffuse_row=diffuse_row, **kw)

    fast = bake().transfer
    assert _sparse_bytes(fast) == _sparse_bytes(_numpy(compiled, bake).transfer)
    assert _sparse_bytes(fast) == _sparse_bytes(bake(block_vertices=13).transfer)
    dense = glossy_transfer_cubes(mesh, brdf, size, opt, rays=rays, diffuse_row=diffuse_row)
    ref = _numpy(compiled, lambda: glossy_transfer_cubes(mesh, brdf, size, opt, rays=rays, diffuse_row=diffuse_row))
    assert dense.tobytes() == ref.tobytes()
