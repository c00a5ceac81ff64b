"""Haar tripling coefficients and the sparse triple product (Ng, Ramamoorthi & Hanrahan 2004) against brute force.

The references are written here: the basis functions as explicit texel arrays (the inverse transform of each
unit vector), their triple products summed over texels, and the texel sums of products of cubes.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

from prtkit.wavelet import cube_to_wavelet, texel_solid_angles, wavelet_to_cube
from prtkit.wavelet.triple import (
    coarse_parts,
    integrate,
    shared_triple_product,
    triple_product,
    tripling_coefficient,
)


def basis(n: int) -> np.ndarray:
    """(M, M) the texel values of every basis function (row k: basis function k), M = 6 N^2."""
    m = 6 * n * n
    return wavelet_to_cube(np.eye(m), n).reshape(m, m)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_tripling_coefficients_against_brute_force_every_triple(n):
    b = basis(n)
    assert np.allclose(b @ b.T, np.eye(len(b)))  # the basis is orthonormal on the texels
    brute = np.einsum("ip,jp,kp->ijk", b, b, b)
    m = len(b)
    i, j, k = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
    rule = tripling_coefficient(i, j, k, n)
    assert np.abs(rule - brute).max() < 1e-12
    # sparse: per face 1 + 3 x (ancestors summed over the N^2 - 1 wavelets) + 6 x nodes (N = 4: 1 + 153 + 30)
    expected = {1: 1, 2: 1 + 3 * 3 + 6, 4: 1 + 3 * (3 * 1 + 12 * 4) + 6 * 5}[n]
    assert int((np.abs(brute) > 1e-12).sum()) == 6 * expected


def test_scalar_coefficient_matches_the_array_form():
    n = 8
    rng = np.random.default_rng(4)
    idx = rng.integers(0, 6 * n * n // 6, size=(200, 3))  # face 0, so many are non-zero
    idx[:50, 1] = idx[:50, 0]
    b = basis(n)
    for i, j, k in idx:
        assert tripling_coefficient(int(i), int(j), int(k), n) == pytest.approx(
            float((b[i] * b[j] * b[k]).sum()), abs=1e-12
        )


@pytest.mark.parametrize("n", [1, 2, 4, 8, 16])
def test_triple_product_of_random_cubes_is_the_texel_sum(n):
    rng = np.random.default_rng(n)
    cubes = [rng.normal(size=(3, 6, n, n)) for _ in range(3)]
    coeffs = [cube_to_wavelet(c) for c in cubes]
    got = triple_product(*coeffs, n)
    want = (cubes[0] * cubes[1] * cubes[2]).sum(axis=(1, 2, 3))
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [4, 16])
def test_sparse_operands_and_a_shared_light(n):
    """Sparse inputs (most coefficients zero) and a light shared by every row: still the texel sum."""
    rng = np.random.default_rng(10 + n)
    m = 6 * n * n

    def sparse_rows(rows, keep):
        x = rng.normal(size=(rows, m)) * (rng.random((rows, m)) < keep)
        return x

    light = sparse_rows(1, 0.1)
    vis, rho = sparse_rows(7, 0.2), sparse_rows(7, 0.3)
    cubes = [wavelet_to_cube(x, n) for x in (light, vis, rho)]
    want = (cubes[0] * cubes[1] * cubes[2]).sum(axis=(1, 2, 3))
    got = triple_product(sparse.csr_matrix(light), sparse.csr_matrix(vis), sparse.csr_matrix(rho), n)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12)
    light3 = np.concatenate([light, 2.0 * light, sparse_rows(1, 0.5)])
    shared = shared_triple_product(light3, sparse.csr_matrix(vis), sparse.csr_matrix(rho), n)
    for ch in range(3):
        lc = wavelet_to_cube(light3[ch : ch + 1], n)
        assert np.allclose(shared[:, ch], (lc * cubes[1] * cubes[2]).sum(axis=(1, 2, 3)), rtol=1e-12, atol=1e-12)


def test_coarse_parts_are_the_inverse_transform_of_the_coarser_levels():
    """P_f at a wavelet of level h = the texel value of f with every level from h on zeroed."""
    n = 8
    rng = np.random.default_rng(2)
    f = rng.normal(size=6 * n * n)
    p = coarse_parts(f, n).reshape(6, n, n)
    h = 1
    while h < n:
        keep = f.reshape(6, n, n).copy()
        keep[:, :, h:] = 0.0
        keep[:, h:, :] = 0.0
        coarse = wavelet_to_cube(keep.reshape(-1), n)  # constant on each (N/h)^2 block
        k = n // h
        for i in range(h):
            for j in range(h):
                value = coarse[:, i * k, j * k]
                for r, c in ((i, h + j), (h + i, j), (h + i, h + j)):
                    assert np.allclose(p[:, r, c], value)
        h *= 2


def test_integrate_is_the_solid_angle_weighted_texel_sum():
    n = 8
    rng = np.random.default_rng(5)
    light, vis, rho = rng.random((6, n, n)), (rng.random((6, n, n)) > 0.3).astype(float), rng.random((6, n, n))
    omega = texel_solid_angles(n)
    assert integrate(light, vis, rho, omega)[0] == pytest.approx(float((light * vis * rho * omega).sum()), rel=1e-12)


def test_deterministic_bytes_whatever_the_entry_order_and_batch():
    n = 8
    m = 6 * n * n
    rng = np.random.default_rng(6)
    vis = rng.normal(size=(9, m)) * (rng.random((9, m)) < 0.3)
    rho = rng.normal(size=(9, m)) * (rng.random((9, m)) < 0.3)
    light = rng.normal(size=(3, m)) * (rng.random((3, m)) < 0.2)
    whole = shared_triple_product(light, sparse.csr_matrix(vis), sparse.csr_matrix(rho), n)
    # the same rows from shuffled COO triplets, and one row at a time
    r, c = np.nonzero(vis)
    perm = rng.permutation(r.size)
    shuffled = sparse.coo_matrix((vis[r, c][perm], (r[perm], c[perm])), shape=vis.shape)
    again = shared_triple_product(light, shuffled, sparse.csr_matrix(rho), n)
    assert again.tobytes() == whole.tobytes()
    one = np.concatenate([shared_triple_product(light, vis[v : v + 1], rho[v : v + 1], n) for v in range(9)])
    assert one.tobytes() == whole.tobytes()


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="expected shape"):
        triple_product(np.ones((1, 24)), np.ones((1, 23)), np.ones((1, 24)), 2)
    with pytest.raises(ValueError, match="rows"):
        triple_product(np.ones((2, 24)), np.ones((3, 24)), np.ones((3, 24)), 2)
    with pytest.raises(ValueError, match="indices"):
        tripling_coefficient(0, 0, 24, 2)
