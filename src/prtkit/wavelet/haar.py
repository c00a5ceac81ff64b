"""The 2D non-standard Haar transform per cube face (Ng, Ramamoorthi & Hanrahan 2003, section 4).

On an N x N face (N = 2^J) the non-standard decomposition (Stollnitz,
DeRose & Salesin, "Wavelets for computer graphics", 1995) alternates one
row step and one column step per level, recursing on the averages only.
With the orthonormal 1D step (x0 + x1)/sqrt 2, (x0 - x1)/sqrt 2, one level on
each 2x2 block (a b / c d) gives

    LL = (a + b + c + d)/2        LH = (a - b + c - d)/2   (left minus right)
    HL = (a + b - c - d)/2        HH = (a - b - c + d)/2   (top minus bottom)

stored in place (Mallat layout): after the level on the top-left m x m
block, its top-left m/2 x m/2 quadrant holds LL, the top-right LH, the
bottom-left HL, the bottom-right HH.  Coefficient [0, 0] ends as the
face's scaling coefficient sum(x) / N.  A detail coefficient in the
quadrant of size h (h = 1, 2, ..., N/2) is a wavelet of support
(N/h) x (N/h) texels with values +-h/N.  The transform is orthonormal
(W W^T = I), so it preserves dot products and is inverted by its transpose.

Cubature weights (Ng 2003 section 4): the relit radiance is the integral
B = int L(w) T(w) dw, approximated on the cube as sum_p L_p T_p where the
light texel L_p is the *mean* radiance over texel p (W sr^-1 m^-2) and the
transfer texel T_p is the *integral* over texel p of the transfer function
(it carries the solid angle Omega_p, so T is dimensionless).  Because the
transform is orthonormal, sum_p L_p T_p = sum_i Lhat_i That_i exactly: the
weights are applied once, in the pixel domain, and never again.

Arrays: any shape (..., N, N) (e.g. (6, N, N) or (V, C, 6, N, N)); the
transform acts on the last two axes, vectorised over everything before.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .cube import FloatArray, check_cube_size, face_solid_angles


def _check(x: npt.ArrayLike, name: str) -> tuple[FloatArray, int]:
    a = np.asarray(x)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        raise ValueError(f"{name}: expected shape (..., N, N) with square faces, got {a.shape}")
    n = check_cube_size(a.shape[-1], f"{name}: face size N")
    dt = a.dtype if a.dtype in (np.float32, np.float64) else np.float64
    return np.array(a, dtype=dt, copy=True), n


def forward_haar(faces: npt.ArrayLike) -> FloatArray:
    """Haar coefficients (..., N, N) of faces (..., N, N) (float32 stays float32, otherwise float64).

    Examples
    --------
    One 2 x 2 level: LL = (a + b + c + d) / 2 at [0, 0], then left-minus-right,
    top-minus-bottom and the diagonal; the transform keeps the L2 norm.

    >>> import numpy as np
    >>> from prtkit.wavelet import forward_haar
    >>> x = np.array([[1.0, 2.0], [3.0, 4.0]])
    >>> forward_haar(x).tolist()
    [[5.0, -1.0], [-2.0, 0.0]]
    >>> y = np.random.default_rng(0).normal(size=(6, 4, 4))
    >>> bool(np.isclose(np.linalg.norm(forward_haar(y)), np.linalg.norm(y)))
    True
    """
    x, n = _check(faces, "faces")
    m = n
    while m > 1:
        h = m // 2
        y = x[..., :m, :m].reshape(x.shape[:-2] + (h, 2, h, 2))
        a, b = y[..., :, 0, :, 0], y[..., :, 0, :, 1]
        c, d = y[..., :, 1, :, 0], y[..., :, 1, :, 1]
        s, t = a + b, a - b
        u, v = c + d, c - d
        ll, lh = 0.5 * (s + u), 0.5 * (t + v)
        hl, hh = 0.5 * (s - u), 0.5 * (t - v)
        x[..., :h, :h] = ll
        x[..., :h, h:m] = lh
        x[..., h:m, :h] = hl
        x[..., h:m, h:m] = hh
        m = h
    return x


def inverse_haar(coeffs: npt.ArrayLike) -> FloatArray:
    """Faces (..., N, N) from Haar coefficients (..., N, N): the exact inverse of :func:`forward_haar`.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import forward_haar, inverse_haar
    >>> x = np.random.default_rng(1).normal(size=(2, 8, 8))
    >>> bool(np.allclose(inverse_haar(forward_haar(x)), x))
    True
    >>> inverse_haar(np.array([[2.0, 0.0], [0.0, 0.0]])).tolist()  # only the scaling term: a constant
    [[1.0, 1.0], [1.0, 1.0]]
    """
    x, n = _check(coeffs, "coeffs")
    m = 2
    while m <= n:
        h = m // 2
        ll, lh = x[..., :h, :h].copy(), x[..., :h, h:m].copy()
        hl, hh = x[..., h:m, :h].copy(), x[..., h:m, h:m].copy()
        s, t = ll + hl, lh + hh  # = a + b, a - b (times 1)
        u, v = ll - hl, lh - hh  # = c + d, c - d
        y = np.empty(x.shape[:-2] + (h, 2, h, 2), dtype=x.dtype)
        y[..., :, 0, :, 0] = 0.5 * (s + t)
        y[..., :, 0, :, 1] = 0.5 * (s - t)
        y[..., :, 1, :, 0] = 0.5 * (u + v)
        y[..., :, 1, :, 1] = 0.5 * (u - v)
        x[..., :m, :m] = y.reshape(x.shape[:-2] + (m, m))
        m *= 2
    return x


def cube_to_wavelet(cube: npt.ArrayLike) -> FloatArray:
    """Flat Haar coefficients (..., 6 N^2) of a cube (..., 6, N, N), index f N^2 + row N + col.

    Examples
    --------
    A constant cube has only the six face scaling terms, sum(x) / N = N each.

    >>> import numpy as np
    >>> from prtkit.wavelet import cube_to_wavelet
    >>> w = cube_to_wavelet(np.ones((6, 4, 4)))
    >>> w.shape, np.nonzero(w)[0].tolist(), float(w[0])
    ((96,), [0, 16, 32, 48, 64, 80], 4.0)
    """
    c = np.asarray(cube)
    if c.ndim < 3 or c.shape[-3] != 6:
        raise ValueError(f"cube: expected shape (..., 6, N, N), got {c.shape}")
    w = forward_haar(c)
    return w.reshape(w.shape[:-3] + (-1,))


def wavelet_to_cube(coeffs: npt.ArrayLike, size: int) -> FloatArray:
    """Cube (..., 6, N, N) from flat Haar coefficients (..., 6 N^2).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import cube_to_wavelet, wavelet_to_cube
    >>> cube = np.random.default_rng(2).random((3, 6, 2, 2))  # (C, 6, N, N)
    >>> bool(np.allclose(wavelet_to_cube(cube_to_wavelet(cube), 2), cube))
    True
    """
    n = check_cube_size(size)
    c = np.asarray(coeffs)
    if c.ndim < 1 or c.shape[-1] != 6 * n * n:
        raise ValueError(f"coeffs: expected shape (..., {6 * n * n}) for cube size {n}, got {c.shape}")
    return inverse_haar(c.reshape(c.shape[:-1] + (6, n, n)))


def support_sizes(size: int) -> FloatArray:
    """Side (N, N), in texels, of the square support of each coefficient of a face (N for [0, 0]).

    Examples
    --------
    The scaling term and the coarsest details cover the whole face; finer ones halve.

    >>> from prtkit.wavelet import support_sizes
    >>> support_sizes(4).tolist()
    [[4.0, 4.0, 2.0, 2.0], [4.0, 4.0, 2.0, 2.0], [2.0, 2.0, 2.0, 2.0], [2.0, 2.0, 2.0, 2.0]]
    """
    n = check_cube_size(size)
    out = np.full((n, n), float(n))
    h = 1
    while h < n:
        out[:h, h : 2 * h] = out[h : 2 * h, : 2 * h] = n // h
        h *= 2
    return out


def support_solid_angles(size: int) -> FloatArray:
    """Solid angle (6, N, N) in sr of the support of every coefficient (for area-weighted selection).

    The support of the coefficient at quadrant position (i, j) of the level
    with quadrant size h is the (N/h) x (N/h) texel block (i, j); its
    exact solid angle is the sum of the texels' (a sum pyramid of
    :func:`prtkit.wavelet.cube.face_solid_angles`).

    Examples
    --------
    At N = 2 every coefficient's support is the whole face, 4 pi / 6 sr.

    >>> import numpy as np
    >>> from prtkit.wavelet import support_solid_angles
    >>> w = support_solid_angles(2)
    >>> w.shape, bool(np.allclose(w, 4 * np.pi / 6))
    ((6, 2, 2), True)
    """
    n = check_cube_size(size)
    omega = face_solid_angles(n)
    out = np.empty((n, n))
    out[0, 0] = omega.sum()
    h = 1
    while h < n:
        k = n // h
        block = omega.reshape(h, k, h, k).sum(axis=(1, 3))  # (h, h)
        out[:h, h : 2 * h] = block
        out[h : 2 * h, :h] = block
        out[h : 2 * h, h : 2 * h] = block
        h *= 2
    return np.broadcast_to(out, (6, n, n)).copy()


__all__ = [
    "forward_haar",
    "inverse_haar",
    "cube_to_wavelet",
    "wavelet_to_cube",
    "support_sizes",
    "support_solid_angles",
]
