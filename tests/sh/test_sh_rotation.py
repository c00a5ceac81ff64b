"""SH rotation: against projection of the rotated function, group properties, fast paths."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import prtkit.sh as sh
from conftest import random_dirs

ORDER = 10
Q = sh.gauss_legendre(ORDER + 1)


def rotated_projection(c, R):
    """Coefficients of g(w) = f(R^T w) by exact quadrature (independent of the recurrence)."""
    g = sh.reconstruct(c, Q.dirs @ R)  # row i: (R^T w_i)
    return sh.project(g, Q.dirs, Q.weights, math.isqrt(len(c)))


@pytest.mark.parametrize("seed", range(4))
def test_rotation_matches_rotated_function(seed):
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    c = rng.normal(size=ORDER**2)
    M = sh.rotation_matrix(R, ORDER)
    assert np.max(np.abs(M @ c - rotated_projection(c, R))) < 1e-11
    assert np.allclose(sh.rotate(c, R), M @ c, atol=1e-12)


def test_rotated_light_feature_moves_with_R():
    # A narrow lobe at +Z, rotated by +90 deg yaw, peaks at +X (docs/conventions.md).
    lobe = sh.rotate_zonal(np.exp(-0.1 * np.arange(8) ** 2), [0, 0, 1])
    R = sh.euler_yxz(90, 0, 0)
    rot = sh.rotate(lobe, R)
    axes = np.array([[1, 0, 0], [0, 0, 1], [-1, 0, 0], [0, 1, 0.0]])
    vals = sh.reconstruct(rot, axes)
    assert np.argmax(vals) == 0


def test_composition_inverse_energy(rng):
    R1 = Rotation.random(random_state=10).as_matrix()
    R2 = Rotation.random(random_state=11).as_matrix()
    M1, M2 = sh.rotation_matrix(R1, ORDER), sh.rotation_matrix(R2, ORDER)
    assert np.allclose(sh.rotation_matrix(R1 @ R2, ORDER), M1 @ M2, atol=1e-11)
    assert np.allclose(sh.rotation_matrix(R1.T, ORDER), M1.T, atol=1e-11)
    assert np.allclose(M1 @ M1.T, np.eye(ORDER**2), atol=1e-11)
    c = rng.normal(size=ORDER**2)
    rc = M1 @ c
    for l in range(ORDER):
        s = slice(l * l, (l + 1) ** 2)
        assert np.isclose(np.sum(rc[s] ** 2), np.sum(c[s] ** 2))


def test_batched_rotation_matrices():
    Rs = Rotation.random(5, random_state=2).as_matrix()
    Ms = sh.rotation_matrix(Rs, 6)
    assert Ms.shape == (5, 36, 36)
    for R, M in zip(Rs, Ms):
        assert np.allclose(M, sh.rotation_matrix(R, 6), atol=1e-13)


def test_up_axis_fast_path(rng):
    c = rng.normal(size=(ORDER**2, 3))
    for angle in (0.3, -2.0, math.pi):
        R = sh.axis_angle([0, 1, 0], angle)
        assert np.allclose(sh.rotate_about_up(c, angle), sh.rotate(c, R), atol=1e-12)


def test_rotate_zonal(rng):
    z = rng.normal(size=6)
    axis = random_dirs(rng, 1)[0]
    # Direct definition: the zonal function f(w) = sum_l z_l Y_l0(R^T w) with R taking +Y to axis.
    zonal_coeffs = np.zeros(36)
    zonal_coeffs[[l * (l + 1) for l in range(6)]] = z
    v = np.cross([0, 1, 0], axis)
    R = sh.axis_angle(v, math.acos(axis[1]))
    assert np.allclose(R @ [0, 1, 0], axis)
    assert np.allclose(sh.rotate_zonal(z, axis), rotated_projection(zonal_coeffs, R), atol=1e-11)
    assert sh.rotate_zonal(z, random_dirs(rng, 7)).shape == (7, 36)


def test_rotation_bad_input():
    with pytest.raises(ValueError, match="R"):
        sh.rotation_matrix(np.eye(2), 3)
    with pytest.raises(ValueError, match="orthonormal"):
        sh.rotation_matrix(2 * np.eye(3), 3)
    with pytest.raises(ValueError, match="reflection"):
        sh.rotation_matrix(np.diag([1.0, 1.0, -1.0]), 3)
    with pytest.raises(ValueError, match="order"):
        sh.rotation_matrix(np.eye(3), 0)
    with pytest.raises(ValueError, match="coeffs"):
        sh.rotate(np.ones(7), np.eye(3))
    with pytest.raises(ValueError, match="angle"):
        sh.rotate_about_up(np.ones(4), np.nan)
    with pytest.raises(ValueError, match="zonal"):
        sh.rotate_zonal(np.ones((2, 2)), [0, 1, 0])
