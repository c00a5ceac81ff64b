"""The hemisphere grid of hemispherical rasterisation (Kautz, Lehtinen & Aila 2004): cells, SH tables, edge LUT.

The hemisphere about a vertex's normal (local +Y) is mapped to a square of
``size`` x ``size`` cells: Shirley & Chiu's concentric map carries the square
to the unit disk, and the Lambert equal-area lift carries the disk point
(x, z) at radius r to the direction (x s, 1 - r**2, z s), s = sqrt(2 - r**2).
Both maps preserve area, so every cell covers the same solid angle
2 pi / size**2.  Cell c = i * size + j (i along the square's first axis) is
bit c % 64 of word c // 64 of a mask.

Two tables are precomputed once per grid (the paper's section 4):

* ``sh_table`` (size**2, order**2): the integral over each cell of
  Y_k(w) max(w.n, 0) / pi, by 8 x 8 equal-area samples, so the
  diffuse transfer of a vertex is the sum of the rows of its unblocked cells;
* ``lut`` (lut_size**2, words): for each quantised plane normal m (an
  octahedral map of the sphere, lut_size x lut_size bins) the mask of the
  cells with w.m >= 0.  A triangle seen from the vertex is a spherical
  triangle whose edges are great-circle arcs, i.e. the intersection of three
  half-spaces through the origin, so its mask is the AND of three LUT rows.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..sh import eval_basis

#: Grid sizes (cells per side); size**2 must fill whole 64-bit words.
GRID_SIZES = (8, 16, 32, 64)
DEFAULT_GRID = 32
#: Octahedral bins per side of the edge-plane LUT: 128 quantises a plane normal to about 1 degree.
DEFAULT_LUT = 128
LUT_SIZES = (32, 64, 128, 256)


def concentric_hemisphere(u, v) -> np.ndarray:
    """Directions (..., 3) about +Y for square coordinates u, v in [0, 1]: concentric disk, equal-area lift.

    Examples
    --------
    >>> concentric_hemisphere(np.array(0.5), np.array(0.5)).tolist()  # the square's centre is the normal
    [0.0, 1.0, 0.0]
    >>> bool(np.allclose(np.linalg.norm(concentric_hemisphere(np.random.rand(5), np.random.rand(5)), axis=-1), 1))
    True
    """
    a = 2.0 * np.asarray(u, np.float64) - 1.0
    b = 2.0 * np.asarray(v, np.float64) - 1.0
    first = np.abs(a) > np.abs(b)
    safe_a = np.where(a == 0, 1.0, a)
    safe_b = np.where(b == 0, 1.0, b)
    r = np.where(first, a, b)
    phi = np.where(first, 0.25 * np.pi * b / safe_a, 0.5 * np.pi - 0.25 * np.pi * a / safe_b)
    x, z = r * np.cos(phi), r * np.sin(phi)
    r2 = x * x + z * z
    s = np.sqrt(np.maximum(2.0 - r2, 0.0))
    return np.stack([x * s, 1.0 - r2, z * s], axis=-1)


def octa_bin(m, lut_size: int) -> np.ndarray:
    """The octahedral bin (int, ...) of unit vectors m (..., 3), as the rasteriser quantises an edge plane.

    Examples
    --------
    >>> octa_bin(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]), 4).tolist()  # the two poles
    [10, 15]
    """
    m = np.asarray(m, np.float64)
    p = m / np.maximum(np.abs(m).sum(-1, keepdims=True), 1e-300)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    fx = np.where(z < 0, (1.0 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(z < 0, (1.0 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    i = np.minimum((0.5 * (fx + 1.0) * lut_size).astype(np.int64), lut_size - 1)
    j = np.minimum((0.5 * (fy + 1.0) * lut_size).astype(np.int64), lut_size - 1)
    return i * lut_size + j


def octa_centres(lut_size: int) -> np.ndarray:
    """Unit normals (lut_size**2, 3) at the centres of the octahedral bins (row = :func:`octa_bin`)."""
    t = (np.arange(lut_size) + 0.5) / lut_size * 2.0 - 1.0
    fx, fy = np.meshgrid(t, t, indexing="ij")
    fz = 1.0 - np.abs(fx) - np.abs(fy)
    under = fz < 0
    x = np.where(under, (1.0 - np.abs(fy)) * np.sign(fx), fx)
    y = np.where(under, (1.0 - np.abs(fx)) * np.sign(fy), fy)
    m = np.stack([x, y, fz], -1).reshape(-1, 3)
    return m / np.linalg.norm(m, axis=1, keepdims=True)


def pack_bits(bits: np.ndarray) -> np.ndarray:
    """Bool (..., size**2) -> uint64 words (..., size**2 // 64), cell c at bit c % 64 of word c // 64."""
    b = np.asarray(bits, bool)
    words = b.shape[-1] // 64
    w = b.reshape(*b.shape[:-1], words, 64).astype(np.uint64)
    return np.bitwise_or.reduce(w << np.arange(64, dtype=np.uint64), axis=-1)


def unpack_bits(masks: np.ndarray) -> np.ndarray:
    """uint64 words (..., W) -> bool (..., 64 W), the inverse of :func:`pack_bits`.

    Examples
    --------
    >>> bits = np.zeros(128, bool); bits[[0, 65, 127]] = True
    >>> np.flatnonzero(unpack_bits(pack_bits(bits))).tolist()
    [0, 65, 127]
    """
    m = np.asarray(masks, np.uint64)
    b = (m[..., None] >> np.arange(64, dtype=np.uint64)) & np.uint64(1)
    return b.reshape(*m.shape[:-1], -1).astype(bool)


@dataclass(frozen=True)
class HemiGrid:
    """A hemisphere grid: ``directions`` (size**2, 3) cell centres about +Y, ``sh_table`` (size**2, order**2)
    per-cell integrals of Y_k cos / pi, ``lut`` (lut_size**2, words) uint64 half-space masks."""

    size: int
    order: int
    lut_size: int
    directions: np.ndarray
    sh_table: np.ndarray
    lut: np.ndarray

    @property
    def words(self) -> int:
        """64-bit words per mask."""
        return self.size * self.size // 64


def _check(name: str, value, allowed) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) not in allowed:
        raise ParameterError(name, f"expected one of {', '.join(map(str, allowed))}, got {value!r}")
    return int(value)


@functools.lru_cache(maxsize=8)
def hemi_grid(size: int = DEFAULT_GRID, order: int = 3, lut_size: int = DEFAULT_LUT, sub: int = 8) -> HemiGrid:
    """The grid and its tables (cached): ``size`` cells per side, SH ``order`` 1..8, ``lut_size`` LUT bins.

    Examples
    --------
    The unblocked sum of the SH table is the closed-form unshadowed transfer A_l Y_k(+Y) / pi:

    >>> g = hemi_grid(16, order=2)
    >>> g.directions.shape, g.sh_table.shape, g.lut.shape
    ((256, 3), (256, 4), (16384, 4))
    >>> (np.round(g.sh_table.sum(0), 3) + 0.0).tolist()
    [0.282, 0.0, 0.326, 0.0]
    """
    size = _check("size", size, GRID_SIZES)
    lut_size = _check("lut_size", lut_size, LUT_SIZES)
    order = _check("order", order, range(1, 9))
    c = (np.arange(size) + 0.5) / size
    ci, cj = np.meshgrid(c, c, indexing="ij")
    dirs = concentric_hemisphere(ci, cj).reshape(-1, 3)
    s = (np.arange(size * sub) + 0.5) / (size * sub)
    si, sj = np.meshgrid(s, s, indexing="ij")
    fine = concentric_hemisphere(si, sj)  # (size*sub, size*sub, 3): sub x sub samples per cell
    w = eval_basis(fine.reshape(-1, 3), order) * np.maximum(fine.reshape(-1, 3)[:, 1:2], 0.0)
    w = w.reshape(size, sub, size, sub, -1).sum((1, 3)).reshape(size * size, -1)
    table = w * (2.0 * np.pi / (size * size * sub * sub)) / np.pi
    lut = pack_bits(octa_centres(lut_size) @ dirs.T >= 0.0)
    for a in (dirs, table, lut):
        a.setflags(write=False)
    return HemiGrid(size, order, lut_size, dirs, table, lut)


__all__ = [
    "DEFAULT_GRID",
    "DEFAULT_LUT",
    "GRID_SIZES",
    "LUT_SIZES",
    "HemiGrid",
    "concentric_hemisphere",
    "hemi_grid",
    "octa_bin",
    "octa_centres",
    "pack_bits",
    "unpack_bits",
]
