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
    """``size`` as an int if it is a power of two in 1..MAX_CUBE_SIZE, else ValueError."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer power of two, got {size!r}")
    n = int(size)
    if n < 1 or n > MAX_CUBE_SIZE or n & (n - 1):
        raise ValueError(f"{name}: must be a power of two between 1 and {MAX_CUBE_SIZE}, got {n}")
    return n


def n_coefficients(size: int) -> int:
    """Number of texels (= Haar coefficients) of a cube: 6 N^2."""
    return 6 * check_cube_size(size) ** 2


def face_gl_vectors(face: int, a: FloatArray, b: FloatArray) -> FloatArray:
    """Unnormalised GL lookup vectors (..., 3) of face ``face`` at face-plane coordinates a, b in [-1, 1]."""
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
    """Unit glTF directions (..., 3) of face ``face`` at face-plane coordinates a (columns), b (rows)."""
    g = face_gl_vectors(face, a, b)
    g[..., 0] = -g[..., 0]  # GL lookup vector -> glTF direction
    out: FloatArray = g / np.linalg.norm(g, axis=-1, keepdims=True)
    return out


def texel_centres(size: int) -> FloatArray:
    """Face-plane coordinates (N,) of the texel centres: 2 (i + 1/2) / N - 1."""
    n = check_cube_size(size)
    out: FloatArray = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    return out


def cube_directions(size: int) -> FloatArray:
    """Unit glTF directions (6, N, N, 3) at the texel centres."""
    c = texel_centres(size)
    a, b = np.meshgrid(c, c, indexing="xy")  # a along columns, b along rows
    return np.stack([face_directions(f, a, b) for f in range(6)])


def _rect_area(x: FloatArray, y: FloatArray) -> FloatArray:
    out: FloatArray = np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))
    return out


def grid_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (S, S) in sr of each texel of an S x S cube face, any S >= 1 (also for cube maps
    that are not wavelet cubes): the rectangle areas of the unit cube's face seen from its centre."""
    e = np.arange(size + 1) / size * 2.0 - 1.0
    x, y = np.meshgrid(e, e, indexing="xy")
    area = _rect_area(x, y)
    out: FloatArray = area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]
    return out


def face_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (N, N) in sr of each texel of one face (the same on all six)."""
    return grid_solid_angles(check_cube_size(size))


def texel_solid_angles(size: int) -> FloatArray:
    """Exact solid angle (6, N, N) in sr of every texel; the sum is 4 pi."""
    return np.broadcast_to(face_solid_angles(size), (6,) + (check_cube_size(size),) * 2).copy()


def direction_to_face(dirs: npt.ArrayLike) -> tuple[IntArray, FloatArray, FloatArray]:
    """(face, s, t) of unit directions (..., 3): face 0..5 as :data:`FACE_NAMES`, s (columns) and t (rows)
    in [0, 1] on that face; the cube-map lookup of OpenGL in prtkit's frame (docs/environment-maps.md)."""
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
    """(face, row, column) int arrays (...) of the texel each direction (..., 3) falls in."""
    n = check_cube_size(size)
    face, s, t = direction_to_face(dirs)
    col = np.clip(np.floor(s * n), 0, n - 1).astype(np.int64)
    row = np.clip(np.floor(t * n), 0, n - 1).astype(np.int64)
    return face, row, col


def texel_index(face: IntArray, row: IntArray, col: IntArray, size: int) -> IntArray:
    """Flat texel index p = f N^2 + t N + s."""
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
    """
    n = check_cube_size(size)
    if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 1:
        raise ValueError(f"sub: expected a positive integer, got {sub!r}")
    m = n * int(sub)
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
