"""The sums of a diffuse bake do not depend on how its rays are cut into blocks (on any CPU).

A vertex's local SH sum over its rays used to be a float32 BLAS product of the block (``vis @ y``),
whose summation order BLAS picks by the matrix shape and the CPU's kernels: on some CPUs (AVX2 EPYC)
a vertex's bytes changed with the block it was traced in, so a streamed bake differed from the
in-memory one.  :func:`prtkit.transfer.exact_sums.ray_sums` makes every vertex's sum exact (a fixed-point
basis on which float64 adds never round), so its bytes are the same in any order.  These tests check
that in an order-independent way (so they fail on every CPU if a rounding, shape-dependent reduction
comes back), against an exactly rounded float64 reference, and on whole bakes cut into awkward blocks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.scale.stream import bake_streamed
from prtkit.transfer import BakeOptions, bake_diffuse
from prtkit.transfer.blockwise import DiffuseBlocks
from prtkit.transfer.exact_sums import exact_terms, ray_sums
from prtkit.transfer.tracing import vertex_blocks


def _in_order(vis, basis, rays):
    """Each vertex's sum of its visible basis rows, one float64 add at a time, in the order ``rays``."""
    out = np.zeros((vis.shape[0], basis.shape[1]))
    for r in rays:
        out += np.where(vis[:, r, None], basis[r], 0.0)
    return out


def _random_case(rays, width, seed, n=60):
    rng = np.random.default_rng(seed)
    vis = rng.random((n, rays)) < 0.6
    basis = rng.standard_normal((rays, width)) * np.exp(rng.uniform(-20, 3, (rays, 1)))  # wide exponent range
    return vis, basis, rng


@pytest.mark.parametrize("rays, width", [(16, 16), (37, 1), (100, 9), (3, 25), (1000, 4)])
def test_ray_sums_is_exact_in_any_order_and_any_block(rays, width):
    """Forward, backward and shuffled ray-by-ray sums of the rounded basis, math.fsum of it, and the rows
    of any block split: all the same bytes.  (With the unrounded basis, or in float32, the orders differ
    on any CPU: a BLAS product's order would then show.)"""
    vis, basis, rng = _random_case(rays, width, rays * 100 + width)
    whole = ray_sums(vis, basis)
    assert whole.dtype == np.float64 and whole.shape == (vis.shape[0], width)
    q = exact_terms(basis, rays)
    for order in (range(rays), range(rays - 1, -1, -1), rng.permutation(rays)):
        assert _in_order(vis, q, order).tobytes() == whole.tobytes()
    fsum = np.array([[math.fsum(q[vis[v], k]) for k in range(width)] for v in range(vis.shape[0])])
    assert fsum.tobytes() == whole.tobytes()
    for size in (1, 7, 333):
        parts = np.concatenate([ray_sums(vis[lo : lo + size], basis) for lo in range(0, len(vis), size)])
        assert parts.tobytes() == whole.tobytes(), size
    # The test has teeth: unrounded, the order shows (so a plain product could not pass the checks above).
    if rays >= 16:
        fwd, back = _in_order(vis, basis, range(rays)), _in_order(vis, basis, range(rays - 1, -1, -1))
        assert fwd.tobytes() != back.tobytes()


def test_ray_sums_matches_an_exactly_rounded_reference():
    """Against math.fsum of the unrounded basis (the exactly rounded float64 sum): off by the basis
    rounding only, so the float32 casts agree to float32 rounding (one ulp at most)."""
    rng = np.random.default_rng(7)
    rays = 256
    vis = rng.random((200, rays)) < 0.5
    basis = rng.standard_normal((rays, 16))
    got = ray_sums(vis, basis)
    want = np.array([[math.fsum(basis[vis[v], k]) for k in range(16)] for v in range(200)])
    bound = rays * rays * np.abs(basis).max() * 2.0**-51  # rays terms, each rounded by < rays * max * 2**-51
    assert np.all(np.abs(got - want) <= bound)
    assert np.all(np.abs(exact_terms(basis, rays) - basis) <= rays * np.abs(basis).max() * 2.0**-51)
    g32, w32 = got.astype(np.float32), want.astype(np.float32)
    ulp = np.spacing(np.maximum(np.abs(g32), np.abs(w32)))
    assert np.all(np.abs(g32.astype(float) - w32) <= ulp)


def test_exact_terms_edge_cases():
    assert not exact_terms(np.zeros((4, 2)), 4).any()
    tiny = np.array([[1e-300, -3e-310], [2e-305, 0.0]])
    q = exact_terms(tiny, 2)
    assert math.fsum(q[:, 0]) == q[0, 0] + q[1, 0]  # subnormal-range inputs: still exact
    assert np.all(np.abs(q - tiny) <= 2 * 1e-300 * 2.0**-51)
    with pytest.raises(ValueError, match="ray_sums"):
        ray_sums(np.ones((4, 5), bool), np.ones((6, 2)))


@pytest.fixture(scope="module")
def scene():
    return grid_plane(n=12, size=4.0), icosphere(2, radius=0.8, center=(0.0, 1.0, 0.0))


@pytest.mark.parametrize(
    "opt",
    [
        BakeOptions(mode="shadowed", order=4, rays=16, channels=3, seed=3),
        BakeOptions(mode="shadowed", order=6, rays=100, channels=1, seed=1),
    ],
)
def test_block_kernel_equals_in_memory_bake_for_awkward_blocks(scene, opt):
    """DiffuseBlocks.shadowed over blocks of 1, 7, 20 ... vertices: the bytes of bake_diffuse."""
    plane, ball = scene
    ref = bake_diffuse(plane, opt, blockers=[ball]).sets["shadowed"]
    job = DiffuseBlocks(plane, opt, [ball])
    for block_rays in (1, 7, 333, 7 * opt.rays, 1 << 17):
        blocks = vertex_blocks(job.n_trace, opt.rays, block_rays)
        got = np.concatenate([job.shadowed(lo, hi) for lo, hi in blocks])
        assert got.dtype == ref.dtype and got.tobytes() == ref.tobytes(), block_rays


@pytest.mark.parametrize(
    "opt",
    [
        BakeOptions(mode="shadowed", order=4, rays=16, channels=3, seed=3),
        BakeOptions(mode="interreflected", order=3, rays=12, bounces=2, seed=4),
    ],
)
def test_streamed_bytes_equal_in_memory_for_awkward_blocks(tmp_path, scene, opt):
    plane, ball = scene
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_mesh(plane, opt, blockers=[ball], store_all=True, source="plane.obj"))
    for block_rays in (1, 7 * opt.rays, 333):
        out = tmp_path / f"s{block_rays}.npz"
        bake_streamed(plane, out, opt, blockers=[ball], store_all=True, source="plane.obj", block_rays=block_rays)
        assert out.read_bytes() == ref.read_bytes(), (opt.mode, block_rays)
