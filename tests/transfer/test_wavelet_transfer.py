"""prtkit.transfer.wavelet and prtkit.relight.wavelet: the wavelet baker and the sparse relight."""

import math

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit import wavelet
from prtkit.lights import envmap
from prtkit.lights.wavelet import cube_light
from prtkit.relight.wavelet import relight_wavelet
from prtkit.transfer import BakeOptions, bake_diffuse
from prtkit.transfer.wavelet import bake_wavelet, strata_per_side, transfer_cubes

N = 8


def white(n=N, value=1.0):
    return cube_light(np.full((6, n, n, 3), value))


@pytest.fixture(scope="module")
def scene():
    """A unit sphere of radius 0.5 one unit above a 4 x 4 ground plane (Ng's and issue 14's test scene)."""
    return grid_plane(24, 4.0), icosphere(3, 0.5, (0.0, 1.0, 0.0))


@pytest.mark.parametrize("channels", [1, 3])
def test_white_furnace_unshadowed(channels):
    m = icosphere(2)
    r = bake_wavelet(m, N, BakeOptions(mode="unshadowed", channels=channels), bits=32, albedo=(0.7, 0.5, 0.3))
    b = relight_wavelet(r.transfer, white())
    want = [0.7, 0.5, 0.3] if channels == 3 else [0.2126 * 0.7 + 0.7152 * 0.5 + 0.0722 * 0.3] * 3
    np.testing.assert_allclose(b, np.broadcast_to(want, b.shape), rtol=2e-3)


def test_unoccluded_shadowed_is_unshadowed():
    m = icosphere(2)  # convex: nothing occludes
    a = transfer_cubes(m, N, BakeOptions(mode="shadowed"))
    b = transfer_cubes(m, N, BakeOptions(mode="unshadowed"))
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert a.shape == (m.n_vertices, 1, 6, N, N)


def test_untruncated_product_equals_pixel_product(scene):
    plane, ball = scene
    opt = BakeOptions(mode="shadowed", seed=3)
    dense = transfer_cubes(plane, N, opt, blockers=[ball])[:, 0]  # (V, 6, N, N)
    sparse = bake_wavelet(plane, N, opt, bits=32, blockers=[ball]).transfer
    light = np.random.default_rng(0).random((6, N, N, 3)) * 4
    pixel = np.einsum("vfij,fijc->vc", dense, light)
    got = relight_wavelet(sparse, cube_light(light))
    np.testing.assert_allclose(got, pixel, rtol=1e-5)
    assert np.abs(sparse.to_dense()[:, 0] - wavelet.cube_to_wavelet(dense)).max() < 1e-6


def analytic_sun_fraction(points, sun_dirs, sun_w, center, radius):
    """(P,): (1/pi) sum_j V cos w_j over the sun texel's sample directions, V from exact ray-sphere hits."""
    oc = points[:, None, :] - center  # (P, 1, 3)
    b = np.einsum("pjk,jk->pj", np.broadcast_to(oc, (len(points), len(sun_dirs), 3)), sun_dirs)
    c = (oc * oc).sum(-1) - radius**2
    disc = b * b - c
    blocked = (disc > 0) & (-b - np.sqrt(np.maximum(disc, 0)) > 0)
    cos = np.maximum(sun_dirs[:, 1], 0.0)  # ground normal +Y
    return ((~blocked) * cos * sun_w).sum(1) / math.pi


def test_sun_behind_occluder_gives_the_analytic_hard_shadow(scene):
    plane, ball = scene
    n = N
    sun = np.array([0.45, 1.0, 0.25])
    sun /= np.linalg.norm(sun)
    f, r, c = (int(x) for x in wavelet.direction_to_texel(sun, n))
    light = np.zeros((6, n, n, 3))
    light[f, r, c] = 10.0
    res = bake_wavelet(plane, n, BakeOptions(mode="shadowed"), rays=48 * n * n, bits=16, blockers=[ball])
    assert strata_per_side(n, 48 * n * n) == 4
    b = relight_wavelet(res.transfer, cube_light(light))[:, 0]
    # Independent reference: 32 x 32 sub-directions of the sun texel through prtkit.lights.envmap's cube,
    # visibility from the exact sphere.
    k = 32
    fine = envmap.cube_directions(n * k)[f, r * k : (r + 1) * k, c * k : (c + 1) * k].reshape(-1, 3)
    fw = envmap.cube_texel_solid_angles(n * k)[r * k : (r + 1) * k, c * k : (c + 1) * k].reshape(-1)
    ref = 10.0 * analytic_sun_fraction(plane.positions, fine, fw, np.array([0.0, 1.0, 0.0]), 0.5)
    lit = ref.max()
    full, none = ref > 0.999 * lit, ref < 0.001 * lit
    assert none.sum() >= 10 and full.sum() >= 100  # a real shadow, and lit ground
    assert np.abs(b[full] - ref[full]).max() < 0.02 * lit
    assert np.abs(b[none]).max() < 0.02 * lit
    assert np.abs(b - ref).max() < 0.2 * lit  # penumbra: 16 rays per texel
    # The edge (half-lit contour) lies where the analytic geometry puts it.
    assert np.array_equal(b > 0.5 * lit, ref > 0.5 * lit) or np.mean((b > 0.5 * lit) != (ref > 0.5 * lit)) < 0.01


def test_quantised_bake_is_sparse_and_close(scene):
    plane, ball = scene
    opt = BakeOptions(mode="shadowed")
    ref = bake_wavelet(plane, N, opt, bits=32, blockers=[ball]).transfer
    light = np.random.default_rng(1).random((6, N, N, 3))
    b32 = relight_wavelet(ref, cube_light(light))
    fractions = []
    for bits in (6, 7, 8):
        s = bake_wavelet(plane, N, opt, bits=bits, blockers=[ball]).transfer
        assert s.values.dtype == np.int8 and s.bits == bits
        fractions.append(s.nonzero_fraction)
        b = relight_wavelet(s, cube_light(light))
        assert np.abs(b - b32).max() < 2.0 ** -(bits - 4) * np.abs(b32).max()
        # Each stored coefficient within half a step of the float one.
        err = np.abs(s.to_dense() - ref.to_dense())
        assert np.all(err <= s.step.reshape(-1, 1, 1) / 2 * (1 + 1e-5) + 1e-7)
    assert fractions[0] < fractions[1] < fractions[2] < ref.nonzero_fraction


def test_interreflection_adds_the_bounce_sh_agrees(scene):
    plane, ball = scene
    kw = dict(blockers=[ball], albedo=0.8)
    opt = BakeOptions(mode="interreflected", bounces=1)
    shad = relight_wavelet(bake_wavelet(plane, N, BakeOptions(mode="shadowed"), bits=32, **kw).transfer, white())
    inter = relight_wavelet(bake_wavelet(plane, N, opt, bits=32, **kw).transfer, white())
    assert np.all(inter >= shadow_floor(shad))
    # Under a constant light only the SH DC term matters: order 1 is exact there.
    sh_opt = BakeOptions(mode="interreflected", order=1, bounces=1, rays=512)
    sh_shad = bake_diffuse(plane, BakeOptions(mode="shadowed", order=1, rays=512), **kw).transfer[:, 0, 0]
    sh_inter = bake_diffuse(plane, sh_opt, **kw).transfer[:, 0, 0]
    c0 = 2 * math.sqrt(math.pi)  # constant radiance 1 in SH: L_0 = sqrt(4 pi)
    gain_sh = (sh_inter - sh_shad).mean() * c0
    gain_w = (inter - shad)[:, 0].mean()
    assert gain_w > 0.005
    assert gain_w == pytest.approx(gain_sh, rel=0.05)
    assert shad[:, 0].mean() == pytest.approx(sh_shad.mean() * c0, rel=0.02)


def shadow_floor(shad):
    return shad - 1e-6


def test_deterministic_whatever_the_threads(scene):
    plane, ball = scene
    a = bake_wavelet(plane, N, BakeOptions(mode="shadowed", threads=1), bits=8, blockers=[ball]).transfer
    b = bake_wavelet(plane, N, BakeOptions(mode="shadowed", threads=2), bits=8, blockers=[ball]).transfer
    for name in ("indptr", "rows", "values", "step"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_bad_input():
    m = icosphere(1)
    with pytest.raises(ValueError, match="power of two"):
        bake_wavelet(m, 12)
    with pytest.raises(ValueError, match="bits"):
        bake_wavelet(m, 8, bits=5)
    with pytest.raises(ValueError, match="modes"):
        bake_wavelet(m, 8, BakeOptions(mode="subsurface"))
    with pytest.raises(ValueError, match="rays"):
        bake_wavelet(m, 8, BakeOptions(mode="shadowed"), rays=0)
    t = bake_wavelet(m, 8, BakeOptions(mode="unshadowed")).transfer
    with pytest.raises(ValueError, match="cube size 4 does not match the transfer's cube size 8"):
        relight_wavelet(t, white(4))
    with pytest.raises(ValueError, match="wavelet light"):
        relight_wavelet(t, np.zeros((16, 3)))
    with pytest.raises(ValueError, match="SparseTransfer"):
        relight_wavelet(np.zeros((3, 1, 16)), white())
