"""Environment-map layouts: direction <-> pixel mappings, exact texel solid angles, loading.

Two layouts are held in memory (an :class:`Environment`):

* ``"equirect"``: pixels (H, W, 3) with W = 2H, the three.js / Poly Haven
  lat-long map.  Pixel (row j, column i) has its centre at
  u = (i + 0.5) / W, v = (j + 0.5) / H (v from the top) and looks along

      theta = pi v           (polar angle from +Y, so the top row is "up")
      alpha = 2 pi (u - 1/2) (= atan2(z, x); the centre column looks along +X)
      d = (sin theta cos alpha, cos theta, sin theta sin alpha)

  which is three.js's ``equirectUv`` (u = atan(z, x) / 2pi + 1/2,
  v_up = asin(y) / pi + 1/2) with the image's top row at v_up = 1, and
  Blender's world mapping under the glTF exporter's axis change.

* ``"cube"``: faces (6, S, S, 3) in the order +X, -X, +Y, -Y, +Z, -Z of the
  OpenGL cube-map table (file names px, nx, py, ny, pz, nz), each face with
  row 0 at its top (t = 0).  A glTF direction d is looked up in the GL table
  at g = (-dx, dy, dz), exactly as three.js samples a ``CubeTexture``
  (``flipEnvMap = -1``): a set of faces that looks right as a three.js
  background looks right here, every face is seen un-mirrored from inside,
  and the face *named* px covers glTF -X.

Cross images (one file) are cut into faces: a horizontal cross is 4S x 3S
with +Y above +Z and the middle row -X, +Z, +X, -Z; a vertical cross is
3S x 4S with +Y, then -X +Z +X, then -Y, then -Z turned by 180 degrees.
docs/environment-maps.md has the pictures.

Solid angles are exact: an equirect pixel in the band theta0..theta1 spans
(cos theta0 - cos theta1) 2pi / W sr; a cube texel with face-plane corners
(x0, y0)-(x1, y1) spans A(x0,y0) - A(x0,y1) - A(x1,y0) + A(x1,y1) with
A(x, y) = atan2(x y, sqrt(x^2 + y^2 + 1)) (the area of a projected
rectangle; e.g. Driscoll, "Cubemap texel solid angle", 2012).  Both sum to
4 pi to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.images import IMAGE_EXTS, Image, check_image_header, read_image
from ..limits import check_limit
from ..wavelet.cube import FACE_NAMES
from .envmap_sampling import (
    cube_directions,
    cube_texel_solid_angles,
    direction_to_cube,
    direction_to_equirect,
    equirect_directions,
    equirect_row_solid_angles,
    sample_cube,
    sample_equirect,
)
from .params import LAYOUTS

#: Face order (and file-name stems) of a cube: the GL faces +X, -X, +Y, -Y, +Z, -Z.
_FACE_ALIASES = {
    "px": ("px", "posx", "right", "+x"),
    "nx": ("nx", "negx", "left", "-x"),
    "py": ("py", "posy", "top", "up", "+y"),
    "ny": ("ny", "negy", "bottom", "down", "-y"),
    "pz": ("pz", "posz", "front", "+z"),
    "nz": ("nz", "negz", "back", "-z"),
}


@dataclass(frozen=True)
class Environment:
    """An environment map of radiance in one of the two in-memory layouts.

    ``pixels``: (H, 2H, 3) for ``layout == "equirect"``, (6, S, S, 3) for
    ``"cube"``; linear RGB, float32 as read from files (float64 arrays given
    to :meth:`from_array` are kept).  ``source`` names the file(s) it came
    from, ``n_clamped`` counts negative values clamped on reading.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import Environment
    >>> Environment.from_array(np.ones((4, 8, 3))).layout, Environment.from_array(np.ones((6, 2, 2, 3))).layout
    ('equirect', 'cube')
    >>> Environment("equirect", np.ones((4, 4, 3)))
    Traceback (most recent call last):
    ...
    ValueError: equirect pixels: expected shape (H, 2H, 3), got (4, 4, 3)
    """

    layout: str
    pixels: np.ndarray
    source: str = ""
    n_clamped: int = 0

    def __post_init__(self):
        p = self.pixels
        if self.layout == "equirect":
            if p.ndim != 3 or p.shape[2] != 3 or p.shape[1] != 2 * p.shape[0] or p.shape[0] < 1:
                raise ValueError(f"equirect pixels: expected shape (H, 2H, 3), got {p.shape}")
        elif self.layout == "cube":
            if p.ndim != 4 or p.shape[0] != 6 or p.shape[3] != 3 or p.shape[1] != p.shape[2] or p.shape[1] < 1:
                raise ValueError(f"cube pixels: expected shape (6, S, S, 3), got {p.shape}")
        else:
            raise ValueError(f"layout: expected 'equirect' or 'cube', got {self.layout!r}")

    @classmethod
    def from_array(cls, pixels, source: str = "") -> Environment:
        """Wrap an array: (H, 2H, 3) is equirect, (6, S, S, 3) is a cube.

        >>> [Environment.from_array(a).layout for a in (np.ones((4, 8, 3), np.uint8), np.ones((6, 2, 2, 3)))]
        ['equirect', 'cube']
        >>> Environment.from_array(np.full((4, 8, 3), np.nan))
        Traceback (most recent call last):
        ValueError: pixels: contains NaN or Inf
        """
        a = np.asarray(pixels)
        if a.dtype not in (np.float32, np.float64):
            a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise ValueError("pixels: contains NaN or Inf")
        layout = "cube" if a.ndim == 4 else "equirect"
        return cls(layout, np.ascontiguousarray(a), source)


# ------------------------------------------------------------------ equirect


_CROSS_CELLS = {
    "cross-h": ((4, 3), {0: (2, 1, 0), 1: (0, 1, 0), 2: (1, 0, 0), 3: (1, 2, 0), 4: (1, 1, 0), 5: (3, 1, 0)}),
    "cross-v": ((3, 4), {0: (2, 1, 0), 1: (0, 1, 0), 2: (1, 0, 0), 3: (1, 2, 0), 4: (1, 1, 0), 5: (1, 3, 2)}),
}


def cross_to_faces(pixels, kind: str) -> np.ndarray:
    """Cut a cross image into faces (6, S, S, C); ``kind`` is "cross-h" (4:3) or "cross-v" (3:4).

    Examples
    --------
    A 4:3 horizontal cross of face size 2: face 2 (+Y) sits above +Z, in cell (column 1, row 0).

    >>> import numpy as np
    >>> from prtkit.lights.envmap import cross_to_faces
    >>> img = np.zeros((6, 8, 3))
    >>> img[0:2, 2:4] = 1.0
    >>> faces = cross_to_faces(img, "cross-h")
    >>> faces.shape, [float(faces[f].mean()) for f in range(6)]
    ((6, 2, 2, 3), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    """
    img = np.asarray(pixels)
    (cw, ch), cells = _CROSS_CELLS[kind]
    h, w = img.shape[:2]
    if w * ch != h * cw or w % cw:
        raise ValueError(f"{kind}: image is {w} x {h}, expected {cw}:{ch} with a whole face size")
    s = w // cw
    faces = np.empty((6, s, s) + img.shape[2:], dtype=img.dtype)
    for f, (c, r, k) in cells.items():
        faces[f] = np.rot90(img[r * s : (r + 1) * s, c * s : (c + 1) * s], k)
    return faces


def faces_to_cross(faces, kind: str, fill: float = 0.0) -> np.ndarray:
    """Inverse of :func:`cross_to_faces`; unused cells are ``fill``.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights.envmap import cross_to_faces, faces_to_cross
    >>> faces = np.random.default_rng(0).random((6, 2, 2, 3))
    >>> img = faces_to_cross(faces, "cross-v")
    >>> img.shape, bool(np.array_equal(cross_to_faces(img, "cross-v"), faces))
    ((8, 6, 3), True)
    """
    f = np.asarray(faces)
    (cw, ch), cells = _CROSS_CELLS[kind]
    s = f.shape[1]
    img = np.full((ch * s, cw * s) + f.shape[3:], fill, dtype=f.dtype)
    for i, (c, r, k) in cells.items():
        img[r * s : (r + 1) * s, c * s : (c + 1) * s] = np.rot90(f[i], -k)
    return img


# ------------------------------------------------------------------ resampling


def to_equirect(env: Environment, height: int) -> np.ndarray:
    """Resample an environment (bilinear) to an equirect image (height, 2 height, 3) float32.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import Environment, to_equirect
    >>> eq = to_equirect(Environment.from_array(np.full((6, 4, 4, 3), 0.5)), 4)
    >>> eq.shape, eq.dtype, bool(np.allclose(eq, 0.5))
    ((4, 8, 3), dtype('float32'), True)
    """
    d = equirect_directions(height)
    if env.layout == "equirect" and env.pixels.shape[0] == height:
        return env.pixels
    src = sample_equirect if env.layout == "equirect" else sample_cube
    return src(env.pixels, d).astype(np.float32)


def to_cube(env: Environment, size: int) -> np.ndarray:
    """Resample an environment (bilinear) to cube faces (6, size, size, 3) float32.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import Environment, to_cube
    >>> faces = to_cube(Environment.from_array(np.full((8, 16, 3), 2.0)), 4)
    >>> faces.shape, bool(np.allclose(faces, 2.0))
    ((6, 4, 4, 3), True)
    """
    d = cube_directions(size)
    if env.layout == "cube" and env.pixels.shape[1] == size:
        return env.pixels
    src = sample_equirect if env.layout == "equirect" else sample_cube
    return src(env.pixels, d).astype(np.float32)


# -------------------------------------------------------------------- loading


def _face_paths(path) -> list[Path] | None:
    """Six face files for ``path`` if it names a cube set, else None."""
    if isinstance(path, (list, tuple)):
        if len(path) != 6:
            raise InputError(
                ", ".join(map(str, path)) or "(no files)",
                f"a cube needs 6 face files ({', '.join(FACE_NAMES)}), got {len(path)}",
            )
        return [Path(p) for p in path]
    s = str(path)
    if "{face}" in s:
        return [Path(s.replace("{face}", n)) for n in FACE_NAMES]
    p = Path(s)
    if p.is_dir():
        found = []
        files = {f.stem.lower(): f for f in sorted(p.iterdir()) if f.is_file() and f.suffix.lower() in IMAGE_EXTS}
        for n in FACE_NAMES:
            hit = next((files[a] for a in _FACE_ALIASES[n] if a in files), None)
            if hit is None:
                raise InputError(
                    p, f"directory has no cube face {n} (expected files named {'/'.join(_FACE_ALIASES[n][:3])}.<ext>)"
                )
            found.append(hit)
        return found
    return None


def load_environment(path, layout: str = "auto") -> Environment:
    """Read an environment map from disk.

    ``path``: one image file (equirect or cross), a directory holding six
    face images (px/nx/py/ny/pz/nz or posx/negx/...), a string with
    ``{face}`` in it, or a list of six face files in :data:`FACE_NAMES`
    order.  ``layout``: "auto" (from the aspect ratio: 2:1 equirect, 4:3
    horizontal cross, 3:4 vertical cross), "equirect", "cross-h", "cross-v"
    or "faces".  Any mismatch is an :class:`InputError` naming the file.

    Every file's header is checked (size limits, aspect ratio, square and
    equal faces) before any pixels are decoded.  NaN or Inf pixels are
    refused, not clamped (a map with them has no meaningful projection);
    negative values are clamped to 0 and counted (``n_clamped``).

    Examples
    --------
    A 2:1 image is read as an equirect map.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.images import write_image
    >>> from prtkit.lights import load_environment
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "sky.hdr")
    ...     write_image(path, np.full((4, 8, 3), 0.5, np.float32))
    ...     env = load_environment(path)
    >>> env.layout, env.pixels.shape, float(env.pixels[0, 0, 0])
    ('equirect', (4, 8, 3), 0.5)
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout: expected one of {', '.join(LAYOUTS)}, got {layout!r}")
    faces = _face_paths(path)
    if faces is not None:
        if layout not in ("auto", "faces"):
            raise InputError(path, f"six face files given but layout is {layout!r}")
        return _load_faces(faces)
    if layout == "faces":
        raise InputError(path, "layout 'faces' needs a directory, a '{face}' pattern or six files")
    if Path(path).is_file():  # the aspect ratio from the header, before decoding (read_image says why otherwise)
        hd = check_image_header(path)
        _pick_layout(path, layout, hd.width, hd.height)
    img = read_image(path)
    layout = _pick_layout(path, layout, img.width, img.height)
    if layout == "equirect":
        return Environment("equirect", img.pixels, str(path), img.n_clamped)
    return Environment("cube", np.ascontiguousarray(cross_to_faces(img.pixels, layout)), str(path), img.n_clamped)


def _pick_layout(path, layout: str, w: int, h: int) -> str:
    """The layout of a w x h image (``layout`` "auto" or one asked for); InputError when it does not fit."""
    shape = f"{w} x {h}"
    if layout == "auto":
        if w == 2 * h:
            layout = "equirect"
        elif 3 * w == 4 * h and w % 4 == 0:
            layout = "cross-h"
        elif 4 * w == 3 * h and w % 3 == 0:
            layout = "cross-v"
        else:
            raise InputError(
                path,
                f"image is {shape}, which fits no environment layout (equirect needs "
                f"2:1, a horizontal cross 4:3, a vertical cross 3:4)",
            )
    if layout == "equirect":
        if w != 2 * h:
            raise InputError(path, f"image is {shape}; an equirect map needs width = 2 x height")
        return layout
    cw, ch = _CROSS_CELLS[layout][0]
    if w * ch != h * cw or w % cw:
        raise InputError(path, f"image is {shape}; a {layout} cubemap needs {cw}:{ch} with a whole face size")
    return layout


def _load_faces(paths: list[Path]) -> Environment:
    heads = [check_image_header(p) for p in paths if p.is_file()]
    if len(heads) == 6:  # all six headers agree before any face is decoded
        _check_faces(paths, [hd.width for hd in heads], [hd.height for hd in heads])
        s = heads[0].width
        check_limit("array_bytes", 6 * s * s * 12, f"a cube of six {s} x {s} faces", paths[0])
    imgs: list[Image] = [read_image(p) for p in paths]  # says why for a missing or special file
    _check_faces(paths, [im.width for im in imgs], [im.height for im in imgs])
    px = np.stack([im.pixels for im in imgs])
    return Environment("cube", px, ", ".join(str(p) for p in paths), sum(im.n_clamped for im in imgs))


def _check_faces(paths: list[Path], widths: list[int], heights: list[int]) -> None:
    for i, (name, p) in enumerate(zip(FACE_NAMES, paths)):
        w, h = widths[i], heights[i]
        if h != w:
            raise InputError(p, f"cube face {name} is {w} x {h}, faces must be square")
        if h != heights[0]:
            raise InputError(
                p,
                f"cube face {name} is {w} x {h} but face {FACE_NAMES[0]} ({paths[0]}) is "
                f"{widths[0]} x {heights[0]}; all faces must be the same size",
            )


__all__ = [
    "Environment",
    "LAYOUTS",
    "FACE_NAMES",
    "equirect_directions",
    "equirect_row_solid_angles",
    "direction_to_equirect",
    "sample_equirect",
    "cube_directions",
    "cube_texel_solid_angles",
    "direction_to_cube",
    "sample_cube",
    "cross_to_faces",
    "faces_to_cross",
    "to_equirect",
    "to_cube",
    "load_environment",
]
