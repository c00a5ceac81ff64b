"""prtkit.fitting against independent references (numpy.polyfit / lstsq, numpy.polynomial,
scipy.special, scipy.integrate.quad, sympy), never against its own earlier output."""

import math
import warnings

import numpy as np
import pytest
import scipy.integrate
import scipy.special
from numpy.polynomial import chebyshev as C
from numpy.polynomial import legendre as L

from prtkit import fitting as F
from prtkit.fitting import IllConditionedWarning, NotOrthogonalWarning

METHODS = ("normal", "qr", "svd")


def noisy_curve(rng, x):
    return 0.4 + 0.8 * np.sin(1.7 * x) + 0.3 * x**2 + 0.05 * rng.normal(size=x.shape)


# ----------------------------------------------------------------------------- least squares


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("degree", [0, 1, 2, 5])
def test_polynomial_fit_matches_polyfit_and_lstsq(rng, method, degree):
    x = np.linspace(-1, 1, 60)
    g = noisy_curve(rng, x)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = F.fit(x, g, F.polynomial_basis(degree), method=method)
    ref = np.polyfit(x, g, degree)[::-1]
    np.testing.assert_allclose(res.coeffs, ref, rtol=1e-9, atol=1e-12)
    V = np.vander(x, degree + 1, increasing=True)
    np.testing.assert_allclose(res.coeffs, np.linalg.lstsq(V, g, rcond=None)[0], rtol=1e-9, atol=1e-12)
    r = g - V @ ref
    assert res.residual_rms == pytest.approx(np.sqrt(np.mean(r**2)), rel=1e-9)
    assert res.cond == pytest.approx(np.linalg.cond(V) ** 2, rel=1e-6)
    assert res.rank == degree + 1 and res.method == method


def test_descending_basis_is_the_seeds_order(rng):
    x = np.linspace(-1, 1, 30)
    g = noisy_curve(rng, x)
    res = F.fit(x, g, F.polynomial_basis(3, descending=True))
    np.testing.assert_allclose(res.coeffs, np.polyfit(x, g, 3), rtol=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_weighted_fit_matches_polyfit_weights(rng, method):
    x = np.linspace(-1, 1, 40)
    g = noisy_curve(rng, x)
    w = rng.uniform(0.1, 3.0, size=x.shape)
    res = F.fit(x, g, F.polynomial_basis(3), method=method, weights=w)
    # polyfit's weights multiply the unsquared residual, so they are sqrt(w).
    np.testing.assert_allclose(res.coeffs, np.polyfit(x, g, 3, w=np.sqrt(w))[::-1], rtol=1e-9)
    r = g - np.polyval(np.polyfit(x, g, 3, w=np.sqrt(w)), x)
    assert res.residual_rms == pytest.approx(np.sqrt(np.sum(w * r**2) / np.sum(w)), rel=1e-8)


@pytest.mark.parametrize("method", METHODS)
def test_multichannel_equals_per_channel_polyfit(rng, method):
    x = np.linspace(0, 2, 50)
    g = np.stack([noisy_curve(rng, x), np.cos(x), x**3], axis=1)
    res = F.fit(x, g, F.polynomial_basis(4), method=method)
    assert res.coeffs.shape == (5, 3) and res.residual_rms.shape == (3,)
    for ch in range(3):
        np.testing.assert_allclose(res.coeffs[:, ch], np.polyfit(x, g[:, ch], 4)[::-1], rtol=1e-8, atol=1e-10)


def test_design_matrix_and_callables_agree(rng):
    x = rng.uniform(-1, 1, 25)
    g = noisy_curve(rng, x)
    basis = [lambda t: 1, np.sin, np.cos, lambda t: np.exp(-t * t)]
    Fm = np.stack([np.ones_like(x), np.sin(x), np.cos(x), np.exp(-x * x)], axis=1)
    np.testing.assert_array_equal(F.design_matrix(basis, x), Fm)
    a = F.fit(x, g, basis).coeffs
    b = F.fit(None, g, Fm, method="svd").coeffs
    np.testing.assert_allclose(a, b, rtol=1e-9)
    np.testing.assert_allclose(F.evaluate(basis, a, x), Fm @ a, rtol=1e-12)


def test_normal_equations_are_the_seeds_sums(rng):
    x = rng.uniform(-2, 2, 15)
    g = rng.normal(size=15)
    funcs = [np.ones_like, np.sin, lambda t: t**2]
    A, b = F.normal_equations(F.design_matrix(funcs, x), g)
    for i, fi in enumerate(funcs):
        assert b[i] == pytest.approx(sum(fi(x)[k] * g[k] for k in range(15)), rel=1e-12)
        for j, fj in enumerate(funcs):
            assert A[i, j] == pytest.approx(sum(fi(x)[k] * fj(x)[k] for k in range(15)), rel=1e-12)


def test_seed_line_closed_form_sums():
    sympy = pytest.importorskip("sympy")
    k, N = sympy.symbols("k N", integer=True, positive=True)
    assert sympy.simplify(sympy.summation(k**2, (k, 1, N)) - N * (1 + N) * (1 + 2 * N) / 6) == 0
    assert sympy.simplify(sympy.summation(k, (k, 1, N)) - N * (1 + N) / 2) == 0
    for n in (2, 7, 100):
        xs = np.arange(1, n + 1, dtype=float)
        ref = np.array([[np.sum(xs**2), np.sum(xs)], [np.sum(xs), n]])
        np.testing.assert_allclose(F.line_normal_matrix(n), ref, rtol=1e-15)
        A, _ = F.normal_equations(np.stack([xs, np.ones(n)], axis=1), np.zeros(n))
        np.testing.assert_allclose(A, ref, rtol=1e-15)


@pytest.mark.parametrize("n", [2, 10, 64])
def test_seed_line_fit_matches_polyfit(rng, n):
    k = np.arange(1, n + 1, dtype=float)
    g = 0.3 * k - 2 + rng.normal(size=n)
    a, b = F.fit_line_seed(g)
    ra, rb = np.polyfit(k, g, 1)
    assert a == pytest.approx(ra, rel=1e-9) and b == pytest.approx(rb, rel=1e-9, abs=1e-9)
    g2 = np.stack([g, 2 * g], axis=1)
    a2, b2 = F.fit_line_seed(g2)
    np.testing.assert_allclose(a2, [ra, 2 * ra], rtol=1e-9)
    np.testing.assert_allclose(b2, [rb, 2 * rb], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_exact_recovery_cos_power_basis(rng, method):
    k = np.arange(1, 41, dtype=float)
    basis = F.cos_power_basis(5)
    c_true = rng.normal(size=(5, 2))
    Fm = np.stack([np.cos(k) ** t for t in range(1, 6)], axis=1)  # the seed's cos^t(k), t = 1..n
    np.testing.assert_allclose(F.design_matrix(basis, k), Fm, rtol=1e-14)
    res = F.fit(k, Fm @ c_true, basis, method=method)
    np.testing.assert_allclose(res.coeffs, c_true, rtol=1e-8, atol=1e-9)
    assert np.all(res.residual_rms < 1e-10)


def test_ill_conditioned_warning_fires_on_high_degree_vandermonde():
    x = np.linspace(0, 1, 50)
    g = np.sin(3 * x)
    with pytest.warns(IllConditionedWarning, match="qr"):
        res = F.fit(x, g, F.polynomial_basis(12), method="normal")
    assert res.cond > F.COND_WARN_THRESHOLD
    # QR/SVD work with cond(F) = sqrt(cond(A)) ~ 1e8 here: no warning, and they fit better.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res_qr = F.fit(x, g, F.polynomial_basis(12), method="qr")
        res_svd = F.fit(x, g, F.polynomial_basis(12), method="svd")
    assert res_qr.residual_rms < 1e-10 and res_svd.residual_rms < 1e-10
    assert res_qr.cond == pytest.approx(np.linalg.cond(np.vander(x, 13)) ** 2, rel=1e-3)
    with pytest.warns(IllConditionedWarning):
        F.fit(x, g, F.polynomial_basis(30), method="svd")


def test_no_warning_when_well_conditioned(rng):
    x = np.linspace(-1, 1, 50)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for m in METHODS:
            F.fit(x, noisy_curve(rng, x), F.polynomial_basis(4), method=m)
            F.fit(x, noisy_curve(rng, x), F.get_family("legendre").basis(10), method=m)


def test_rank_deficient_basis():
    x = np.linspace(-1, 1, 20)
    basis = [np.ones_like, lambda t: 2 * np.ones_like(t), lambda t: t]
    g = 3 + x
    with pytest.warns(IllConditionedWarning):
        res = F.fit(x, g, basis, method="svd")  # minimum-norm solution
    assert res.rank == 2
    np.testing.assert_allclose(res.coeffs, np.linalg.pinv(F.design_matrix(basis, x)) @ g, atol=1e-10)
    with pytest.raises(ValueError, match="basis"), warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        F.fit(x, g, basis, method="qr")


# ----------------------------------------------------------------------------- orthogonal families

SCIPY_EVAL = {
    "legendre": scipy.special.eval_legendre,
    "chebyshev": scipy.special.eval_chebyt,
    "hermite": scipy.special.eval_hermite,
    "laguerre": scipy.special.eval_laguerre,
}
WEIGHT = {
    "legendre": lambda x: 1.0,
    "chebyshev": lambda x: 1 / np.sqrt(1 - x * x),
    "fourier": lambda x: 1.0,
    "hermite": lambda x: np.exp(-x * x),
    "laguerre": lambda x: np.exp(-x),
}
INTERVAL = {
    "legendre": (-1, 1),
    "chebyshev": (-1, 1),
    "fourier": (0, 2 * np.pi),
    "hermite": (-np.inf, np.inf),
    "laguerre": (0, np.inf),
}


def ref_func(name, i):
    if name == "fourier":
        f = (i + 1) // 2
        return (
            (lambda x: np.ones_like(x))
            if i == 0
            else ((lambda x: np.cos(f * x)) if i % 2 else (lambda x: np.sin(f * x)))
        )
    return lambda x: SCIPY_EVAL[name](i, x)


@pytest.mark.parametrize("name", list(F.FAMILIES))
def test_family_eval_norms_and_interval(name):
    fam = F.get_family(name)
    n = 6
    assert fam.interval == INTERVAL[name]
    lo, hi = INTERVAL[name]
    x = np.linspace(max(lo, -3), min(hi, 6), 17)[1:-1]
    V = fam.eval(n, x)
    for i in range(n):
        np.testing.assert_allclose(V[:, i], ref_func(name, i)(x), rtol=1e-12, atol=1e-12)
        val, _ = scipy.integrate.quad(lambda t: WEIGHT[name](t) * ref_func(name, i)(t) ** 2, lo, hi, limit=200)
        assert fam.norms(n)[i] == pytest.approx(val, rel=1e-7)
    np.testing.assert_allclose(fam.weight(x), [WEIGHT[name](t) for t in x], rtol=1e-14)
    np.testing.assert_allclose(fam.eval(n, x, orthonormal=True), V / np.sqrt(fam.norms(n)), rtol=1e-14)


@pytest.mark.parametrize("name", list(F.FAMILIES))
def test_discrete_orthogonality_on_nodes(name):
    fam = F.get_family(name)
    n = 9
    x, w = fam.nodes(fam.min_nodes(n))
    G = F.gram(fam, x, n, w)
    scale = np.sqrt(np.outer(np.diag(G), np.diag(G)))
    np.testing.assert_allclose(G / scale, np.eye(n), atol=1e-12)
    np.testing.assert_allclose(np.diag(G), fam.norms(n), rtol=1e-10)


@pytest.mark.parametrize("name", list(F.FAMILIES))
def test_projection_equals_weighted_least_squares(rng, name):
    fam = F.get_family(name)
    n = 7
    x, w = fam.nodes(fam.min_nodes(n) + 4)
    g = rng.normal(size=(x.size, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = F.project(name, x, g, n, w)
    V = np.stack([ref_func(name, i)(x) for i in range(n)], axis=1)
    sw = np.sqrt(w)[:, None]
    ref = np.linalg.lstsq(V * sw, g * sw, rcond=None)[0]
    np.testing.assert_allclose(c, ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(F.fit(x, g, fam.basis(n), method="qr", weights=w).coeffs, ref, rtol=1e-8, atol=1e-10)


def test_projection_of_known_functions():
    # Legendre: ∫ exp(x) P_i(x) dx = sqrt(2π) I_{i+1/2}(1), so c_i = (2i+1)/2 sqrt(2π) I_{i+1/2}(1).
    i = np.arange(8)
    ref = (2 * i + 1) / 2 * np.sqrt(2 * np.pi) * scipy.special.iv(i + 0.5, 1.0)
    # Absolute floor: node rounding (~1e-15) times |P_i'| ~ i^2, against |exp| ~ 1.
    np.testing.assert_allclose(F.project_function("legendre", np.exp, 8, 20), ref, rtol=1e-12, atol=1e-13)
    # With as many nodes as functions the projection is the interpolant: numpy's legfit/chebinterpolate.
    x, _ = L.leggauss(12)
    np.testing.assert_allclose(F.project_function("legendre", np.tanh, 12, 12), L.legfit(x, np.tanh(x), 11), atol=1e-12)
    np.testing.assert_allclose(
        F.project_function("chebyshev", np.tanh, 12, 12), C.chebinterpolate(np.tanh, 11), atol=1e-12
    )
    # Chebyshev with the 1/sqrt(1-x^2) weight: exp(x) = I0(1) + 2 Σ I_i(1) T_i(x).
    ref = np.where(i == 0, 1.0, 2.0) * scipy.special.iv(i, 1.0)
    np.testing.assert_allclose(F.project_function("chebyshev", np.exp, 8, 24), ref, rtol=1e-12, atol=1e-14)
    # ... and a non-polynomial weight check of the same coefficients by quad's 'alg' weight.
    c3 = scipy.integrate.quad(
        lambda t: np.exp(t) * scipy.special.eval_chebyt(3, t), -1, 1, weight="alg", wvar=(-0.5, -0.5)
    )[0] / (np.pi / 2)
    assert ref[3] == pytest.approx(c3, rel=1e-8)
    # Fourier: exp(cos x) = I0(1) + 2 Σ I_k(1) cos(kx).
    c = F.project_function("fourier", lambda t: np.exp(np.cos(t)), 9, 32)
    ref = np.zeros(9)
    ref[0] = scipy.special.iv(0, 1)
    ref[1::2] = 2 * scipy.special.iv(np.arange(1, 5), 1)
    np.testing.assert_allclose(c, ref, atol=1e-14)
    # Hermite (physicists'): ∫ e^{-x²} H_i(x) e^{ix} dx = √π i^i e^{-1/4}, so for cos x
    # c_i = Re(i^i) e^{-1/4} / (2^i i!).
    ref = [np.real(1j**i) * np.exp(-0.25) / (2**i * math.factorial(i)) for i in range(8)]
    np.testing.assert_allclose(F.project_function("hermite", np.cos, 8, 40), ref, rtol=1e-10, atol=1e-14)
    # Laguerre: exp(-a x) = Σ a^i / (1+a)^(i+1) L_i(x).
    a = 0.5
    ref = a ** np.arange(8) / (1 + a) ** (np.arange(8) + 1)
    np.testing.assert_allclose(F.project_function("laguerre", lambda t: np.exp(-a * t), 8, 60), ref, atol=1e-9)


def test_not_orthogonal_warning_on_uniform_samples():
    x = np.linspace(-1, 1, 40)
    with pytest.warns(NotOrthogonalWarning):
        F.project("legendre", x, np.exp(x), 6)
    x, w = F.get_family("legendre").nodes(6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        F.project("legendre", x, np.exp(x), 6, w)
        F.project("legendre", np.linspace(-1, 1, 40), np.exp(np.linspace(-1, 1, 40)), 6, check=False)


def test_reconstruct_inverts_projection():
    c = np.array([0.5, -1.0, 0.25, 2.0])
    x, w = F.get_family("chebyshev").nodes(10)
    g = F.reconstruct("chebyshev", c, x)
    np.testing.assert_allclose(g, C.chebval(x, c), rtol=1e-13)
    np.testing.assert_allclose(F.project("chebyshev", x, g, 4, w), c, atol=1e-13)


# ----------------------------------------------------------------------------- compression


def expected_step(s, bits, mode):
    return 2 * s / (2.0**bits - (1 if mode == "midtread" else 0))


@pytest.mark.parametrize("mode", ["midtread", "midrise"])
@pytest.mark.parametrize("bits", [1, 2, 3, 5, 8, 12])
def test_quantisation_error_within_half_step(rng, bits, mode):
    c = rng.normal(size=50)
    q = F.quantize(c, bits, mode=mode)
    step = expected_step(np.abs(c).max(), bits, mode)
    np.testing.assert_allclose(q.step, step, rtol=1e-15)
    assert np.all(np.abs(q.coeffs - c) <= step / 2 * (1 + 1e-12))
    assert q.coeff_max_error <= step / 2 * (1 + 1e-12)
    assert len(np.unique(q.coeffs)) <= 2**bits - (1 if mode == "midtread" else 0)
    assert len(np.unique(q.codes)) <= 2**bits
    # The levels are the uniform grid: reconstruction minus its offset is an integer number of steps.
    offset = 0.0 if mode == "midtread" else -np.abs(c).max() + step / 2
    np.testing.assert_allclose((q.coeffs - offset) / step, np.round((q.coeffs - offset) / step), atol=1e-9)
    np.testing.assert_allclose(F.dequantize(q.codes, bits, q.scale, mode=mode), q.coeffs, rtol=1e-15)
    assert q.stored_bits == 50 * bits + 64


def test_midtread_keeps_zero_and_one_bit_drops():
    c = np.array([0.0, 1.0, -0.3, 0.0])
    np.testing.assert_array_equal(F.quantize(c, 4).coeffs[[0, 3]], 0.0)
    np.testing.assert_array_equal(F.quantize(c, 1).coeffs, 0.0)
    assert np.all(F.quantize(c, 4, mode="midrise").coeffs != 0.0)
    # the extremes ±s are inside the range: error within half a step there too
    q = F.quantize(np.array([-2.0, 2.0, 0.7]), 3)
    assert q.coeff_max_error <= expected_step(2.0, 3, "midtread") / 2 * (1 + 1e-12)


@pytest.mark.parametrize("mode", ["midtread", "midrise"])
def test_per_coefficient_bits_and_scale(rng, mode):
    c = rng.normal(size=(6, 3))
    bits = np.array([8, 6, 4, 3, 2, 1])
    q = F.quantize(c, bits, scale=4.0, mode=mode)
    step = expected_step(4.0, bits, mode)
    assert np.all(np.abs(q.coeffs - c) <= step[:, None] / 2 * (1 + 1e-12))
    assert q.stored_bits == bits.sum() * 3 + 64
    np.testing.assert_allclose(F.dequantize(q.codes, bits, 4.0, mode=mode), q.coeffs, rtol=1e-15)
    s = np.abs(c).max(axis=1)
    q2 = F.quantize(c, 3, scale=s, mode=mode)
    assert np.all(np.abs(q2.coeffs - c) <= expected_step(s, 3, mode)[:, None] / 2 * (1 + 1e-12))
    assert q2.stored_bits == 6 * 3 * 3 + 6 * 64


def test_truncation_error_is_dropped_energy_parseval(rng):
    fam = F.get_family("legendre")
    n = 16
    x, w = fam.nodes(n)
    g = np.exp(np.sin(3 * x)) + 0.1 * rng.normal(size=n)
    c = F.project(fam, x, g, n, w, orthonormal=True)
    Fm = fam.eval(n, x, orthonormal=True)
    for k in (0, 3, 8, 16):
        t = F.truncate_first(c, k, design=Fm, weights=w)
        dropped = np.sum(c[k:] ** 2)
        assert t.recon_sse == pytest.approx(dropped, rel=1e-10, abs=1e-14)
        assert t.recon_rms_error == pytest.approx(np.sqrt(dropped / w.sum()), rel=1e-10, abs=1e-14)
        assert t.coeff_rms_error == pytest.approx(np.sqrt(dropped / n), rel=1e-12, abs=1e-15)
        # Reconstruction error measured directly against the data: g is in the span (n nodes, n functions).
        assert np.sum(w * (g - Fm @ t.coeffs) ** 2) == pytest.approx(dropped, rel=1e-9, abs=1e-12)
        tl = F.truncate_largest(c, k, design=Fm, weights=w)
        assert tl.recon_sse == pytest.approx(np.sum(np.sort(c**2)[: n - k]), rel=1e-10, abs=1e-14)
        assert tl.recon_sse <= t.recon_sse * (1 + 1e-12)
        assert tl.kept.sum() == k and np.all(tl.coeffs[~tl.kept] == 0) and np.all(tl.coeffs[tl.kept] == c[tl.kept])


def test_truncate_largest_multichannel_rows_and_norms():
    c = np.array([[1.0, 0.0], [0.1, 0.1], [0.0, -3.0], [0.5, 0.5]])
    t = F.truncate_largest(c, 2)
    np.testing.assert_array_equal(t.kept, [True, False, True, False])
    t = F.truncate_largest(np.array([1.0, 0.6]), 1, norms=[1.0, 10.0])
    np.testing.assert_array_equal(t.kept, [False, True])


# ----------------------------------------------------------------------------- validation

X = np.linspace(-1, 1, 10)
G = np.sin(X)
P2 = F.polynomial_basis(2)
BAD = [
    (lambda: F.fit(X, G[:5], P2), "g"),
    (lambda: F.fit(X, np.where(X > 0, np.nan, G), P2), "g: contains NaN"),
    (lambda: F.fit(np.where(X > 0, np.inf, X), G, P2), "x: contains NaN or Inf"),
    (lambda: F.fit(X, G, P2, method="lu"), "method"),
    (lambda: F.fit(X, G, P2, weights=-np.ones(10)), "weights"),
    (lambda: F.fit(X, G, P2, weights=np.ones(3)), "weights"),
    (lambda: F.fit(X[:2], G[:2], P2), "x: 2 samples"),
    (lambda: F.fit(None, G, P2), "x: required"),
    (lambda: F.fit(X[:4], G, np.ones((10, 2))), "x: has 4"),
    (lambda: F.fit(X, G, np.ones((10, 2, 1))), "basis"),
    (lambda: F.fit(X, G, [np.sin, "cos"]), r"basis\[1\]"),
    (lambda: F.fit(X, G, [lambda t: t[:3]]), r"basis\[0\]"),
    (lambda: F.fit(X, G, [lambda t: np.full_like(t, np.nan)]), r"basis\[0\]: returned NaN"),
    (lambda: F.fit(X, np.ones((10, 2, 2)), P2), "g: expected"),
    (lambda: F.polynomial_basis(-1), "degree"),
    (lambda: F.polynomial_basis(2.5), "degree"),
    (lambda: F.cos_power_basis(0), "n"),
    (lambda: F.evaluate(P2, [1.0, 2.0], X), "coeffs"),
    (lambda: F.fit_line_seed([1.0]), "g"),
    (lambda: F.line_normal_matrix(1), "n_samples"),
    (lambda: F.normal_equations(np.ones(3), np.ones(3)), "design"),
    (lambda: F.get_family("bessel"), "family: unknown"),
    (lambda: F.project("legendre", X, G, 0), "n"),
    (lambda: F.project("legendre", X, G, 1000), "n"),
    (lambda: F.project("legendre", X, G[:3], 3), "g"),
    (lambda: F.project("legendre", X[:, None], G, 3), "x"),
    (lambda: F.project("fourier", X, G, 3, weights=np.zeros(10)), "weights"),
    (lambda: F.project(3, X, G, 3), "family"),
    (lambda: F.project_function("fourier", np.cos, 8, 4), "m:"),
    (lambda: F.project_function("legendre", "exp", 4), "func"),
    (lambda: F.get_family("hermite").nodes(0), "m"),
    (lambda: F.reconstruct("legendre", [[[1.0]]], X), "coeffs"),
    (lambda: F.quantize([1.0, 2.0], 0), "bits"),
    (lambda: F.quantize([1.0, 2.0], [3]), "bits"),
    (lambda: F.quantize([1.0, 2.0], 2.5), "bits"),
    (lambda: F.quantize([1.0, 2.0], 40), "bits"),
    (lambda: F.quantize([1.0, np.nan], 4), "coeffs"),
    (lambda: F.quantize([1.0, 2.0], 4, scale=0.0), "scale"),
    (lambda: F.quantize([1.0, 2.0], 4, scale=[1.0, 2.0, 3.0]), "scale"),
    (lambda: F.quantize([1.0, 2.0], 4, design=np.ones((5, 3))), "design"),
    (lambda: F.truncate_first([1.0, 2.0], 3), "k"),
    (lambda: F.truncate_first([1.0, 2.0], 1, weights=[1.0]), "weights"),
    (lambda: F.truncate_largest([1.0, 2.0], -1), "k"),
    (lambda: F.truncate_largest([1.0, 2.0], 1, norms=[1.0]), "norms"),
    (lambda: F.dequantize([0, 5], 2, 1.0), "codes"),
    (lambda: F.dequantize([0, -1], 2, 1.0, mode="midrise"), "codes"),
    (lambda: F.quantize([1.0, 2.0], 4, mode="log"), "mode"),
    (lambda: F.truncate_first([], 0), "coeffs"),
]


@pytest.mark.parametrize("call,match", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_input_raises_value_error_naming_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ----------------------------------------------------------------------------- example script


def test_seed_fitting_example_writes_pngs(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "seed_fitting.py"
    spec = importlib.util.spec_from_file_location("seed_fitting_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path / "fig")]) == 0
    names = {"line_fit.png", "polynomial_fit.png", "cos_power_fit.png", "legendre_projection.png", "compression.png"}
    written = {p.name for p in (tmp_path / "fig").iterdir()}
    assert written == names  # and no temporary files left behind
    for name in names:
        assert (tmp_path / "fig" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert all(str(tmp_path / "fig" / n) in printed for n in names)
