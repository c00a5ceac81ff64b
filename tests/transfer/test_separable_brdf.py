"""The separable BRDF factorisation (prtkit.transfer.separable_brdf): Eckart-Young, monotone error, the tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prtkit.errors import ParameterError
from prtkit.transfer.material import GlossyMaterial
from prtkit.transfer.separable_brdf import Lobe, factor_brdf, paraboloid_grid, parse_separable_lobe, sample_matrix
from prtkit.transfer.tangent_frames import local_frames, to_local

LOBES = [Lobe("phong", 50.0), Lobe("blinn", 64.0), Lobe("halfway", 50.0), Lobe("ward", 0.2)]


@pytest.mark.parametrize("lobe", LOBES, ids=lambda lb: f"{lb.kind}:{lb.param:g}")
def test_error_is_the_svd_tail_and_falls_with_k(lobe):
    """||A - A_K||_F^2 from the stored tables (at the samples) = sum_{k > K} sigma_k^2 (Eckart-Young)."""
    m = 24
    b = factor_brdf(lobe, 8, m)
    d, w, inside = paraboloid_grid(m)
    s, sw = d[inside], np.sqrt(w[inside])
    a = sample_matrix(lobe, m)
    g = b.view(s) * sw[:, None]  # the tables at the texel centres are the SVD's factors there
    h = b.light(s) * sw[:, None]
    s2 = b.sigma**2
    errors = []
    for k in range(1, 9):
        err2 = float(np.sum((a - g[:, :k] @ h[:, :k].T) ** 2))
        tail = float(s2[k:].sum())
        assert err2 == pytest.approx(tail, rel=2e-4, abs=1e-9 * s2.sum()), (k, err2, tail)
        assert b.frobenius_error(k) == pytest.approx(math.sqrt(tail / s2.sum()))
        errors.append(err2)
    assert all(e1 > e2 for e1, e2 in zip(errors, errors[1:])), errors
    assert np.all(np.diff(b.sigma) <= 0)
    # Nested: a 3-term factorisation is the first three terms of the 8-term one.
    b3 = factor_brdf(lobe, 3, m)
    assert np.allclose(b3.view_table, b.view_table[:3], atol=1e-5 * np.abs(b.view_table).max())


def test_phong_is_the_glossy_material_and_off_grid_values_converge():
    """phong:E is GlossyMaterial's lobe (E+1)/(2 pi) (R.w)^E; off the grid, more terms approximate it better."""
    mat = GlossyMaterial.parse("phong:8")
    lobe = Lobe("phong", mat.phong_exponent)
    rng = np.random.default_rng(3)
    q = rng.normal(size=(300, 3))
    q[:, 2] = np.abs(q[:, 2]) + 0.05
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = q * np.array([-1, -1, 1.0])
    exact = 9 / (2 * np.pi) * np.maximum(r @ q.T, 0) ** 8
    assert np.allclose(lobe(q, q), exact)
    errs = [np.linalg.norm(factor_brdf(lobe, k, 32).evaluate(q, q) - exact) / np.linalg.norm(exact) for k in (2, 8, 32)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.1, errs
    assert np.all(factor_brdf(lobe, 4, 16).light(-q) == 0)  # h_k = 0 below the horizon


def test_frames_and_parsing():
    n = np.random.default_rng(0).normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    f = local_frames(n)
    assert np.allclose(f @ f.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(f), 1.0)
    assert np.allclose(to_local(f, n[:, None, :])[:, 0], [0, 0, 1], atol=1e-12)
    assert parse_separable_lobe("halfway:20") == Lobe("halfway", 20.0)
    for bad in ("phong", "ward:2", "glass:3", "phong:-1"):
        with pytest.raises(ParameterError, match="lobe"):
            parse_separable_lobe(bad)
    with pytest.raises(ParameterError, match="brdf_terms"):
        factor_brdf(Lobe("phong", 4.0), 0)
