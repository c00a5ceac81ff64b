"""SH products against quadrature of the pointwise product and against sympy's real Gaunt."""

import math

import numpy as np
import pytest

import prtkit.sh as sh


def test_product_matches_pointwise_quadrature(rng):
    a = rng.normal(size=25)
    b = rng.normal(size=25)
    # Independent reference: a dense Fibonacci quadrature of f*g (not the Gauss-Legendre rule used inside).
    s = sh.fibonacci(200_000)
    fg = sh.reconstruct(a, s.dirs) * sh.reconstruct(b, s.dirs)
    ref = sh.project(fg, s.dirs, s.weights, 5)
    assert np.max(np.abs(sh.product(a, b) - ref)) < 2e-3


def test_product_with_constant_is_scaling(rng):
    a = rng.normal(size=16)
    one = np.zeros(16)
    one[0] = 2 * math.sqrt(math.pi)  # the function 1
    assert np.allclose(sh.product(a, one), a, atol=1e-12)
    assert np.allclose(sh.product_matrix(one), np.eye(16), atol=1e-12)
    b = rng.normal(size=16)
    assert np.allclose(sh.product_matrix(a) @ b, sh.product(a, b), atol=1e-12)


def test_product_channels(rng):
    a = rng.normal(size=(9, 3))
    b = rng.normal(size=(9, 3))
    out = sh.product(a, b)
    for c in range(3):
        assert np.allclose(out[:, c], sh.product(a[:, c], b[:, c]))


def test_gaunt_against_sympy_real_gaunt():
    wigner = pytest.importorskip("sympy.physics.wigner")
    g = sh.gaunt_tensor(4)

    def k(l, m):
        return l * (l + 1) + m

    # sympy's real SH carry the Condon-Shortley phase relative to ours: Y^sympy_lm = (-1)^m Y^ours_lm
    # for m != 0 (sign per function, so the triple integral picks up the product of the signs).
    for l1, m1, l2, m2, l3, m3 in [
        (1, 1, 1, 1, 2, 2),
        (1, -1, 1, 1, 2, -2),
        (2, 0, 2, 0, 2, 0),
        (1, 0, 2, 1, 3, 1),
        (2, -1, 2, 2, 2, 1),
        (3, -3, 2, 2, 1, -1),
        (3, 2, 3, -2, 2, -2),
        (1, 0, 1, 0, 0, 0),
    ]:
        ref = float(wigner.real_gaunt(l1, l2, l3, m1, m2, m3))
        sign = 1
        for m in (m1, m2, m3):
            if m != 0:
                sign *= (-1) ** m
        assert g[k(l1, m1), k(l2, m2), k(l3, m3)] == pytest.approx(sign * ref, abs=1e-12)


def test_product_bad_input():
    with pytest.raises(ValueError, match="a"):
        sh.product(np.ones(5), np.ones(4))
    with pytest.raises(ValueError, match="order"):
        sh.gaunt_tensor(11)
