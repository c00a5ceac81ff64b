"""Batched SH rotation (``rotate_euler_yxy``): against an independent reference, and its bytes.

The reference rotation is scipy's intrinsic Y-X-Y Euler matrix and exact quadrature of the rotated
function (prtkit's basis evaluated at R^T w), which shares nothing with the y-x-y factorisation.  The
bytes are checked against the dense formula the bakes were made with (three turns about +Y and two dense
products with the quarter turn Q, ``einsum``), written out here: the sparse fast path of low orders must
give the same bits, zeros and signed zeros included, whatever the layout and the channel count.
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import prtkit.sh as sh


def rotated_by_quadrature(c, R):
    """Coefficients of g(w) = f(R^T w), c (order**2,) or (order**2, C), by exact Gauss-Legendre quadrature."""
    order = math.isqrt(c.shape[0])
    q = sh.gauss_legendre(order + 1)
    return sh.project(sh.reconstruct(c, q.dirs @ R), q.dirs, q.weights, order)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5, 6, 8])
@pytest.mark.parametrize("channels", [None, 1, 3])
def test_rotate_euler_yxy_matches_rotated_function(order, channels):
    rng = np.random.default_rng(order * 10 + (channels or 0))
    n = 5
    angles = rng.uniform(-2 * math.pi, 2 * math.pi, (3, n))
    shape = (n, order * order) if channels is None else (n, order * order, channels)
    c = rng.normal(size=shape)
    out = sh.rotate_euler_yxy(c, *angles)
    assert out.shape == c.shape
    R = Rotation.from_euler("YXY", angles.T).as_matrix()  # intrinsic: Ry(a) Rx(b) Ry(g)
    assert np.allclose(sh.euler_yxy_matrix(*angles), R, atol=1e-14)
    for i in range(n):
        assert np.max(np.abs(out[i] - rotated_by_quadrature(c[i], R[i]))) < 1e-11


def dense_reference(c, alpha, beta, gamma):
    """The dense y-x-y formula: turns about +Y (cos(m a), sin(m a) per band) and einsum with Q and Q^T."""
    n = c.shape[0]
    order = math.isqrt(c.shape[1])
    flat = c.reshape(n, order * order, -1)
    q = sh.rotation_matrix(np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), order)

    def turn(x, angle):
        out = x.copy()
        for l in range(1, order):
            base = l * (l + 1)
            for m in range(1, l + 1):
                cs, sn = np.cos(m * angle)[:, None], np.sin(m * angle)[:, None]
                a, b = x[:, base + m], x[:, base - m]
                out[:, base + m] = a * cs - b * sn
                out[:, base - m] = a * sn + b * cs
        return out

    out = turn(flat, gamma)
    out = np.einsum("ji,njc->nic", q, out)
    out = turn(out, beta)
    out = np.einsum("ij,njc->nic", q, out)
    return turn(out, alpha).reshape(c.shape)


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("channels", [None, 1, 3])
def test_rotate_euler_yxy_bytes_of_the_dense_formula(order, channels):
    rng = np.random.default_rng(100 + order)
    n = 700
    shape = (n, order * order) if channels is None else (n, order * order, channels)
    c = rng.normal(size=shape) * np.exp(3 * rng.normal(size=shape))
    c[rng.random(shape) < 0.2] = 0.0
    c[rng.random(shape) < 0.1] = -0.0
    c[rng.random(n) < 0.1] = 0.0  # whole vertices with nothing visible: every product is a signed zero
    alpha, beta, gamma = rng.uniform(-10, 10, (3, n))
    gamma[:3] = [0.0, -0.0, math.pi]
    got = sh.rotate_euler_yxy(c, alpha, beta, gamma)
    want = dense_reference(c, alpha, beta, gamma)
    assert got.tobytes() == want.tobytes()
    # Rows are independent: any split of the vertices gives the same bytes (blocks of a bake).
    parts = [sh.rotate_euler_yxy(c[lo : lo + 97], alpha[lo : lo + 97], beta[lo : lo + 97], gamma[lo : lo + 97])
             for lo in range(0, n, 97)]  # fmt: skip
    assert np.concatenate(parts).tobytes() == want.tobytes()
