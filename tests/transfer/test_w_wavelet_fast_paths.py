"""The wavelet bakes' cheaper compiled paths (issue 30) keep their bytes.

* the unshadowed texel integrals skip texels wholly below the tangent plane: against the sum written out
  here, one sub-sample at a time, for normals along the axes (the horizon on texel edges), near them and
  random;
* the diffuse strata draw their jitter a few vertices at a time from two copies of the block's generator:
  whole bakes against the numpy path (one draw of the block's stream), with blocks and chunks cut short,
  and across thread counts;
* the encoder's per-thread scratch: reused across sizes, bit depths and column types (the bakes' int16),
  against forward Haar + quantise + np.nonzero, the parts it returned earlier left as they were;
* the glossy bake's per-thread texel sums: the dense rows of a many-block bake against the numpy path;
* an analytic lobe's factors kept per process: each call its own copy, the singular values the SVD's.
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit import wavelet
from prtkit.geometry import combine, finish_mesh
from prtkit.transfer import BakeOptions, trace_kernels
from prtkit.transfer.separable_brdf import Lobe, factor_brdf
from prtkit.transfer.wavelet import bake_wavelet, transfer_cubes, unshadowed_cubes
from prtkit.transfer.wavelet_glossy import glossy_transfer_cubes
from prtkit.transfer.wavelet_kernels import encode_rows

pytest.importorskip("numba")


sys.path.insert(0, str(Path(__file__).resolve().parent))  # the compiled-loop fixture, shared
import test_trace_kernels as shared  # noqa: E402

compiled, _numpy = shared.compiled, shared._numpy  # the fixture (bakes of any size use the compiled loops)


def _sparse_bytes(t):
    return [np.asarray(getattr(t, k)).tobytes() for k in ("indptr", "rows", "values", "step")]


def _ball_over_plane(detail: int):
    """A sphere over a plane (occluded, free and grazing rays; the plane's normals along +y)."""
    parts = [icosphere(detail, 0.5, (0.0, 0.6, 0.0)), grid_plane(8, 3.0)]
    p, f, _ = combine(parts)
    return finish_mesh("scene", p, f, np.vstack([m.normals for m in parts]))


@pytest.mark.parametrize("size, sub", [(4, 3), (8, 4)])
def test_unshadowed_texels_are_the_ordered_sum(compiled, size, sub):
    rng = np.random.default_rng(size)
    axes = np.vstack([np.eye(3), -np.eye(3)])
    near = axes + rng.normal(scale=1e-7, size=axes.shape)  # the horizon a hair off the texel edges
    diag = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 1.0], [0.0, -1.0, 1.0]])
    nrm = np.vstack([axes, near, diag, rng.normal(size=(40, 3))])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    dirs, w = wavelet.supersample(size, sub)
    d, w = dirs.reshape(6 * size * size, sub * sub, 3), w.reshape(6 * size * size, sub * sub)
    ref = np.zeros((len(nrm), 6 * size * size))
    for k in range(sub * sub):  # elementwise: each texel's terms added in order, as the loop's scalar sum
        x, y, z = d[None, :, k, 0], d[None, :, k, 1], d[None, :, k, 2]
        c = (nrm[:, None, 0] * x + nrm[:, None, 1] * y) + nrm[:, None, 2] * z
        ref += np.maximum(c, 0.0) * w[None, :, k]
    got = unshadowed_cubes(nrm, size, sub)
    assert got.tobytes() == ref.tobytes()
    assert np.count_nonzero(got == 0.0) > got.size // 3  # the texels below the plane, skipped or not: 0.0


def test_diffuse_strata_chunks_are_the_block_stream(compiled):
    mesh = _ball_over_plane(3)  # 723 vertices: blocks of 170 at N 8 (a last short one), chunks of 4 and 2
    opt = BakeOptions(mode="shadowed", quiet=True, seed=12, threads=1)
    fast = bake_wavelet(mesh, 8, opt, bits=16).transfer
    slow = _numpy(compiled, lambda: bake_wavelet(mesh, 8, opt, bits=16).transfer)
    assert _sparse_bytes(fast) == _sparse_bytes(slow)
    three = BakeOptions(mode="shadowed", quiet=True, seed=12, threads=3)
    assert _sparse_bytes(bake_wavelet(mesh, 8, three, bits=16).transfer) == _sparse_bytes(fast)
    # a ray count whose strata are not a power of two per side (sub 3, M 24), the pixel-domain cubes
    cubes = transfer_cubes(mesh, 8, opt, rays=27 * 64 * 3)
    assert cubes.tobytes() == _numpy(compiled, lambda: transfer_cubes(mesh, 8, opt, rays=27 * 64 * 3)).tobytes()


def test_unoccluded_compiled_shadowed_is_unshadowed(compiled):
    m = icosphere(3)  # convex: no ray is blocked, every texel's visible fraction is 1
    a = transfer_cubes(m, 8, BakeOptions(mode="shadowed", quiet=True))
    b = transfer_cubes(m, 8, BakeOptions(mode="unshadowed", quiet=True))
    # U (den / den) is U to an ulp of float64, and the traced cubes are kept in float32: float32(U) exactly
    assert a.tobytes() == b.astype(np.float32).astype(np.float64).tobytes()


def test_encoder_scratch_is_reused_safely(compiled):
    kern = trace_kernels.kernels(1)
    bufs = threading.local()
    rng = np.random.default_rng(3)
    earlier = []
    for rows, size, bits, compact in ((9, 4, 8, True), (3, 4, 32, False), (5, 2, 16, True), (12, 4, 6, False)):
        x = rng.normal(size=(rows, 6 * size * size)) * np.exp(rng.uniform(-5, 2, (rows, 1)))
        x[rows // 2, ::3] = 0.0
        q, step = wavelet.quantize(wavelet.cube_to_wavelet(x.reshape(rows, 6, size, size)), bits)
        r, c = np.nonzero(q)
        (got_r, got_c, got_v), st = encode_rows(kern, x.copy(), size, bits, 100, bufs, compact)
        assert got_c.dtype == (np.int16 if compact else np.int64) and got_c.tobytes() == c.astype(got_c.dtype).tobytes()
        assert got_r.tobytes() == (r + 100).astype(np.int32).tobytes()
        assert got_v.dtype == q.dtype and got_v.tobytes() == q[r, c].tobytes() and st.tobytes() == step.tobytes()
        earlier.append(((got_r, got_c, got_v), (got_r.copy(), got_c.copy(), got_v.copy())))
    for part, kept in earlier:  # copies, not views of the scratch the later calls overwrote
        assert all(a.tobytes() == b.tobytes() for a, b in zip(part, kept))


def test_glossy_dense_rows_of_many_blocks(compiled):
    mesh = _ball_over_plane(4)  # 2643 vertices: 7 blocks of 384-stratum vertices at N 4
    brdf = factor_brdf(Lobe("phong", 20.0), 2, 16)
    opt = BakeOptions(mode="shadowed", quiet=True, seed=2, threads=2)
    fast = glossy_transfer_cubes(mesh, brdf, 4, opt)
    slow = _numpy(compiled, lambda: glossy_transfer_cubes(mesh, brdf, 4, opt))
    assert fast.tobytes() == slow.tobytes()


def test_factored_brdf_is_kept_per_material_as_copies():
    lobe = Lobe("blinn", 37.0)
    first = factor_brdf(lobe, 3, 12)
    first.view_table[:] = 0.0  # a caller's own copy: the next bake of the material gets the factors again
    again = factor_brdf(Lobe("blinn", 37.0), 3, 12)
    assert again.view_table is not first.view_table and np.abs(again.view_table).max() > 0
    # the reference: the SVD of the sampled lobe (Eckart-Young), singular values to rounding
    from prtkit.transfer.separable_brdf import sample_matrix, settled

    assert again.sigma.tobytes() == settled(np.linalg.svd(sample_matrix(lobe, 12), compute_uv=False)).tobytes()
    assert factor_brdf(lobe, 2, 12).terms == 2  # another K: its own entry


@pytest.mark.parametrize("tfar", [np.inf, 0.25])
def test_glossy_strata_of_the_c_loop_are_numbas(compiled, tfar):
    """prtkit's C loop makes the glossy strata and casts them at once: the same kept strata (local directions,
    indices: bit for bit) as numba's ``glossy_rays``, and embreex's occlusion of numba's rays, to infinity
    and to a distance that cuts some of them short (the rays' length and tfar both count)."""
    from prtkit.geometry import RayScene
    from prtkit.transfer.tangent_frames import local_frames
    from prtkit.transfer.wavelet_kernels import STRATA_BOUNDS, seed_key

    mesh = _ball_over_plane(3)
    native = RayScene(mesh.positions, mesh.faces)
    compiled.setenv("PRTKIT_NATIVE", "0")
    plain = RayScene(mesh.positions, mesh.faces)
    compiled.delenv("PRTKIT_NATIVE")
    assert native.loops is not None and plain.loops is None
    kern = trace_kernels.kernels(1)
    m, lo, hi = 12, 30, 90
    centres = (np.arange(m) + 0.5) / m * 2.0 - 1.0
    frames = local_frames(mesh.normals.astype(np.float32).astype(np.float64))
    origins = (mesh.positions + 1e-4 * mesh.normals).astype(np.float32)
    cap = (hi - lo) * 6 * m * m
    loc, index, occ = np.empty((cap, 3)), np.empty(cap, np.int64), np.empty(cap, np.uint8)
    args = (seed_key(3), lo, hi, m, centres, frames, origins)
    cnt = native.loops.glossy_strata(*args, tfar, np.array(STRATA_BOUNDS), loc, index, occ)
    o, d, loc2, index2 = (
        np.empty((cap, 3), np.float32),
        np.empty((cap, 3), np.float32),
        np.empty((cap, 3)),
        np.empty(cap, np.int64),
    )
    cnt2 = kern["glossy_rays"](*args, o, d, loc2, index2)
    assert cnt == cnt2 and 0 < cnt < cap
    assert loc[:cnt].tobytes() == loc2[:cnt].tobytes() and index[:cnt].tobytes() == index2[:cnt].tobytes()
    ref = plain.occluded(o[:cnt], d[:cnt], tfar)
    assert np.array_equal(occ[:cnt].view(bool), ref) and 0.05 < ref.mean() < 0.95
    if np.isfinite(tfar):  # the distance matters: some rays reach something beyond it
        assert ref.sum() < plain.occluded(o[:cnt], d[:cnt]).sum()


@pytest.mark.parametrize("max_distance", [None, 0.4])
def test_glossy_bake_through_the_c_loop_has_the_bytes_without_it(compiled, max_distance):
    from prtkit.geometry.embree_loops import Loops
    from prtkit.transfer.wavelet_glossy import bake_wavelet_glossy

    mesh = _ball_over_plane(3)
    brdf = factor_brdf(Lobe("phong", 20.0), 2, 16)
    opt = BakeOptions(mode="shadowed", quiet=True, seed=1, threads=2, max_distance=max_distance)
    blocks, strata = [], Loops.glossy_strata
    compiled.setattr(Loops, "glossy_strata", lambda self, *a: blocks.append(a[1:3]) or strata(self, *a))
    fast = bake_wavelet_glossy(mesh, brdf, 4, opt)
    assert sorted(blocks)[0][0] == 0 and sum(hi - lo for lo, hi in blocks) == mesh.n_vertices  # the C loop
    compiled.setenv("PRTKIT_NATIVE", "0")
    slow = bake_wavelet_glossy(mesh, brdf, 4, opt)
    assert _sparse_bytes(fast.transfer) == _sparse_bytes(slow.transfer) and fast.transfer.nnz > 0
