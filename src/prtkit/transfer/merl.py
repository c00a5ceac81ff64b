"""Measured BRDFs in the MERL format (Matusik, Pfister, Brand & McMillan 2003, "A Data-Driven Reflectance
Model"), for the separable factorisation of glossy wavelet bakes (``--lobe merl:FILE``; docs/wavelet.md).

A MERL ``.binary`` file is three little-endian int32 dimensions (90, 90, 180: theta_h, theta_d, phi_d), then
3 x 90 x 90 x 180 float64 values, the red block, then green, then blue; value j of a block is the sample of
indices (theta_h i_h, theta_d i_d, phi_d i_p) with j = (i_h 90 + i_d) 180 + i_p.  Scaled by 1/1500, 1.15/1500
and 1.66/1500 (red, green, blue) it is the BRDF f_r (1/sr); a negative value marks a sample never measured.

The lookup follows the MERL reference code (``BRDFRead.cpp``): the half vector h = (wi + wo)/|wi + wo|
gives theta_h = acos(h_z), phi_h = atan2(h_y, h_x); the difference vector is wi rotated by -phi_h about z,
then by -theta_h about y, giving theta_d and phi_d; the indices are

    i_h = floor(sqrt(theta_h / (pi/2)) 90),  i_d = floor(theta_d / (pi/2) 90),  i_p = floor(phi_d' / pi 180)

(phi_d' = phi_d + pi when phi_d < 0: the BRDF is taken as reciprocal), each clamped to the table, with no
interpolation (as the reference).  The factorisation takes F = f cos theta_i with f the mean of the three
channels (negative samples read as 0): the separable transfer carries one scalar lobe, and the material's
colour is the bake's specular S.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

#: (theta_h, theta_d, phi_d) sample counts of a MERL file.
MERL_DIMS = (90, 90, 180)
#: The per-channel scale of the stored values (the reference code's RED_SCALE, GREEN_SCALE, BLUE_SCALE).
MERL_SCALE = (1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0)
_HEADER = 12


def read_merl(path) -> np.ndarray:
    """The BRDF table (3, 90, 90, 180) float64 of a MERL ``.binary`` file, scaled to f_r (1/sr); negative where
    unmeasured.  One-line InputError naming the file for a wrong header, a length that does not match it
    (checked before anything is allocated), or NaN / Inf values.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d, "bad.binary")
    ...     _ = p.write_bytes(np.array([90, 90, 90], "<i4").tobytes())
    ...     read_merl(p)
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: ...bad.binary: MERL header says dimensions (90, 90, 90), expected (90, 90, 180)
    """
    p = Path(path)
    try:
        size = os.stat(p).st_size
        with open(p, "rb") as f:
            head = f.read(_HEADER)
            if len(head) < _HEADER:
                raise InputError(p, f"a MERL BRDF starts with 3 int32 dimensions; the file has {size} bytes")
            dims = tuple(int(x) for x in np.frombuffer(head, "<i4"))
            if dims != MERL_DIMS:
                raise InputError(p, f"MERL header says dimensions {dims}, expected {MERL_DIMS}")
            n = 3 * math.prod(MERL_DIMS)
            if size != _HEADER + 8 * n:
                raise InputError(p, f"MERL BRDF of {MERL_DIMS} needs {_HEADER + 8 * n} bytes, the file has {size}")
            data = np.frombuffer(f.read(8 * n), "<f8")
    except OSError as exc:
        raise InputError(p, f"cannot read the MERL BRDF ({exc.strerror or exc})") from None
    if data.size != n:  # the file changed under us
        raise InputError(p, "MERL BRDF ends early")
    if not np.all(np.isfinite(data)):
        raise InputError(p, "MERL BRDF holds NaN or Inf values")
    table = data.reshape((3, *MERL_DIMS)) * np.asarray(MERL_SCALE).reshape(3, 1, 1, 1)
    return table


def merl_indices(wo, wi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i_h, i_d, i_p) int64 arrays (A, B) of the table cells of local direction pairs wo (A, 3), wi (B, 3).

    wo = wi = the normal is cell (0, 0, 0); a mirror pair at 45 degrees has theta_d 45 degrees (cell 45 of 90):

    >>> s = np.sqrt(0.5)
    >>> [int(a[0, 0]) for a in merl_indices([[0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]])]
    [0, 0, 0]
    >>> [int(a[0, 0]) for a in merl_indices([[s, 0.0, s]], [[-s, 0.0, s]])][:2]
    [0, 45]
    """
    o = np.asarray(wo, dtype=np.float64)[:, None, :]
    i = np.asarray(wi, dtype=np.float64)[None, :, :]
    h = o + i
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
    th = np.arccos(np.clip(h[..., 2], -1.0, 1.0))
    ph = np.arctan2(h[..., 1], h[..., 0])
    ix, iy, iz = np.broadcast_to(i[..., 0], th.shape), np.broadcast_to(i[..., 1], th.shape), i[..., 2]
    # wi rotated by -phi_h about the normal (z), then by -theta_h about the bi-normal (y).
    c, s = np.cos(-ph), np.sin(-ph)
    x1, y1, z1 = ix * c - iy * s, ix * s + iy * c, np.broadcast_to(iz, th.shape)
    c, s = np.cos(-th), np.sin(-th)
    x2, y2, z2 = x1 * c + z1 * s, y1, -x1 * s + z1 * c
    td = np.arccos(np.clip(z2, -1.0, 1.0))
    pd = np.arctan2(y2, x2)
    pd = np.where(pd < 0, pd + math.pi, pd)
    nh, nd, npd = MERL_DIMS
    i_h = np.clip(np.floor(np.sqrt(np.maximum(th, 0.0) / (math.pi / 2)) * nh), 0, nh - 1).astype(np.int64)
    i_d = np.clip(np.floor(td / (math.pi / 2) * nd), 0, nd - 1).astype(np.int64)
    i_p = np.clip(np.floor(pd / math.pi * npd), 0, npd - 1).astype(np.int64)
    return i_h, i_d, i_p


@dataclass(frozen=True, eq=False)
class MerlLobe:
    """A measured BRDF as a separable-factorisation lobe: ``MerlLobe.read(path)``; ``lobe(wo, wi)`` is
    F = f cos theta_i (A, B) float64 with f the channel mean (module docstring), 0 where either z <= 0."""

    name: str
    table: np.ndarray = field(repr=False)
    kind: str = "merl"

    @classmethod
    def read(cls, path) -> MerlLobe:
        return cls(Path(path).name, read_merl(path))

    def rgb(self, wo, wi) -> np.ndarray:
        """f_r (3, A, B) float64 per channel as stored (negative where unmeasured), 0 where either z <= 0."""
        o, i = np.asarray(wo, dtype=np.float64), np.asarray(wi, dtype=np.float64)
        i_h, i_d, i_p = merl_indices(o, i)
        up = (o[:, None, 2] > 0) & (i[None, :, 2] > 0)
        return np.where(up[None], self.table[:, i_h, i_d, i_p], 0.0)

    def __call__(self, wo, wi) -> np.ndarray:
        i = np.asarray(wi, dtype=np.float64)
        f = np.maximum(self.rgb(wo, wi), 0.0).mean(axis=0)
        return f * np.maximum(i[None, :, 2], 0.0)

    def to_meta(self) -> dict:
        return {"lobe": "merl", "file": self.name}


__all__ = ["MERL_DIMS", "MERL_SCALE", "MerlLobe", "merl_indices", "read_merl"]
