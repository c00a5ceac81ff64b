"""prtkit.wavelet and prtkit.lights.wavelet: the cube grid, the Haar transform, top-K, quantisation, the light."""

import math

import numpy as np
import pytest

from prtkit import wavelet
from prtkit.lights import envmap
from prtkit.lights.envmap import Environment, load_environment
from prtkit.lights.wavelet import SparseLight, cube_light, environment_cube, project_wavelet
from prtkit.resources import hdri_dir
from prtkit.sh import euler_yxz
from prtkit.transfer.wavelet import unshadowed_cubes

# ------------------------------------------------------------------ cube grid


@pytest.mark.parametrize("n", [1, 4, 16])
def test_solid_angles_sum_to_4pi(n):
    assert wavelet.texel_solid_angles(n).sum() == pytest.approx(4 * math.pi, rel=1e-13)


def test_solid_angles_match_brute_force_subdivision():
    # Midpoint rule of dx dy / (1 + x^2 + y^2)^(3/2) on a 64 x 64 sub-grid of every texel.
    n, k = 4, 64
    m = n * k
    c = (np.arange(m) + 0.5) / m * 2 - 1
    x, y = np.meshgrid(c, c, indexing="xy")
    dens = (2.0 / m) ** 2 / (1 + x * x + y * y) ** 1.5
    brute = dens.reshape(n, k, n, k).sum(axis=(1, 3))
    np.testing.assert_allclose(wavelet.face_solid_angles(n), brute, rtol=1e-4)


def test_grid_follows_the_gl_cube_map_rule_in_prtkits_frame():
    # Independent of the code: the OpenGL cube-map selection (major axis of the GL vector, GL x = -glTF x,
    # as three.js's flipEnvMap) puts each glTF axis at the centre of its face, and every texel centre maps
    # back to its own texel.  lights.envmap uses this same grid (one implementation).
    axes = {0: (-1, 0, 0), 1: (1, 0, 0), 2: (0, 1, 0), 3: (0, -1, 0), 4: (0, 0, 1), 5: (0, 0, -1)}
    for face, axis in axes.items():
        f, s, t = wavelet.direction_to_face(np.array([axis], float))
        assert f[0] == face and s[0] == pytest.approx(0.5) and t[0] == pytest.approx(0.5)
    for n in (2, 8):
        d = wavelet.cube_directions(n)
        np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-15)
        f, r, c = wavelet.direction_to_texel(d, n)
        grid = np.indices((6, n, n))
        np.testing.assert_array_equal(np.stack([f, r, c]), grid)
    assert envmap.direction_to_cube is not None  # the environment maps read cubes through this grid


def test_supersample_lands_in_its_texel():
    n = 4
    d, w = wavelet.supersample(n, 3)
    f, r, c = wavelet.direction_to_texel(d, n)
    np.testing.assert_array_equal(wavelet.texel_index(f, r, c, n), np.arange(6 * n * n).reshape(6, n, n, 1) + 0 * f)
    np.testing.assert_allclose(w.sum(-1), wavelet.texel_solid_angles(n), rtol=1e-12)


# ------------------------------------------------------------------ Haar


def haar_matrix(n):
    """The non-standard 2D Haar basis of an n x n face, built from its definition: rows are basis images."""
    rows = np.zeros((n * n, n, n))
    rows[0] = 1.0 / n  # coefficient [0, 0]: the scaling function
    h = 1
    while h < n:
        s = n // h  # support side of the details stored in the h x h quadrants
        for i in range(h):
            for j in range(h):
                blk = np.zeros((n, n))
                sl = (slice(i * s, (i + 1) * s), slice(j * s, (j + 1) * s))
                sign_lr = np.where(np.arange(s) < s // 2, 1.0, -1.0)
                lh, hl = np.tile(sign_lr, (s, 1)), np.tile(sign_lr[:, None], (1, s))
                for (qi, qj), pat in (((i, h + j), lh), ((h + i, j), hl), ((h + i, h + j), lh * hl)):
                    blk[:] = 0
                    blk[sl] = pat / s
                    rows[qi * n + qj] = blk
        h *= 2
    return rows.reshape(n * n, n * n)


@pytest.mark.parametrize("n", [2, 4, 8])
def test_haar_matches_explicit_orthogonal_matrix(n):
    W = haar_matrix(n)
    np.testing.assert_allclose(W @ W.T, np.eye(n * n), atol=1e-13)
    x = np.random.default_rng(n).normal(size=(3, 6, n, n))
    got = wavelet.forward_haar(x).reshape(3, 6, n * n)
    np.testing.assert_allclose(got, x.reshape(3, 6, n * n) @ W.T, atol=1e-12)


@pytest.mark.parametrize("n", [1, 8, 16])
def test_haar_round_trip(n):
    x = np.random.default_rng(0).normal(size=(2, 3, 6, n, n)) * 10
    c = wavelet.forward_haar(x)
    assert np.abs(wavelet.inverse_haar(c) - x).max() < 1e-12
    assert np.sum(c * c) == pytest.approx(np.sum(x * x), rel=1e-13)  # Parseval
    flat = wavelet.cube_to_wavelet(x)
    assert flat.shape == (2, 3, 6 * n * n)
    assert np.abs(wavelet.wavelet_to_cube(flat, n) - x).max() < 1e-12


def test_scaling_coefficient_and_supports():
    x = np.random.default_rng(2).random((6, 8, 8))
    np.testing.assert_allclose(wavelet.forward_haar(x)[:, 0, 0], x.sum(axis=(1, 2)) / 8)
    s = wavelet.support_solid_angles(8)
    assert s[0, 0, 0] == pytest.approx(4 * math.pi / 6)
    assert s[0, 7, 7] == pytest.approx(wavelet.face_solid_angles(8)[6:, 6:].sum())
    assert wavelet.support_sizes(8)[7, 7] == 2 and wavelet.support_sizes(8)[0, 1] == 8


def test_untruncated_product_equals_pixel_product():
    n = 8
    rng = np.random.default_rng(3)
    t = rng.random((5, 6, n, n)) * wavelet.texel_solid_angles(n)  # transfer texels carry the solid angle
    light = rng.random((6, n, n))  # mean radiance per texel
    pixel = (t * light).sum(axis=(1, 2, 3))
    wav = wavelet.cube_to_wavelet(t) @ wavelet.cube_to_wavelet(light)
    np.testing.assert_allclose(wav, pixel, rtol=1e-12)


# ------------------------------------------------------------------ top K, quantisation


def test_top_k_picks_the_largest():
    c = np.zeros((3, 6 * 4 * 4))
    c[:, [5, 17, 40]] = [[3.0, -5.0, 1.0]] * 3
    idx, val = wavelet.top_k(c, 2, "none")
    np.testing.assert_array_equal(idx, [5, 17])
    np.testing.assert_array_equal(val[:, 0], [3.0, -5.0])
    full = wavelet.truncate(c, 96, "area")
    np.testing.assert_array_equal(full, c)


def venice_setup(n=16):
    env = load_environment(hdri_dir() / "venice_sunset_512.exr")
    light = project_wavelet(env, n)
    nr = np.random.default_rng(0).normal(size=(300, 3))
    nr /= np.linalg.norm(nr, axis=1, keepdims=True)
    t = wavelet.cube_to_wavelet(unshadowed_cubes(nr, n).reshape(-1, 6, n, n) / math.pi)
    return light, t


def test_top_k_error_falls_and_area_beats_none():
    light, t = venice_setup()
    ref = t @ light.coeffs.T

    tw = np.abs(t).mean(axis=0)

    def err(k, w):
        approx = wavelet.truncate(light.coeffs, k, w, tw if w == "transport" else None)
        return np.linalg.norm(t @ approx.T - ref) / np.linalg.norm(ref)

    for w in ("none", "area"):
        e = [err(k, w) for k in (10, 30, 100, 300, 1536)]
        assert all(a > b for a, b in zip(e, e[1:])), (w, e)
        assert e[-1] < 1e-12
    for k in (10, 30, 100):
        assert err(k, "area") < err(k, "none")
    assert err(100, "transport") < err(100, "none")
    idx, _ = wavelet.top_k(light.coeffs, 50, "transport", tw)
    assert idx.shape == (50,)


@pytest.mark.parametrize("bits", [6, 7, 8, 16])
def test_quantisation_error_within_half_a_step(bits):
    x = np.random.default_rng(bits).normal(size=(20, 96)) * np.logspace(-3, 2, 20)[:, None]
    q, step = wavelet.quantize(x, bits)
    assert q.dtype == wavelet.value_dtype(bits)
    assert np.all(np.abs(x - q * step[:, None]) <= step[:, None] / 2 * (1 + 1e-12))
    assert np.abs(q).max() == 2 ** (bits - 1) - 1
    s = wavelet.sparse_from_dense(x.reshape(20, 1, 96), bits)
    assert s.nnz == np.count_nonzero(q)
    np.testing.assert_allclose(s.to_dense()[:, 0], q * step[:, None].astype(np.float32), rtol=1e-6)


def test_sparse_dot_matches_dense():
    rng = np.random.default_rng(4)
    for c in (1, 3):
        dense = rng.normal(size=(7, c, 96)) * (rng.random((7, c, 96)) < 0.3)
        s = wavelet.sparse_from_dense(dense, 32)
        assert s.nnz == np.count_nonzero(dense)
        idx = np.array([0, 3, 50, 95])
        lv = rng.normal(size=(4, 3))
        want = (
            np.einsum("vci,ik->vk", dense[:, :, idx], lv) if c == 1 else np.einsum("vki,ik->vk", dense[:, :, idx], lv)
        )
        np.testing.assert_allclose(s.dot(idx, lv), want, rtol=1e-5, atol=1e-6)


# ------------------------------------------------------------------ lights


def test_all_terms_reproduce_the_cube():
    n = 8
    px = np.random.default_rng(5).random((6, n, n, 3))
    light = project_wavelet(Environment.from_array(px), n)
    allt = light.all_terms()
    cube = np.moveaxis(wavelet.wavelet_to_cube(allt.dense(), n), 0, -1)
    np.testing.assert_allclose(cube, px, atol=1e-12)
    np.testing.assert_allclose(light.cube(), px, atol=1e-12)


def test_resampling_is_area_weighted():
    n = 4
    big = np.random.default_rng(6).random((6, 4 * n, 4 * n, 3))
    got = environment_cube(Environment.from_array(big), n)
    w = wavelet.face_solid_angles(4 * n)[None, :, :, None]
    want = (big * w).reshape(6, n, 4, n, 4, 3).sum(axis=(2, 4)) / w.reshape(1, n, 4, n, 4, 1).sum(axis=(2, 4))
    np.testing.assert_allclose(got, want, rtol=1e-12)
    const = Environment.from_array(np.full((32, 64, 3), 2.5))
    np.testing.assert_allclose(environment_cube(const, n), 2.5, rtol=1e-12)


def test_rotation_resamples_before_the_transform():
    # L(d) = 1 + d_x on an equirect map; rotated by R it is 1 + (R^T d)_x at every texel.
    d = envmap.equirect_directions(128)
    env = Environment.from_array(np.repeat(1 + d[..., :1], 3, axis=-1))
    r = euler_yxz(90.0, 20.0, 0.0)
    got = environment_cube(env, 8, rotate=(90.0, 20.0, 0.0))
    want = 1 + (wavelet.cube_directions(8) @ r)[..., 0]
    np.testing.assert_allclose(got[..., 0], want, atol=1e-2)


# ------------------------------------------------------------------ bad input


def test_bad_input_is_a_clear_value_error():
    with pytest.raises(ValueError, match="power of two"):
        wavelet.check_cube_size(12)
    with pytest.raises(ValueError, match="power of two"):
        wavelet.forward_haar(np.zeros((6, 12, 12)))
    with pytest.raises(ValueError, match="square"):
        wavelet.forward_haar(np.zeros((6, 8, 4)))
    c = np.zeros((3, 96))
    for k in (0, -1, 97):
        with pytest.raises(ValueError, match=r"terms: must be between 1 and 6 N\^2 = 96"):
            wavelet.top_k(c, k)
    with pytest.raises(ValueError, match="terms"):
        wavelet.top_k(c, 2.5)
    with pytest.raises(ValueError, match="not 6 N"):
        wavelet.top_k(np.zeros((3, 100)), 1)
    with pytest.raises(ValueError, match="weighting"):
        wavelet.top_k(c, 1, "cosine")
    with pytest.raises(ValueError, match="transport weights"):
        wavelet.top_k(c, 1, "transport")
    with pytest.raises(ValueError, match="bits"):
        wavelet.quantize(np.zeros((2, 3)), 5)
    with pytest.raises(ValueError, match="expected shape"):
        wavelet.wavelet_to_cube(np.zeros(95), 4)
    with pytest.raises(ValueError, match="cube"):
        cube_light(np.zeros((6, 4, 4)))
    with pytest.raises(ValueError, match="cube size 8"):
        cube_light(np.zeros((6, 4, 4, 3)), 8)
    s = wavelet.sparse_from_dense(np.ones((2, 1, 96)), 8)
    with pytest.raises(ValueError, match="values"):
        s.dot(np.array([1, 2]), np.ones((3, 3)))
    with pytest.raises(ValueError, match="indices"):
        s.dot(np.array([96]), np.ones((1, 3)))
    with pytest.raises(ValueError, match="light terms"):
        SparseLight(4, np.array([0, 1]), np.ones((2, 2)))
