"""Funk-Hecke factors against numerical integration (scipy.integrate.quad) and closed forms."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import eval_legendre

import prtkit.sh as sh
from conftest import random_dirs


def fh_quad(k, l, lo=-1.0, hi=1.0):
    return 2 * math.pi * quad(lambda t: k(t) * eval_legendre(l, t), lo, hi, limit=200, epsabs=1e-13)[0]


def test_clamped_cosine_constants():
    a = sh.clamped_cosine(7)
    pi = math.pi
    assert np.allclose(a[:6], [pi, 2 * pi / 3, pi / 4, 0, -pi / 24, 0], atol=1e-15)
    for l in range(20):
        assert sh.clamped_cosine(20)[l] == pytest.approx(fh_quad(lambda t: t, l, 0, 1), abs=1e-11)


def test_clamped_cosine_high_band_no_overflow():
    a = sh.clamped_cosine(200)
    assert np.all(np.isfinite(a)) and abs(a[198]) < 1e-3


@pytest.mark.parametrize("n", [1, 8, 32.0, 7.5])
def test_phong_factors(n):
    f = sh.phong(10, n)
    assert f[0] == pytest.approx(1.0, abs=1e-9)
    for l in range(10):
        ref = fh_quad(lambda t: (n + 1) / (2 * math.pi) * t**n, l, 0, 1)
        assert f[l] == pytest.approx(ref, abs=1e-7)


def test_irradiance_by_convolution_matches_quadrature(rng):
    # E(n) = integral L(w) max(n.w, 0) dw, computed by brute force on a fine grid.
    L = rng.normal(size=9) * [1, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1, 0.1, 0.1]
    E = sh.convolve(L, sh.clamped_cosine(3))
    q = sh.gauss_legendre(200)
    Lw = sh.reconstruct(L, q.dirs) * q.weights
    for n in random_dirs(rng, 5):
        brute = np.sum(Lw * np.clip(q.dirs @ n, 0, None))
        assert sh.reconstruct(E, n[None])[0] == pytest.approx(brute, abs=2e-4)


def test_white_furnace():
    L = np.zeros(9)
    L[0] = 2.5 * 2 * math.sqrt(math.pi)  # constant radiance 2.5
    E = sh.reconstruct(sh.convolve(L, sh.clamped_cosine(3)), [[0.6, 0.8, 0.0]])
    assert E[0] == pytest.approx(math.pi * 2.5)


def test_windows():
    h = sh.window(5, "hanning", 4)
    assert np.allclose(h, [1, (1 + math.cos(math.pi / 4)) / 2, 0.5, (1 + math.cos(3 * math.pi / 4)) / 2, 0])
    lz = sh.window(4, "lanczos", 4)
    assert np.allclose(
        lz,
        [
            1,
            math.sin(math.pi / 4) / (math.pi / 4),
            math.sin(math.pi / 2) / (math.pi / 2),
            math.sin(3 * math.pi / 4) / (3 * math.pi / 4),
        ],
    )
    assert np.all(sh.window(6, "none") == 1)
    with pytest.raises(ValueError, match="kind"):
        sh.window(4, "box")
    with pytest.raises(ValueError, match="width"):
        sh.window(4, "hanning", 0)


def test_windowing_reduces_ringing():
    # A step (hemisphere indicator) truncated to order 8 overshoots; Hanning damps the overshoot.
    q = sh.gauss_legendre(40)
    step = (q.dirs[:, 1] > 0).astype(float)
    c = sh.project(step, q.dirs, q.weights, 8)
    raw = sh.reconstruct(c, q.dirs)
    win = sh.reconstruct(sh.convolve(c, sh.window(8, "hanning", 8)), q.dirs)
    assert raw.max() - 1 > 0.05
    assert win.max() - 1 < (raw.max() - 1) / 3


def test_zonal_factor_conversion_roundtrip(rng):
    a = rng.normal(size=6)
    assert np.allclose(sh.factors_from_zonal(sh.zonal_from_factors(a)), a)
    # Convolving with a kernel = multiplying by a_l; the kernel's own zonal coefficient of the
    # clamped cosine about +Y projects to z_l (checked by quadrature).
    q = sh.gauss_legendre(300)  # the kink at the equator limits Gauss-Legendre's accuracy: use many nodes
    zc = sh.project(np.clip(q.dirs[:, 1], 0, None), q.dirs, q.weights, 6)
    z = zc[[l * (l + 1) for l in range(6)]]
    assert np.allclose(sh.zonal_from_factors(sh.clamped_cosine(6)), z, atol=1e-4)


def test_convolve_bad_input():
    with pytest.raises(ValueError, match="factors"):
        sh.convolve(np.ones(9), np.ones(2))
    with pytest.raises(ValueError, match="coeffs"):
        sh.convolve(np.ones(8), np.ones(3))
    with pytest.raises(ValueError, match="exponent"):
        sh.phong(3, -1)
    with pytest.raises(ValueError, match="support"):
        sh.funk_hecke(lambda t: t, 3, support=(0.5, 0.2))
