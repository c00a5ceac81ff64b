"""prtkit.sh.basis against independent references (scipy, closed forms, quadrature)."""

import math

import numpy as np
import pytest
from scipy.special import sph_harm_y

import prtkit.sh as sh
from conftest import random_dirs


def scipy_real_sh(dirs, order):
    """Real SH in prtkit's convention built from scipy's complex sph_harm_y (docs/conventions.md)."""
    x, y, z = dirs.T
    theta = np.arccos(np.clip(y, -1, 1))
    phi = np.arctan2(x, z)
    out = np.zeros((len(dirs), order * order))
    for l in range(order):
        for m in range(-l, l + 1):
            k = l * (l + 1) + m
            if m == 0:
                out[:, k] = sph_harm_y(l, 0, theta, phi).real
            elif m > 0:
                out[:, k] = math.sqrt(2) * (-1) ** m * sph_harm_y(l, m, theta, phi).real
            else:
                out[:, k] = math.sqrt(2) * (-1) ** m * sph_harm_y(l, -m, theta, phi).imag
    return out


def test_against_scipy(rng):
    d = random_dirs(rng, 200)
    d = np.vstack([d, [[0, 1, 0], [0, -1, 0], [1, 0, 0], [0, 0, 1]]])  # poles and axes too
    ours = sh.eval_basis(d, 16)
    ref = scipy_real_sh(d, 16)
    assert np.max(np.abs(ours - ref)) < 1e-10


def test_first_nine_closed_form(rng):
    d = random_dirs(rng, 50)
    x, y, z = d.T
    pi = math.pi
    ref = np.stack(
        [
            np.full_like(x, 0.5 / math.sqrt(pi)),
            math.sqrt(3 / (4 * pi)) * x,
            math.sqrt(3 / (4 * pi)) * y,
            math.sqrt(3 / (4 * pi)) * z,
            0.5 * math.sqrt(15 / pi) * x * z,
            0.5 * math.sqrt(15 / pi) * x * y,
            0.25 * math.sqrt(5 / pi) * (3 * y * y - 1),
            0.5 * math.sqrt(15 / pi) * y * z,
            0.25 * math.sqrt(15 / pi) * (z * z - x * x),
        ],
        axis=1,
    )
    assert np.allclose(sh.eval_basis(d, 3), ref, atol=1e-14)
    # The documented rounded constants.
    assert np.allclose(sh.eval_basis([0, 1, 0], 3)[[0, 2, 6]], [0.282095, 0.488603, 2 * 0.315392], atol=1e-6)


def test_orthonormal():
    q = sh.gauss_legendre(24)
    y = sh.eval_basis(q.dirs, 20)
    gram = (y * q.weights[:, None]).T @ y
    assert np.max(np.abs(gram - np.eye(400))) < 1e-12


def test_high_order_stable(rng):
    # Order 32 (band 31) stays finite and orthonormal: no factorial overflow.
    q = sh.gauss_legendre(40)
    y = sh.eval_basis(q.dirs, sh.MAX_ORDER)
    assert np.all(np.isfinite(y))
    gram = (y * q.weights[:, None]).T @ y
    assert np.max(np.abs(gram - np.eye(sh.MAX_ORDER**2))) < 1e-10


def test_addition_theorem(rng):
    # sum_m Y_lm(d)^2 = (2l+1)/(4 pi) for every direction: an identity independent of the sign convention.
    d = random_dirs(rng, 100)
    y = sh.eval_basis(d, 12)
    for l in range(12):
        s = np.sum(y[:, l * l : (l + 1) ** 2] ** 2, axis=1)
        assert np.allclose(s, (2 * l + 1) / (4 * math.pi))


def test_project_reconstruct_roundtrip(rng):
    c = rng.normal(size=(25, 3))
    q = sh.gauss_legendre(10)
    vals = sh.reconstruct(c, q.dirs)
    assert vals.shape == (len(q), 3)
    back = sh.project(vals, q.dirs, q.weights, 5)
    assert np.allclose(back, c, atol=1e-12)
    back1 = sh.project(vals[:, 0], q.dirs, q.weights, 5)
    assert np.allclose(back1, c[:, 0], atol=1e-12)


@pytest.mark.parametrize("maker", [lambda: sh.stratified(40000, 3), lambda: sh.fibonacci(40000)])
def test_project_with_sample_sets(maker, rng):
    # Monte Carlo / Fibonacci quadrature converges to the exact coefficients.
    c = rng.normal(size=16)
    s = maker()
    assert np.isclose(s.weights.sum(), 4 * math.pi)
    est = sh.project(sh.reconstruct(c, s.dirs), s.dirs, s.weights, 4)
    assert np.max(np.abs(est - c)) < 0.05


def test_from_weighted_and_index_helpers():
    s = sh.from_weighted([[0, 1, 0]], [4 * math.pi])
    assert sh.project([1.0], s.dirs, s.weights, 1)[0] == pytest.approx(4 * math.pi * 0.5 / math.sqrt(math.pi))
    assert sh.sh_index(2, -1) == 5 and sh.sh_index(3, 3) == 15
    assert list(sh.bands(3)) == [0, 1, 1, 1, 2, 2, 2, 2, 2]
    assert sh.band_of(15) == 3


@pytest.mark.parametrize(
    "dirs,order,match",
    [
        (np.zeros((4, 2)), 3, "dirs"),
        ([[1.0, 1.0, 0.0]], 3, "unit"),
        ([[np.nan, 0, 1]], 3, "NaN"),
        ([[0, 1, 0]], 0, "order"),
        ([[0, 1, 0]], 33, "order"),
        ([[0, 1, 0]], 2.5, "order"),
    ],
)
def test_eval_basis_bad_input(dirs, order, match):
    with pytest.raises(ValueError, match=match):
        sh.eval_basis(dirs, order)


def test_project_reconstruct_bad_input():
    d = np.array([[0, 1.0, 0], [1.0, 0, 0]])
    with pytest.raises(ValueError, match="values"):
        sh.project(np.ones(3), d, np.ones(2), 2)
    with pytest.raises(ValueError, match="weights"):
        sh.project(np.ones(2), d, np.ones(3), 2)
    with pytest.raises(ValueError, match="values"):
        sh.project([1.0, np.inf], d, np.ones(2), 2)
    with pytest.raises(ValueError, match="coeffs"):
        sh.reconstruct(np.ones(5), d)
    with pytest.raises(ValueError, match="coeffs"):
        sh.reconstruct([np.nan] * 4, d)
    with pytest.raises(ValueError, match="weights"):
        sh.from_weighted(d, [-1.0, 1.0])
    with pytest.raises(ValueError, match="n"):
        sh.fibonacci(0)
