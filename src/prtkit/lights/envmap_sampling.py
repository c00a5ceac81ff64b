"""Directions, exact solid angles and sampling of the two in-memory environment-map layouts, equirect
(H, W, 3) and cube (6, S, S, 3): the pixel conventions and the solid-angle formulas are in
:mod:`prtkit.lights.envmap`'s module docstring (and docs/environment-maps.md); :mod:`~prtkit.lights.envmap`
re-exports every name here.
"""

from __future__ import annotations

import math

import numpy as np

from ..wavelet.cube import FACE_NAMES, direction_to_face, face_directions, grid_solid_angles


def check_size(n, name):
    """``n`` as an int if it is a positive integer (not a bool), else ValueError naming ``name``.

    >>> check_size(4, "size")
    4
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{name}: expected a positive integer, got {n!r}")
    return int(n)


def equirect_directions(height: int, width: int | None = None) -> np.ndarray:
    """Unit directions (H, W, 3) at equirect pixel centres (W defaults to 2H).

    Examples
    --------
    The top row looks up, the bottom row down; the centre column looks along +X.

    >>> import numpy as np
    >>> from prtkit.lights import equirect_directions
    >>> d = equirect_directions(4)
    >>> d.shape, bool(np.all(d[0, :, 1] > 0)), bool(np.all(d[-1, :, 1] < 0))
    ((4, 8, 3), True, True)
    >>> bool(np.allclose(equirect_directions(1, 2)[0], [[0, 0, -1], [0, 0, 1]]))  # u = 1/4, 3/4: -Z, +Z
    True
    """
    h, w = check_size(height, "height"), check_size(2 * height if width is None else width, "width")
    theta = math.pi * (np.arange(h) + 0.5) / h
    alpha = 2.0 * math.pi * ((np.arange(w) + 0.5) / w - 0.5)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    return np.stack([st * np.cos(alpha)[None, :], np.broadcast_to(ct, (h, w)), st * np.sin(alpha)[None, :]], axis=-1)


def equirect_row_solid_angles(height: int, width: int | None = None) -> np.ndarray:
    """Exact solid angle (H,) of one pixel in each row: (cos theta0 - cos theta1) 2 pi / W.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import equirect_row_solid_angles
    >>> w = equirect_row_solid_angles(4)  # W = 8 pixels per row
    >>> w.shape, bool(np.isclose(8 * w.sum(), 4 * np.pi)), bool(np.isclose(w[0], w[-1]))
    ((4,), True, True)
    """
    h = check_size(height, "height")
    w = check_size(2 * h if width is None else width, "width")
    edges = np.cos(math.pi * np.arange(h + 1) / h)
    return (edges[:-1] - edges[1:]) * (2.0 * math.pi / w)


def direction_to_equirect(dirs) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) in [0, 1] for unit directions (..., 3); v = 0 at the top (+Y).

    Examples
    --------
    Up is v = 0, +X the centre column u = 1/2; each pixel centre maps back to itself.

    >>> import numpy as np
    >>> from prtkit.lights import direction_to_equirect, equirect_directions
    >>> u, v = direction_to_equirect([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    >>> u[1].item(), v.tolist()
    (0.5, [0.0, 0.5])
    >>> u, v = direction_to_equirect(equirect_directions(2))
    >>> bool(np.allclose(u * 4 - 0.5, np.arange(4))) and bool(np.allclose(v * 2 - 0.5, [[0], [1]]))
    True
    """
    d = np.asarray(dirs, dtype=float)
    u = np.mod(np.arctan2(d[..., 2], d[..., 0]) / (2.0 * math.pi) + 0.5, 1.0)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return u, v


def sample_equirect(pixels, dirs) -> np.ndarray:
    """Bilinear lookup of an equirect image (H, W, C) at directions (..., 3); wraps in azimuth.

    Examples
    --------
    At a pixel centre the lookup is that pixel's value.

    >>> import numpy as np
    >>> from prtkit.lights import equirect_directions, sample_equirect
    >>> img = np.arange(2 * 4 * 3, dtype=float).reshape(2, 4, 3)
    >>> bool(np.allclose(sample_equirect(img, equirect_directions(2)), img))
    True
    """
    img = np.asarray(pixels)
    h, w = img.shape[:2]
    u, v = direction_to_equirect(dirs)
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x).astype(np.int64)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 1)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0 %= w
    x1 = (x0 + 1) % w
    y1 = np.minimum(y0 + 1, h - 1)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bot = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return top * (1 - fy) + bot * fy


# ---------------------------------------------------------------------- cube


def cube_directions(size: int) -> np.ndarray:
    """Unit glTF directions (6, S, S, 3) at the texel centres of each face.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import cube_directions
    >>> d = cube_directions(1)[:, 0, 0]  # the six face centres, GL order +X -X +Y -Y +Z -Z
    >>> bool(np.allclose(d, [[-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]))  # x flipped
    True
    """
    s = check_size(size, "size")
    c = (np.arange(s) + 0.5) / s * 2.0 - 1.0
    a, b = np.meshgrid(c, c, indexing="xy")  # a along columns (s), b along rows (t)
    return np.stack([face_directions(f, a, b) for f in range(6)])


def cube_texel_solid_angles(size: int) -> np.ndarray:
    """Exact solid angle (S, S) of each texel of one face (the same for all six).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import cube_texel_solid_angles
    >>> w = cube_texel_solid_angles(8)
    >>> w.shape, bool(np.isclose(6 * w.sum(), 4 * np.pi))
    ((8, 8), True)
    """
    return grid_solid_angles(check_size(size, "size"))


def direction_to_cube(dirs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face, s, t) for unit directions (..., 3): face 0..5 as :data:`FACE_NAMES`, s, t in [0, 1].

    Examples
    --------
    >>> from prtkit.lights import direction_to_cube
    >>> face, s, t = direction_to_cube([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
    >>> face.tolist(), s.tolist(), t.tolist()  # -Y is face 3 (ny), +Z face 4 (pz), at their centres
    ([3, 4], [0.5, 0.5], [0.5, 0.5])
    """
    return direction_to_face(dirs)


def sample_cube(faces, dirs) -> np.ndarray:
    """Bilinear lookup inside the face each direction hits (edges clamped) of faces (6, S, S, C).

    Examples
    --------
    Each face constant: the lookup returns the face the direction hits.

    >>> import numpy as np
    >>> from prtkit.lights import sample_cube
    >>> faces = np.arange(6, dtype=float)[:, None, None, None] * np.ones((6, 2, 2, 1))
    >>> sample_cube(faces, [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.3, 0.2, -0.9]])[:, 0].tolist()
    [2.0, 0.0, 5.0]
    """
    f = np.asarray(faces)
    s = f.shape[1]
    face, u, v = direction_to_cube(dirs)
    x = np.clip(u * s - 0.5, 0.0, s - 1.0)
    y = np.clip(v * s - 0.5, 0.0, s - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), s - 1)
    y0 = np.minimum(np.floor(y).astype(np.int64), s - 1)
    x1, y1 = np.minimum(x0 + 1, s - 1), np.minimum(y0 + 1, s - 1)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    top = f[face, y0, x0] * (1 - fx) + f[face, y0, x1] * fx
    bot = f[face, y1, x0] * (1 - fx) + f[face, y1, x1] * fx
    return top * (1 - fy) + bot * fy


# Cross layouts: (column, row) cell of each face in units of S, and quarter turns (k for np.rot90).


__all__ = [
    "FACE_NAMES",
    "check_size",
    "cube_directions",
    "cube_texel_solid_angles",
    "direction_to_cube",
    "direction_to_equirect",
    "equirect_directions",
    "equirect_row_solid_angles",
    "sample_cube",
    "sample_equirect",
]
