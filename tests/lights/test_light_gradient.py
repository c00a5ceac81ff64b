"""SH gradients of local lights (Annen et al. 2004) against central differences and brute-force projection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prtkit.lights.gradient import basis_and_gradient, extrapolate, point_light, sphere_light_local
from prtkit.sh import eval_basis, gauss_legendre, project

ORDER = 4


def _central(fn, p, h=1e-5):
    cols = []
    for c in range(3):
        e = np.zeros(3)
        e[c] = h
        cols.append((fn(p + e) - fn(p - e)) / (2 * h))
    return np.stack(cols, axis=0)


def test_basis_matches_eval_basis_and_its_gradient_is_tangential():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    y, g = basis_and_gradient(d, 6)
    np.testing.assert_allclose(y, eval_basis(d, 6), atol=1e-12)
    assert np.abs(np.einsum("nc,nck->nk", d, g)).max() < 1e-12
    # Tangential gradient against a central difference along the sphere (normalised offset directions).
    for i in range(5):
        for c in range(3):
            e = np.zeros(3)
            e[c] = 1e-6
            plus, minus = d[i] + e, d[i] - e
            fd = (eval_basis(plus / np.linalg.norm(plus), 6) - eval_basis(minus / np.linalg.norm(minus), 6)) / 2e-6
            # The normalised perturbation is the tangential part of e: fd = grad . (I - d d^T) e.
            t = (np.eye(3) - np.outer(d[i], d[i]))[:, c]
            np.testing.assert_allclose(fd, t @ g[i], atol=1e-6)


@pytest.mark.parametrize("spot", [None, ((0.0, -1.0, 0.2), 0.3, 0.9)])
def test_point_light_gradient_against_central_differences(spot):
    q = np.array([0.3, 2.0, -0.4])
    pts = np.array([[0.1, 0.2, 0.3], [-0.5, 0.0, 0.2], [0.4, -0.3, -0.1]])
    f, df = point_light(q, (1.0, 2.0, 0.5), pts, ORDER, spot=spot)
    for i, p in enumerate(pts):
        fd = _central(lambda x: point_light(q, (1.0, 2.0, 0.5), x[None], ORDER, spot=spot)[0][0], p)
        err = np.linalg.norm(df[i] - fd) / np.linalg.norm(fd)
        assert err < 0.01, err
    # The value itself: a delta of irradiance I / d^2 projects to I Y(w) / d^2.
    w = q - pts[0]
    d = np.linalg.norm(w)
    if spot is None:
        np.testing.assert_allclose(f[0, :, 0], eval_basis(w / d, ORDER) / d**2, atol=1e-12)


def test_sphere_light_value_and_gradient():
    q, radius = np.array([0.0, 1.5, 0.5]), 0.6
    pts = np.array([[0.1, 0.2, 0.3], [-0.4, -0.2, 0.1]])
    f, df = sphere_light_local(q, radius, 2.0, pts, ORDER)
    # Brute-force projection of the cap seen from the first point.
    quad = gauss_legendre(200)
    v = q - pts[0]
    d = np.linalg.norm(v)
    inside = quad.dirs @ (v / d) > math.sqrt(1 - (radius / d) ** 2)
    ref = project(2.0 * inside, quad.dirs, quad.weights, ORDER)
    assert np.linalg.norm(f[0, :, 0] - ref) / np.linalg.norm(ref) < 5e-3
    for i, p in enumerate(pts):
        fd = _central(lambda x: sphere_light_local(q, radius, 2.0, x[None], ORDER)[0][0], p)
        assert np.linalg.norm(df[i] - fd) / np.linalg.norm(fd) < 0.01


@pytest.mark.parametrize("kind", ["point", "sphere"])
def test_extrapolation_error_is_second_order_with_gradient(kind):
    q = np.array([0.0, 3.0, 0.0])
    c = np.zeros(3)
    u = np.array([1.0, 0.4, -0.6])
    u /= np.linalg.norm(u)

    def light(pts):
        if kind == "point":
            return point_light(q, 1.0, pts, ORDER)
        return sphere_light_local(q, 0.5, 1.0, pts, ORDER)

    l0, g0 = light(c[None])
    steps = np.array([0.02, 0.04, 0.08, 0.16])
    pts = c[None] + steps[:, None] * u[None]
    exact = light(pts)[0]
    with_grad = np.linalg.norm((extrapolate(l0[0], g0[0], c, pts) - exact).reshape(4, -1), axis=1)
    without = np.linalg.norm((l0 - exact).reshape(4, -1), axis=1)
    slope_g = np.polyfit(np.log(steps), np.log(with_grad), 1)[0]
    slope_0 = np.polyfit(np.log(steps), np.log(without), 1)[0]
    print(f"{kind}: log-log slope with gradient {slope_g:.3f}, without {slope_0:.3f}")
    assert 1.8 < slope_g < 2.2
    assert 0.85 < slope_0 < 1.15


def test_bad_input():
    with pytest.raises(ValueError, match="inside the sphere light"):
        sphere_light_local(np.zeros(3), 1.0, 1.0, np.array([[0.1, 0.0, 0.0]]), 3)
    with pytest.raises(ValueError, match="intensity"):
        point_light(np.zeros(3), -1.0, np.ones((1, 3)), 3)
