"""Stratified ray patterns and per-vertex frames shared by the bakers.

Every vertex traces the same pattern in its own frame (Sloan, Kautz & Snyder
2002, section 4's estimator), spun by a seeded random angle about the normal so
that banding becomes noise; because the pattern is shared, the local-frame
sums of a block of vertices are one matrix product.
"""

from __future__ import annotations

import math

import numpy as np


def _radical_inverse2(i: np.ndarray) -> np.ndarray:
    i = i.astype(np.uint64)
    out = np.zeros(i.shape)
    f = 0.5
    while np.any(i):
        out += f * (i & 1)
        i >>= 1
        f *= 0.5
    return out


def hemisphere_pattern(n: int, seed: int = 0) -> np.ndarray:
    """``n`` cosine-distributed unit directions (n, 3) about +Y, stratified.

    Hammersley points with a seeded Cranley-Patterson shift, mapped to the
    unit disk with Shirley & Chiu's concentric map (equal-area, so the
    stratification survives) and lifted to the hemisphere (Malley's method).

    Examples
    --------
    Cosine-distributed about +Y: the mean of cos theta is 2/3.

    >>> import numpy as np
    >>> from prtkit.transfer.sampling import hemisphere_pattern
    >>> d = hemisphere_pattern(256, seed=1)
    >>> d.shape, bool(np.all(d[:, 1] >= 0)), bool(np.allclose(np.linalg.norm(d, axis=1), 1))
    ((256, 3), True, True)
    >>> bool(abs(d[:, 1].mean() - 2 / 3) < 0.01)
    True
    """
    rng = np.random.default_rng([seed, 0x5052_5400])
    shift = rng.random(2)
    i = np.arange(n)
    u = np.mod((i + 0.5) / n + shift[0], 1.0)
    v = np.mod(_radical_inverse2(i) + shift[1], 1.0)
    a, b = 2 * u - 1, 2 * v - 1
    r = np.where(np.abs(a) > np.abs(b), a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(np.abs(a) > np.abs(b), (math.pi / 4) * (b / a), (math.pi / 2) - (math.pi / 4) * (a / b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    dx, dz = r * np.cos(phi), r * np.sin(phi)
    y = np.sqrt(np.clip(1.0 - dx * dx - dz * dz, 0.0, None))
    d = np.stack([dx, y, dz], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def vertex_frames(normals: np.ndarray, seed: int, start: int = 0):
    """Euler angles (alpha, beta, gamma) with Ry(a) Rx(b) Ry(g) +Y = n; gamma is a seeded random spin.

    ``normals`` are those of vertices ``start, start + 1, ...``: a block's angles equal the same rows
    of the whole mesh's (the spin stream is advanced to ``start``), so blocks can be baked apart.

    Examples
    --------
    The frames carry +Y to each normal; blocks get the same spins as the whole mesh.

    >>> import numpy as np
    >>> from prtkit.sh import euler_yxy_matrix
    >>> from prtkit.transfer.sampling import vertex_frames
    >>> n = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]])
    >>> a, b, g = vertex_frames(n, seed=3)
    >>> bool(np.allclose(euler_yxy_matrix(a, b, g) @ [0.0, 1.0, 0.0], n))
    True
    >>> bool(np.allclose(vertex_frames(n[1:], seed=3, start=1)[2], g[1:]))
    True
    """
    n = np.asarray(normals, dtype=float)
    beta = np.arccos(np.clip(n[:, 1], -1.0, 1.0))
    alpha = np.arctan2(n[:, 0], n[:, 2])
    bits = np.random.PCG64([seed, 0x5052_5401])  # what default_rng([seed, ...]) builds
    bits.advance(start)  # one 64-bit draw per uniform double
    gamma = np.random.Generator(bits).uniform(0, 2 * math.pi, len(n))
    return alpha, beta, gamma


def uniform_hemisphere_pattern(n: int, seed: int = 0) -> np.ndarray:
    """``n`` uniformly distributed unit directions (n, 3) about +Y, stratified.

    The diffuse baker's cosine pattern lifted to the uniform hemisphere by the
    equal-area map y' = y^2, (x, z) * sqrt(1 + y^2) (both are lifts of the same
    concentric-disk points, so the stratification carries over); each sample
    has weight 2 pi / n.

    Examples
    --------
    Uniform over the hemisphere: the mean of cos theta is 1/2.

    >>> import numpy as np
    >>> from prtkit.transfer.sampling import uniform_hemisphere_pattern
    >>> d = uniform_hemisphere_pattern(256)
    >>> bool(np.all(d[:, 1] >= 0)), bool(abs(d[:, 1].mean() - 0.5) < 0.01)
    (True, True)
    """
    d = hemisphere_pattern(n, seed)
    y = d[:, 1]
    s = np.sqrt(1.0 + y * y)
    out = np.stack([d[:, 0] * s, y * y, d[:, 2] * s], axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)
