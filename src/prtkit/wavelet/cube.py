"""The cube-map grid of the wavelet basis, in prtkit's frame (docs/environment-maps.md).

A wavelet cube has 6 faces of N x N texels, N a power of two, in the order
+X, -X, +Y, -Y, +Z, -Z of the OpenGL cube-map table (:data:`FACE_NAMES`),
each face with row 0 at its top.  Texel (row t, column s) of face f, with
face-plane coordinates a = 2(s + 1/2)/N - 1, b = 2(t + 1/2)/N - 1, has the GL
lookup vector g of the table below and looks along the glTF direction
d = (-g_x, g_y, g_z) / |g| (three.js ``flipEnvMap``):

    face 0 px: ( 1, -b, -a)    face 1 nx: (-1, -b,  a)
    face 2 py: ( a,  1,  b)    face 3 ny: ( a, -1, -b)
    face 4 pz: ( a, -b,  1)    face 5 nz: (-a, -b, -1)

Solid angles are exact: a rectangle with face-plane corners (x0, y0)-(x1, y1)
spans Omega = A(x0,y0) - A(x0,y1) - A(x1,y0) + A(x1,y1) sr with
A(x, y) = atan2(x y, sqrt(x^2 + y^2 + 1)), the integral of
dx dy / (1 + x^2 + y^2)^(3/2); all texels sum to 4 pi.

The same mapping is in :mod:`prtkit.lights.envmap` (``cube_directions``,
``cube_texel_solid_angles``, ``direction_to_cube``): it is repeated here,
not imported, because this package (layer 2) lies below ``prtkit.lights``
(layer 5).  tests/wavelet/test_wavelet_basis.py checks that the two agree.

Flat coefficient index: texel (f, t, s) is p = f N^2 + t N + s, so a cube
(..., 6, N, N) reshapes to (..., 6 N^2).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Face order (file-name stems) of a cube: the GL faces +X, -X, +Y, -Y, +Z, -Z.
FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")
#: Largest face size accepted (6 x 1024^2 coefficients).
MAX_CUBE_SIZE = 1024


def check_cube_size(size: object, name: str = "cube size") -> int:
    """``size`` as an int if it is a power of two in 1..MAX_CUBE_SIZE, else ValueError.

    Examples
    --------
    >>> from prtkit.wavelet import check_cube_size
    >>> check_cube_size(64)
    64
    >>> check_cube_size(48)
    Traceback (most recent call last):
    ...
    ValueError: cube size: must be a power of two between 1 and 1024, got 48
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer power of two, got {size!r}")
    n = int(size)
    if n < 1 or n > MAX_CUBE_SIZE or n & (n - 1):
        raise ValueError(f"{name}: must be a power of two between 1 and {MAX_CUBE_SIZE}, got {n}")
    return n


def check_sub(sub: object) -> int:
    """``sub`` (sub-texels per texel side of :func:`supersample`) as an int if it is a positive integer, else
    ValueError.

    >>> from prtkit.wavelet import check_sub
    >>> check_sub(4)
    4
    """
    if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 1:
        raise ValueError(f"sub: expected a positive integer, got {sub!r}")
    return int(sub)


def n_coefficients(size: int) -> int:
    """Number of texels (= Haar coefficients) of a cube: 6 N^2.

    Examples
    --------
    >>> from prtkit.wavelet import n_coefficients
    >>> n_coefficients(1), n_coefficients(32)
    (6, 6144)
    """
    return 6 * check_cube_size(size) ** 2


def face_gl_vectors(face: int, a: FloatArray, b: FloatArray) -> FloatArray:
    """Unnormalised GL lookup vectors (..., 3) of face ``face`` at face-plane coordinates a, b in [-1, 1].

    Examples
    --------
    The centre of face 0 (+X) looks along GL +X; face 2 (+Y) along +Y.

    >>> import numpy as np
    >>> from prtkit.wavelet import face_gl_vectors
    >>> zero = np.zeros(1)
    >>> face_gl_vectors(0, zero, zero).tolist() == [[1.0, 0.0, 0.0]], face_gl_vectors(2, zero, zero).tolist()
    (True, [[0.0, 1.0, 0.0]])
    """
    one = np.ones_like(a)
    table = (
        (one, -b, -a),
        (-one, -b, a),
        (a, one, b),
        (a, -one, -b),
        (a, -b, one),
        (-a, -b, -one),
    )
    return np.stack(table[face], axis=-1)


def face_directions(face: int, a: FloatArray, b: FloatArray) -> FloatArray:
    """Unit glTF directions (..., 3) of face ``face`` at face-plane coordinates a (columns), b (rows).

    Examples
    --------
    GL's +X face looks along glTF -X (the x flip); the +Y face looks up.

    >>> import numpy as np
    >>> from prtkit.wavelet import face_directions
    >>> zero = np.zeros(1)
    >>> bool(np.allclose(face_directions(0, zero, zero), [[-1, 0, 0]]))
    True
    >>> bool(np.allclose(face_directions(2, zero, zero), [[0, 1, 0]]))
    True
    >>> d = face_directions(4, np.array([1.0]), np.array([1.0]))  # a corner of +Z
    >>> bool(np.allclose(d, np.array([[-1, -1, 1]]) / np.sqrt(3)))
    True
    """
    g = face_gl_vectors(face, a, b)
    g[..., 0] = -g[..., 0]  # GL lookup vector -> glTF direction
    out: FloatArray = g / np.linalg.norm(g, axis=-1, keepdims=True)
    return out


def texel_centres(size: int) -> FloatArray:
    """Face-plane coordinates (N,) of the texel centres: 2 (i + 1/2) / N - 1.

    Examples
    --------
    >>> from prtkit.wavelet import texel_centres
    >>> texel_centres(4).tolist()
    [-0.75, -0.25, 0.25, 0.75]
    """
    n = check_cube_size(size)
    out: FloatArray = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    return out


def cube_directions(size: int) -> FloatArray:
    """Unit glTF directions (6, N, N, 3) at the texel centres.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import cube_directions
    >>> d = cube_directions(2)
    >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=-1), 1))
    ((6, 2, 2, 3), True)
    >>> bool(np.allclose(d.reshape(-1, 3).sum(0), 0))  # the cube is symmetric
    True
    """
    c = texel_centres(size)
    a, b = np.meshgrid(c, c, indexing="xy")  # a along columns, b along rows
    return np.stack([face_directions(f, a, b) for f in range(6)])


def _rect_area(x: FloatArray, y: FloatArray) -> FloatArray:
    out: FloatArray = np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))
    return out


def grid_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (S, S) in sr of each texel of an S x S cube face, any S >= 1 (also for cube maps
    that are not wavelet cubes): the rectangle areas of the unit cube's face seen from its centre.

    Examples
    --------
    The texels of one face cover a sixth of the sphere, for any face size.

    >>> import numpy as np
    >>> from prtkit.wavelet import grid_solid_angles
    >>> w = grid_solid_angles(3)
    >>> w.shape, bool(np.isclose(w.sum(), 4 * np.pi / 6)), bool(w[1, 1] > w[0, 0])  # the centre texel is largest
    ((3, 3), True, True)
    """
    e = np.arange(size + 1) / size * 2.0 - 1.0
    x, y = np.meshgrid(e, e, indexing="xy")
    area = _rect_area(x, y)
    out: FloatArray = area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]
    return out


def face_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (N, N) in sr of each texel of one face (the same on all six).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import face_solid_angles
    >>> bool(np.isclose(face_solid_angles(1)[0, 0], 2 * np.pi / 3))
    True
    """
    return grid_solid_angles(check_cube_size(size))


def texel_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (6, N, N) in sr of every texel; the sum is 4 pi.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import texel_solid_angles
    >>> w = texel_solid_angles(4)
    >>> w.shape, bool(np.isclose(w.sum(), 4 * np.pi))
    ((6, 4, 4), True)
    """
    return np.broadcast_to(face_solid_angles(size), (6,) + (check_cube_size(size),) * 2).copy()


def direction_to_face(dirs: npt.ArrayLike) -> tuple[IntArray, FloatArray, FloatArray]:
    """(face, s, t) of unit directions (..., 3): face 0..5 as :data:`FACE_NAMES`, s (columns) and t (rows)
    in [0, 1] on that face; the cube-map lookup of OpenGL in prtkit's frame (docs/environment-maps.md).

    Examples
    --------
    Up (+Y) is face 2 (py), glTF -X is face 0 (px, GL +X), each at the face centre.

    >>> from prtkit.wavelet import direction_to_face
    >>> f, s, t = direction_to_face([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    >>> f.tolist(), s.tolist(), t.tolist()
    ([2, 0, 1], [0.5, 0.5, 0.5], [0.5, 0.5, 0.5])
    """
    d = np.asarray(dirs, dtype=np.float64)
    if d.shape[-1:] != (3,):
        raise ValueError(f"dirs: expected shape (..., 3), got {d.shape}")
    gx, gy, gz = -d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = np.abs(gx), np.abs(gy), np.abs(gz)
    face = np.where(
        (ax >= ay) & (ax >= az),
        np.where(gx > 0, 0, 1),
        np.where(ay >= az, np.where(gy > 0, 2, 3), np.where(gz > 0, 4, 5)),
    )
    sc = np.select([face == 0, face == 1, face == 4, face == 5], [-gz, gz, gx, -gx], gx)
    tc = np.select([face == 2, face == 3], [gz, -gz], -gy)
    ma = np.select([face < 2, face < 4], [ax, ay], az)
    ma = np.where(ma == 0, 1.0, ma)
    s: FloatArray = 0.5 * (sc / ma + 1.0)
    t: FloatArray = 0.5 * (tc / ma + 1.0)
    return face.astype(np.int64), s, t


def direction_to_texel(dirs: npt.ArrayLike, size: int) -> tuple[IntArray, IntArray, IntArray]:
    """(face, row, column) int arrays (...) of the texel each direction (..., 3) falls in.

    Examples
    --------
    Each texel centre direction falls back in its own texel.

    >>> import numpy as np
    >>> from prtkit.wavelet import cube_directions, direction_to_texel
    >>> f, r, c = direction_to_texel(cube_directions(4), 4)
    >>> F, R, C = np.meshgrid(np.arange(6), np.arange(4), np.arange(4), indexing="ij")
    >>> bool((f == F).all() and (r == R).all() and (c == C).all())
    True
    """
    n = check_cube_size(size)
    face, s, t = direction_to_face(dirs)
    col = np.clip(np.floor(s * n), 0, n - 1).astype(np.int64)
    row = np.clip(np.floor(t * n), 0, n - 1).astype(np.int64)
    return face, row, col


def texel_index(face: IntArray, row: IntArray, col: IntArray, size: int) -> IntArray:
    """Flat texel index p = f N^2 + t N + s.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import texel_index
    >>> int(texel_index(np.int64(5), np.int64(3), np.int64(3), 4))  # the last of 6 x 4 x 4
    95
    """
    n = check_cube_size(size)
    out: IntArray = (face * n + row) * n + col
    return out


def supersample(size: int, sub: int) -> tuple[FloatArray, FloatArray]:
    """Sub-texel directions (6, N, N, sub*sub, 3) and their exact solid angles (6, N, N, sub*sub).

    Each texel is cut into sub x sub equal face-plane rectangles; the
    directions are their centres, the weights their exact solid angles, so a
    texel integral of f is approximated by sum_j f(d_j) Omega_j (midpoint
    rule, error O((N sub)^-2) for smooth f) and the weights of one texel sum
    exactly to its solid angle.

    Examples
    --------
    The sub-texel weights of a texel sum to its exact solid angle.

    >>> import numpy as np
    >>> from prtkit.wavelet import supersample, texel_solid_angles
    >>> d, w = supersample(2, 3)
    >>> d.shape, w.shape
    ((6, 2, 2, 9, 3), (6, 2, 2, 9))
    >>> bool(np.allclose(w.sum(-1), texel_solid_angles(2)))
    True
    """
    n = check_cube_size(size)
    m = n * check_sub(sub)
    c = (np.arange(m) + 0.5) / m * 2.0 - 1.0
    a, b = np.meshgrid(c, c, indexing="xy")
    d = np.stack([face_directions(f, a, b) for f in range(6)])  # (6, m, m, 3)
    e = np.arange(m + 1) / m * 2.0 - 1.0
    x, y = np.meshgrid(e, e, indexing="xy")
    area = _rect_area(x, y)
    w = area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]  # (m, m)
    d = d.reshape(6, n, sub, n, sub, 3).transpose(0, 1, 3, 2, 4, 5).reshape(6, n, n, sub * sub, 3)
    w6 = np.broadcast_to(w, (6, m, m)).reshape(6, n, sub, n, sub).transpose(0, 1, 3, 2, 4).reshape(6, n, n, sub * sub)
    return d, np.ascontiguousarray(w6)


__all__ = [
    "FACE_NAMES",
    "MAX_CUBE_SIZE",
    "check_cube_size",
    "check_sub",
    "n_coefficients",
    "face_gl_vectors",
    "face_directions",
    "texel_centres",
    "cube_directions",
    "face_solid_angles",
    "texel_solid_angles",
    "direction_to_texel",
    "texel_index",
    "supersample",
]
