"""Projection of environment maps onto SH: c_k = sum_pixels L(p) Y_k(d_p) dOmega_p.

Each pixel is a point sample at its centre weighted by its **exact** solid
angle (:mod:`prtkit.lights.envmap`), not 4 pi / N, so a constant map
projects to exactly its value and band-limited maps come back to their
coefficients up to the midpoint-rule error in the polar angle.

Equirect maps use the separable form of the basis: with prtkit's azimuth
phi = atan2(x, z) and Y_{l,+-m}(theta, phi) = K_lm(theta) (cos m phi, sin m phi),
the sum over a row is a small Fourier sum (one matrix product over all rows)
followed by a weighted sum over rows, O(H W order + H order^2) instead of
O(H W order^2).  Cube maps evaluate the basis in chunks.
"""

from __future__ import annotations

import math

import numpy as np

from .. import sh
from ..errors import InputError
from .checks import MAX_LIGHT_ORDER, check_light_order
from .envmap import Environment, cube_directions, cube_texel_solid_angles, equirect_row_solid_angles
from .io import MAX_COEFFICIENT

_CHUNK = 1 << 15


def project_equirect(pixels, order: int) -> np.ndarray:
    """SH coefficients (order**2, C) of an equirect image (H, 2H, C) of radiance.

    Examples
    --------
    A constant map projects to c_0 = 2 sqrt(pi) L exactly (exact solid angles);
    the other terms vanish up to the midpoint rule in the polar angle, which
    leaves a small Y_20 term (index 6) on an 8-row map.

    >>> import numpy as np
    >>> from prtkit.lights import project_equirect
    >>> c = project_equirect(np.full((8, 16, 3), 0.5), 3)
    >>> c.shape, bool(np.allclose(c[0], 0.5 * 2 * np.sqrt(np.pi)))
    ((9, 3), True)
    >>> bool(np.allclose(np.delete(c, 6, axis=0)[1:], 0)), bool(abs(c[6, 0]) < 0.03)
    (True, True)
    """
    order = check_light_order(order)
    img = np.asarray(pixels)
    h, w = img.shape[:2]
    theta = math.pi * (np.arange(h) + 0.5) / h
    # Basis along the phi = 0 meridian gives K_lm(theta) at the k = l(l+1)+|m| slots.
    meridian = np.stack([np.zeros(h), np.cos(theta), np.sin(theta)], axis=1)
    k_row = sh.eval_basis(meridian, order)  # (H, n)
    alpha = 2.0 * math.pi * ((np.arange(w) + 0.5) / w - 0.5)
    phi = 0.5 * math.pi - alpha  # prtkit azimuth atan2(x, z) of each column
    m = np.arange(order)
    trig = np.concatenate([np.cos(np.outer(phi, m)), np.sin(np.outer(phi, m[1:]))], axis=1)  # (W, 2*order-1)
    # Per-row Fourier sums, float64 accumulation: (H, C, W) @ (W, M) -> (H, C, M).
    four = np.matmul(np.ascontiguousarray(img.transpose(0, 2, 1), dtype=np.float64), trig)
    four *= equirect_row_solid_angles(h, w)[:, None, None]
    l_of = sh.bands(order)
    m_of = np.arange(order * order) - l_of * (l_of + 1)
    col = np.where(m_of >= 0, m_of, order - 1 + (-m_of))  # trig column of each k
    kk = l_of * (l_of + 1) + np.abs(m_of)  # where K_l|m| sits in k_row
    weights = k_row[:, kk]  # (H, n)
    # c[k, ch] = sum_j weights[j, k] * four[j, ch, col[k]]
    return np.einsum("jk,jck->kc", weights, four[:, :, col])


def project_cube(faces, order: int) -> np.ndarray:
    """SH coefficients (order**2, C) of cube faces (6, S, S, C) of radiance.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import project_cube
    >>> c = project_cube(np.ones((6, 4, 4, 3)), 2)
    >>> bool(np.allclose(c[0], 2 * np.sqrt(np.pi))), bool(np.allclose(c[1:], 0))
    (True, True)
    """
    order = check_light_order(order)
    f = np.asarray(faces)
    s, c = f.shape[1], f.shape[3]
    dirs = cube_directions(s).reshape(-1, 3)
    w = np.tile(cube_texel_solid_angles(s).ravel(), 6)
    vals = f.reshape(-1, c).astype(np.float64) * w[:, None]
    out = np.zeros((order * order, c))
    for i in range(0, dirs.shape[0], _CHUNK):
        out += sh.eval_basis(dirs[i : i + _CHUNK], order).T @ vals[i : i + _CHUNK]
    return out


def project_environment(env, order: int) -> np.ndarray:
    """Project an :class:`Environment` (or an array: (H, 2H, 3) equirect, (6, S, S, 3) cube).

    Returns SH radiance coefficients (order**2, 3), float64, in prtkit's
    convention (docs/conventions.md); order 1..16.  A map so bright that a
    coefficient exceeds :data:`prtkit.lights.io.MAX_COEFFICIENT` (what a light
    file may hold) is an :class:`InputError` naming its source.

    Examples
    --------
    The two layouts of the same constant sky agree.

    >>> import numpy as np
    >>> from prtkit.lights import Environment, project_environment
    >>> a = project_environment(np.ones((8, 16, 3)), 2)
    >>> b = project_environment(Environment.from_array(np.ones((6, 4, 4, 3))), 2)
    >>> a.shape, bool(np.allclose(a, b))
    ((4, 3), True)
    """
    if not isinstance(env, Environment):
        env = Environment.from_array(env)
    if env.layout == "equirect":
        c = project_equirect(env.pixels, order)
    else:
        c = project_cube(env.pixels, order)
    peak = float(np.abs(c).max()) if c.size else 0.0
    if not peak <= MAX_COEFFICIENT:  # also NaN: finite float32 pixels can still sum past float64's range
        raise InputError(
            env.source or "environment map",
            f"radiance up to {float(np.abs(env.pixels).max()):.3g} projects to a coefficient of {peak:.3g}, "
            f"over the {MAX_COEFFICIENT:.0e} a light may hold (corrupt or mis-scaled map?)",
        )
    return c


__all__ = ["MAX_LIGHT_ORDER", "project_equirect", "project_cube", "project_environment"]
