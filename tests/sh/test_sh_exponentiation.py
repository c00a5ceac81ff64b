"""SH exponentiation (Ren et al. 2006) against closed forms and brute-force visibility on quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import eval_legendre

from prtkit.sh import eval_basis, gauss_legendre, project, reconstruct
from prtkit.sh import exponentiation as ex
from prtkit.sh import sphere_blockers as sv

ORDER = 4
N2 = ORDER * ORDER
ZONAL = [l * (l + 1) for l in range(ORDER)]


def _embed(z: np.ndarray) -> np.ndarray:
    out = np.zeros(z.shape[:-1] + (N2,))
    out[..., ZONAL] = z
    return out


def _closed_form_cap_visibility(alpha: float, order: int) -> np.ndarray:
    # integral_c^1 P_l = (P_{l-1}(c) - P_{l+1}(c)) / (2l+1); visibility = 1 - cap.
    c = math.cos(alpha)
    z = np.empty(order)
    z[0] = math.sqrt(4 * math.pi) - 2 * math.pi * math.sqrt(1 / (4 * math.pi)) * (1 - c)
    for l in range(1, order):
        area = (eval_legendre(l - 1, c) - eval_legendre(l + 1, c)) / (2 * l + 1)
        z[l] = -2 * math.pi * math.sqrt((2 * l + 1) / (4 * math.pi)) * area
    return z


def _brute_visibility(point, centers, radii, order, n_theta=96):
    """Project the exact union-of-spheres visibility at ``point`` by ray-sphere tests on a product rule."""
    q = gauss_legendre(n_theta)
    v = np.asarray(centers) - np.asarray(point)[None]
    # A ray d from the point hits sphere k iff the closest approach is inside it and in front.
    t = q.dirs @ v.T
    miss_dist2 = np.sum(v * v, axis=1)[None] - t * t
    hit = (t > 0) & (miss_dist2 < np.asarray(radii)[None] ** 2)
    visible = (~hit.any(axis=1)).astype(float)
    return project(visible, q.dirs, q.weights, order)


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.mark.parametrize("alpha", [0.05, 0.4, 0.9, 1.3, math.pi / 2])
def test_cap_visibility_matches_closed_form(alpha):
    np.testing.assert_allclose(ex.cap_visibility_zonal(alpha, 6), _closed_form_cap_visibility(alpha, 6), atol=1e-12)


def test_ol_log_table_round_trips_exactly():
    table = ex.log_visibility_table(ORDER)
    g = _embed(ex.cap_visibility_zonal(table.alphas, ORDER))
    back = ex.exp_sh(_embed(table.zonal), "ol")
    assert np.abs(back - g).max() < 1e-10
    # The hybrid table is an approximate inverse: exact for small caps, ~5 % for the largest.
    table = ex.log_visibility_table(ORDER, "hybrid")
    hyb = np.linalg.norm(ex.exp_sh(_embed(table.zonal), "hybrid") - g, axis=1) / np.linalg.norm(g, axis=1)
    print(f"hybrid round trip: max {hyb.max():.4f}, alpha < 0.6 rad: {hyb[table.alphas < 0.6].max():.2e}")
    assert hyb.max() < 0.07
    assert hyb[table.alphas < 0.6].max() < 1e-6


def test_one_sphere_table_against_exact_cap_visibility():
    rng = np.random.default_rng(3)
    for _ in range(5):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        dist, r = rng.uniform(1.2, 4.0), rng.uniform(0.2, 1.0)
        vis = sv.sphere_visibility(np.zeros((1, 3)), (dist * d)[None], np.array([r]), ORDER, "ol")[0]
        alpha = math.asin(r / dist)
        l = np.repeat(np.arange(ORDER), 2 * np.arange(ORDER) + 1)
        exact = np.sqrt(4 * math.pi / (2 * l + 1)) * _closed_form_cap_visibility(alpha, ORDER)[l] * eval_basis(d, ORDER)
        assert _rel(vis, exact) < 2e-4
        assert _rel(exact, _brute_visibility(np.zeros(3), (dist * d)[None], [r], ORDER)) < 5e-3


def test_exp_isolates_the_dc_term():
    f = np.zeros(N2)
    f[0] = -1.7 * math.sqrt(4 * math.pi)  # the constant -1.7
    for method in ex.METHODS:
        g = ex.exp_sh(f, method)
        assert g[0] == pytest.approx(math.exp(-1.7) * math.sqrt(4 * math.pi), rel=1e-12)
        assert np.abs(g[1:]).max() < 1e-12


def test_exp_against_quadrature_of_exp():
    # exp*(f) approximates the projection of exp(f(w)); the hybrid is closer for large f.
    rng = np.random.default_rng(0)
    q = gauss_legendre(32)
    errs = {m: [] for m in ex.METHODS}
    for scale in (0.3, 1.0, 3.0):
        f = rng.normal(size=N2) * scale / math.sqrt(N2)
        ref = project(np.exp(reconstruct(f, q.dirs)), q.dirs, q.weights, ORDER)
        for m in ex.METHODS:
            errs[m].append(_rel(ex.exp_sh(f, m), ref))
    assert errs["ol"][0] < 0.02 and errs["hybrid"][0] < 0.02
    assert errs["hybrid"][2] < errs["ol"][2]
    assert errs["hybrid"][2] < 0.15


BOUNDS = {1: 0.003, 4: 0.05, 16: 0.25, 32: 0.35}


@pytest.mark.parametrize("k", [1, 4, 16, 32])
def test_k_blockers_against_product_chain_and_brute_force(k):
    rng = np.random.default_rng(100 + k)
    errors = {"ol": [], "hybrid": [], "chain": [], "ol_vs_chain": []}
    for _ in range(4):
        d = rng.normal(size=(k, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        centers = d * rng.uniform(1.2, 3.0, (k, 1))
        radii = rng.uniform(0.3, 1.0, k)
        ref = _brute_visibility(np.zeros(3), centers, radii, ORDER)
        chain = sv.sphere_visibility_product(np.zeros((1, 3)), centers, radii, ORDER)[0]
        errors["chain"].append(_rel(chain, ref))
        for m in ex.METHODS:
            errors[m].append(_rel(sv.sphere_visibility(np.zeros((1, 3)), centers, radii, ORDER, m)[0], ref))
        errors["ol_vs_chain"].append(_rel(sv.sphere_visibility(np.zeros((1, 3)), centers, radii, ORDER)[0], chain))
    mean = {key: float(np.mean(v)) for key, v in errors.items()}
    print(f"k={k} relative L2 error vs brute force: {mean}")
    assert mean["chain"] < BOUNDS[k]
    assert mean["ol"] < BOUNDS[k]
    assert mean["hybrid"] < BOUNDS[k]


def test_many_receivers_vectorised_equals_one_by_one():
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(6, 3)) * 0.3
    centers = rng.normal(size=(5, 3)) * 2.0
    radii = rng.uniform(0.2, 0.6, 5)
    many = sv.sphere_visibility(pts, centers, radii, ORDER, "hybrid")
    for i in range(6):
        one = sv.sphere_visibility(pts[i : i + 1], centers, radii, ORDER, "hybrid")[0]
        np.testing.assert_allclose(many[i], one, atol=1e-12)


def test_bad_arguments():
    with pytest.raises(ValueError, match="method"):
        ex.exp_sh(np.zeros(4), "taylor")
    with pytest.raises(ValueError, match="radii"):
        sv.sphere_log_visibility(np.zeros((1, 3)), np.ones((1, 3)), np.array([-1.0]), 3)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_fast_basis_equals_eval_basis(order):
    rng = np.random.default_rng(order)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    np.testing.assert_allclose(sv._fast_basis(d, order), eval_basis(d, order), atol=1e-12)


def test_huge_logs_stay_finite():
    # Hundreds of blockers: a(s) ~ e^h would overflow if computed directly; the result is ~0, not NaN.
    rng = np.random.default_rng(9)
    f = rng.normal(size=(3, N2)) * 400.0
    f[:, 0] = -3000.0
    for m in ex.METHODS:
        g = ex.exp_sh(f, m)
        assert np.all(np.isfinite(g))
    a, b = ex.ol_coefficients(np.array([0.0, 1.0, 5.0]))
    np.testing.assert_allclose(a[0], 1.0) and np.testing.assert_allclose(b[0], 1.0)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_fused_log_visibility_equals_the_numpy_path(monkeypatch, order):
    """Above FUSED_MIN_PAIRS the summed log-visibility runs in the numba kernel; it must give the numpy
    path's numbers (the same table interpolation and SH polynomials), receivers inside spheres included."""
    from prtkit.sh import exponentiation as ex
    from prtkit.sh import exponentiation_kernel as kern
    from prtkit.sh import sphere_blockers as sv

    rng = np.random.default_rng(order)
    n = ex.FUSED_MIN_PAIRS // 8 + 7
    p = rng.normal(size=(n, 3))
    c = rng.normal(size=(8, 3)) * 2.0
    r = rng.uniform(0.1, 1.0, 8)
    fused = sv.sphere_log_visibility(p, c, r, order)
    assert kern._KERNEL is not None, "the fused kernel did not run"
    monkeypatch.setenv("PRTKIT_NUMBA", "0")
    reference = sv.sphere_log_visibility(p, c, r, order)
    np.testing.assert_allclose(fused, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
