"""Zonal-harmonic lobes and their fits (prtkit.sh.zonal, prtkit.sh.zonal_fit; Sloan, Luna & Snyder 2005).

References are independent of the code under test: Legendre polynomials
(scipy) for the lobe itself, the Ivanic rotation for rotated lobes, dense
least squares (numpy lstsq on the design matrix) for the coefficients, a
brute-force search over axes and scipy's minimiser from random starts.
"""

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation
from scipy.special import eval_legendre

from prtkit.sh import eval_basis, fibonacci, rotation_matrix
from prtkit.sh.zonal import band_scale, solve_coeffs, zh_to_sh
from prtkit.sh.zonal_fit import fit_zonal, normal_aligned_fit


def _unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _design(axes, order):
    """Columns c_l Y_l(a_i) per (lobe, band): the lobes' SH, written out (n^2, N * order)."""
    y = eval_basis(axes, order)
    cols = []
    for i in range(len(axes)):
        for l in range(order):
            c = np.zeros(order * order)
            s = slice(l * l, (l + 1) ** 2)
            c[s] = np.sqrt(4 * np.pi / (2 * l + 1)) * y[i, s]
            cols.append(c)
    return np.stack(cols, 1)


def _lstsq_error(f, axes):
    A = _design(_unit(axes), int(np.sqrt(len(f))))
    z, *_ = np.linalg.lstsq(A, f, rcond=None)
    return float(np.sum((A @ z - f) ** 2))


def _transfer_like(rng, v, order, c=1):
    """Random SH vectors whose bands decay like a shadowed cosine's."""
    decay = 0.6 ** np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    return rng.normal(size=(v, order * order, c)) * decay[None, :, None]


def test_lobe_is_the_legendre_series_about_its_axis():
    # A lobe z about a is sum_l z_l sqrt((2l+1)/4pi) P_l(a . w): eq. (1) reconstructed at random w.
    rng = np.random.default_rng(1)
    order = 6
    a = _unit(rng.normal(size=3))
    z = rng.normal(size=order)
    coeffs = zh_to_sh(a[None, None], z[None, None])[0]
    w = _unit(rng.normal(size=(200, 3)))
    got = eval_basis(w, order) @ coeffs
    want = sum(z[l] * np.sqrt((2 * l + 1) / (4 * np.pi)) * eval_legendre(l, w @ a) for l in range(order))
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_rotating_lobes_equals_ivanic_rotation_of_their_sh():
    rng = np.random.default_rng(2)
    order, lobes, n = 5, 3, 1000
    R = Rotation.random(n, random_state=3).as_matrix()
    axes = _unit(rng.normal(size=(n, lobes, 3)))
    z = rng.normal(size=(n, lobes, order))
    rotated_lobes = zh_to_sh(np.einsum("nij,nlj->nli", R, axes), z)
    ivanic = np.einsum("nij,nj->ni", rotation_matrix(R, order), zh_to_sh(axes, z))
    assert np.abs(rotated_lobes - ivanic).max() < 1e-5


def test_solve_coeffs_is_the_least_squares_optimum():
    rng = np.random.default_rng(4)
    order = 4
    f = _transfer_like(rng, 6, order)
    for lobes in (1, 2, 4):
        axes = _unit(rng.normal(size=(6, lobes, 3)))
        z = solve_coeffs(f, axes)
        for v in range(6):
            got = float(np.sum((zh_to_sh(axes[v], z[v]) - f[v]) ** 2))
            assert got == pytest.approx(_lstsq_error(f[v, :, 0], axes[v]), rel=1e-6, abs=1e-12)


def test_zonal_input_recovers_axis_and_coefficients():
    rng = np.random.default_rng(5)
    order, v = 5, 100
    axes = _unit(rng.normal(size=(v, 1, 3)))
    z = rng.normal(size=(v, 1, order))
    z[:, 0, 1] = np.sign(z[:, 0, 1]) * (0.2 + np.abs(z[:, 0, 1]))  # a band-1 part to start from
    fit = fit_zonal(zh_to_sh(axes, z), 1)
    # A lobe and its antipode with coefficients (-1)^l z_l are the same function: compare in the
    # representative whose axis is closest.
    dots = np.einsum("vli,vli->v", fit.axes, axes)
    sign = np.sign(dots)
    angle = np.arccos(np.clip(np.abs(dots), -1, 1))
    assert angle.max() < 1e-4
    parity = sign[:, None] ** np.arange(order)[None, :]
    np.testing.assert_allclose(fit.coeffs[:, 0] * parity, z[:, 0], atol=1e-6)
    assert fit.error.max() < 1e-12


def test_fit_error_does_not_increase_with_lobes_and_beats_the_normal():
    rng = np.random.default_rng(6)
    f = _transfer_like(rng, 64, 4, 3)
    errors = [fit_zonal(f, n).error for n in range(1, 5)]
    for a, b in zip(errors, errors[1:]):
        assert np.all(b <= a * (1 + 1e-9) + 1e-15)
    assert errors[-1].sum() < 0.5 * errors[0].sum()
    normal = normal_aligned_fit(f)
    assert np.all(errors[0] <= normal.error * (1 + 1e-9) + 1e-15)
    assert errors[0].sum() < 0.8 * normal.error.sum()


def test_single_lobe_fit_matches_brute_force_over_axes():
    rng = np.random.default_rng(7)
    order = 4
    f = _transfer_like(rng, 4, order)
    fit = fit_zonal(f, 1)
    dirs = fibonacci(20000).dirs
    y = eval_basis(dirs, order)
    for v in range(len(f)):
        # Brute force: the least-squares error of one lobe at every grid direction, band by band
        # (the lobe's band-l column is c_l Y_l(a); its best weight is a 1-D projection).
        err = np.full(len(dirs), float(np.sum(f[v, :, 0] ** 2)))
        for l in range(order):
            s = slice(l * l, (l + 1) ** 2)
            col = np.sqrt(4 * np.pi / (2 * l + 1)) * y[:, s]
            err -= (col @ f[v, s, 0]) ** 2 / np.sum(col**2, 1)
        i = int(np.argmin(err))
        best, best_dir = err[i], dirs[i]
        assert fit.error[v] <= best + 1e-12
        # The grid is ~0.025 rad apart; the optimum is within a few spacings of the grid's best, up to
        # the antipode (a lobe along -a with coefficients (-1)^l z_l is the same function).
        assert np.arccos(np.clip(abs(fit.axes[v, 0] @ best_dir), -1, 1)) < 0.08


def test_multi_lobe_fit_matches_scipy_from_random_starts():
    rng = np.random.default_rng(8)
    order, lobes = 3, 2
    f = _transfer_like(rng, 3, order)
    fit = fit_zonal(f, lobes, iterations=100)

    def err(x, fv):
        th, ph = x[:lobes], x[lobes:]
        axes = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], 1)
        return _lstsq_error(fv, axes)

    for v in range(len(f)):
        starts = rng.uniform([0] * lobes + [-np.pi] * lobes, [np.pi] * lobes + [np.pi] * lobes, (12, 2 * lobes))
        ref = min(minimize(err, s, args=(f[v, :, 0],), method="Nelder-Mead").fun for s in starts)
        assert fit.error[v] <= ref * 1.02 + 1e-10


def test_band_scale_values():
    np.testing.assert_allclose(band_scale(3), np.sqrt(4 * np.pi / np.array([1, 3, 5])))


def test_bad_arguments():
    with pytest.raises(ValueError, match="lobes"):
        fit_zonal(np.zeros((2, 9)), 5)
    with pytest.raises(ValueError, match="order"):
        fit_zonal(np.zeros((2, 8)), 1)
    with pytest.raises(ValueError, match="NaN"):
        fit_zonal(np.full((2, 9), np.nan), 1)
