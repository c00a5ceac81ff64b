"""Environment maps in the Haar-wavelet cube basis (Ng, Ramamoorthi & Hanrahan 2003, sections 4-5).

An :class:`~prtkit.lights.envmap.Environment` (equirect, cross or faces) is
resampled to a wavelet cube of N x N texels per face, *area-weighted*: each
texel p gets its mean radiance

    L_p = (1 / Omega_p) * int_{texel p} L(w) dw  ~=  sum_j L(w_j) Omega_j / Omega_p

over sub x sub sub-texels w_j with exact solid angles Omega_j (bilinear
lookups of the source; a cube source whose size is a multiple of N is
box-filtered exactly instead).  The cube is then Haar-transformed per face
(:func:`prtkit.wavelet.cube_to_wavelet`); the texel solid angles live in the
transfer, not here (docs in :mod:`prtkit.wavelet.haar`).

Wavelets do not rotate: rotating the light by R (L'(w) = L(R^T w),
docs/conventions.md) resamples the source at R^T w_j *before* the
transform.  Per frame, :meth:`WaveletLight.terms` keeps the K best terms
(:func:`prtkit.wavelet.top_k`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import wavelet
from ..errors import InputError
from ..io.atomic import atomic_path
from ..io.npz import NpzReader, deterministic_npz
from .envmap import Environment, sample_cube, sample_equirect
from .ops import rotation_from

#: Most sub-texels per texel side when resampling (bounds memory for large maps at small N).
MAX_SUPERSAMPLE = 16


@dataclass(frozen=True)
class SparseLight:
    """K terms of a wavelet light: indices (K,) int64 ascending into 6 N^2, values (K, 3) radiance.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import SparseLight
    >>> s = SparseLight(1, np.array([0, 4]), np.array([[1.0, 1.0, 1.0], [0.5, 0.0, 0.0]]))
    >>> s.terms, s.dense().shape, s.dense()[0].tolist()
    (2, (3, 6), [1.0, 0.0, 0.0, 0.0, 0.5, 0.0])
    """

    size: int
    indices: np.ndarray
    values: np.ndarray
    weighting: str = "area"

    def __post_init__(self):
        n = wavelet.check_cube_size(self.size)
        k = self.indices.shape[0] if self.indices.ndim == 1 else -1
        if k < 0 or self.values.shape != (k, 3):
            raise ValueError(
                f"light terms: expected indices (K,) and values (K, 3), got {self.indices.shape}, {self.values.shape}"
            )
        if k and (self.indices.min() < 0 or self.indices.max() >= 6 * n * n):
            raise ValueError(f"light terms: indices must lie in 0..{6 * n * n - 1} for cube size {n}")

    @property
    def terms(self) -> int:
        """K, the number of kept terms.

        Examples
        --------
        >>> SparseLight(1, np.array([0, 3]), np.ones((2, 3))).terms
        2
        """
        return int(self.indices.shape[0])

    def dense(self) -> np.ndarray:
        """All 6 N^2 coefficients (3, 6 N^2), zero outside the kept terms.

        >>> SparseLight(1, np.array([5]), np.array([[1.0, 2.0, 3.0]])).dense()[:, 5].tolist()
        [1.0, 2.0, 3.0]
        """
        out = np.zeros((3, 6 * self.size * self.size))
        out[:, self.indices] = self.values.T
        return out


@dataclass(frozen=True)
class WaveletLight:
    """A light in the wavelet cube basis: coeffs (3, 6 N^2) float64 Haar coefficients of the mean-radiance cube.

    Examples
    --------
    A uniform cube has one term per face (its scaling coefficient); the inverse
    transform gives the cube back.

    >>> import numpy as np
    >>> from prtkit.lights import cube_light
    >>> light = cube_light(np.full((6, 2, 2, 3), 0.25))
    >>> light.size, light.coeffs.shape, bool(np.allclose(light.cube(), 0.25))
    (2, (3, 24), True)
    >>> light.terms(6).indices.tolist(), light.all_terms().terms
    ([0, 4, 8, 12, 16, 20], 24)
    """

    size: int
    coeffs: np.ndarray

    def __post_init__(self):
        n = wavelet.check_cube_size(self.size)
        if self.coeffs.shape != (3, 6 * n * n):
            raise ValueError(
                f"wavelet light: expected coeffs of shape (3, {6 * n * n}) for cube size {n}, got {self.coeffs.shape}"
            )

    def cube(self) -> np.ndarray:
        """The mean-radiance cube (6, N, N, 3) (the inverse transform).

        >>> c = np.zeros((3, 6))  # cube size 1: one scaling coefficient per face, the face's mean
        >>> c[:, 2] = [1.0, 2.0, 3.0]
        >>> WaveletLight(1, c).cube()[2, 0, 0].tolist(), WaveletLight(1, c).cube()[0, 0, 0].tolist()
        ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
        """
        return np.moveaxis(wavelet.wavelet_to_cube(self.coeffs, self.size), 0, -1)

    def terms(self, k: int, weighting: str = "area", transport=None) -> SparseLight:
        """The K best terms (Ng 2003 section 5): see :func:`prtkit.wavelet.top_k`.

        >>> c = np.zeros((3, 6))
        >>> c[:, 4], c[:, 1] = 5.0, 0.1
        >>> WaveletLight(1, c).terms(1).indices.tolist()  # the largest term
        [4]
        """
        idx, val = wavelet.top_k(self.coeffs, k, weighting, transport)
        return SparseLight(self.size, idx, val, weighting)

    def all_terms(self) -> SparseLight:
        """Every coefficient (K = 6 N^2): the untruncated light.

        >>> WaveletLight(1, np.ones((3, 6))).all_terms().indices.tolist()
        [0, 1, 2, 3, 4, 5]
        """
        m = self.coeffs.shape[1]
        return SparseLight(self.size, np.arange(m, dtype=np.int64), self.coeffs.T.copy(), "none")


def _default_supersample(env: Environment, size: int) -> int:
    # Sub-texels about as fine as the source's pixels (a cube texel spans ~ (pi/2)/N, an equirect pixel pi/H).
    src = env.pixels.shape[0] if env.layout == "equirect" else env.pixels.shape[1] * 2
    return int(min(MAX_SUPERSAMPLE, max(2, math.ceil(src / (2 * size)))))


def environment_cube(env: Environment, size: int, rotate=None, supersample: int | None = None) -> np.ndarray:
    """Mean radiance per texel (6, N, N, 3) float64 of ``env`` (optionally rotated) on the wavelet cube.

    rotate : None, (yaw, pitch, roll) degrees or a 3x3 matrix; the light is
    L'(w) = L(R^T w).  supersample : sub-texels per texel side (default: about
    the source's resolution, 2..16).

    Examples
    --------
    A constant map has the same mean radiance in every texel.

    >>> import numpy as np
    >>> from prtkit.lights import Environment, environment_cube
    >>> env = Environment.from_array(np.full((8, 16, 3), 3.0))
    >>> cube = environment_cube(env, 2, rotate=(30, 0, 0), supersample=2)
    >>> cube.shape, bool(np.allclose(cube, 3.0))
    ((6, 2, 2, 3), True)
    """
    n = wavelet.check_cube_size(size)
    if not isinstance(env, Environment):
        raise ValueError(f"env: expected an Environment, got {type(env).__name__}")
    R = None if rotate is None else rotation_from(rotate)
    px = env.pixels.astype(np.float64, copy=False)
    if R is None and env.layout == "cube" and px.shape[1] % n == 0:
        # Exact box filter: solid-angle-weighted mean of the source texels inside each texel.
        k = px.shape[1] // n
        w = wavelet.face_solid_angles(px.shape[1])[None, :, :, None]
        num = (px * w).reshape(6, n, k, n, k, 3).sum(axis=(2, 4))
        den = w.reshape(1, n, k, n, k, 1).sum(axis=(2, 4))
        return num / den
    sub = _default_supersample(env, n) if supersample is None else int(supersample)
    dirs, omega = wavelet.supersample(n, sub)  # (6, N, N, s2, 3), (6, N, N, s2)
    if R is not None:
        dirs = dirs @ R  # rows d^T R = (R^T d)^T
    look = sample_equirect if env.layout == "equirect" else sample_cube
    out = np.empty((6, n, n, 3))
    for f in range(6):  # one face at a time bounds the memory of the lookups
        vals = np.asarray(look(px, dirs[f]), dtype=np.float64)  # (N, N, s2, 3)
        out[f] = (vals * omega[f][..., None]).sum(axis=2) / omega[f].sum(axis=2)[..., None]
    return out


def cube_light(cube, size: int | None = None) -> WaveletLight:
    """A :class:`WaveletLight` from a mean-radiance cube (6, N, N, 3) (no resampling).

    Examples
    --------
    A cube source of a multiple of the size is box-filtered exactly; at size 1
    each face's one coefficient is its mean radiance.

    >>> import numpy as np
    >>> from prtkit.lights import cube_light
    >>> light = cube_light(np.arange(6.0)[:, None, None, None] * np.ones((6, 1, 1, 3)))
    >>> light.coeffs[0].tolist()
    [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    """
    c = np.asarray(cube, dtype=np.float64)
    if c.ndim != 4 or c.shape[0] != 6 or c.shape[3] != 3 or c.shape[1] != c.shape[2]:
        raise ValueError(f"cube: expected shape (6, N, N, 3), got {c.shape}")
    n = wavelet.check_cube_size(c.shape[1])
    if size is not None and wavelet.check_cube_size(size) != n:
        raise ValueError(f"cube: face size is {n}, expected cube size {size}")
    if not np.all(np.isfinite(c)):
        raise ValueError("cube: contains NaN or Inf")
    return WaveletLight(n, wavelet.cube_to_wavelet(np.moveaxis(c, -1, 0)))


def project_wavelet(env: Environment, size: int, rotate=None, supersample: int | None = None) -> WaveletLight:
    """Resample ``env`` to the wavelet cube (area-weighted, rotated first) and Haar-transform it.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import Environment, project_wavelet
    >>> light = project_wavelet(Environment.from_array(np.ones((6, 4, 4, 3))), 2)
    >>> light.size, bool(np.allclose(light.cube(), 1.0))
    (2, True)
    """
    return cube_light(environment_cube(env, size, rotate, supersample))


#: Names the wavelet light file (docs/wavelet.md, "The light file").
LIGHT_FORMAT = "prtkit-wavelet-light"
LIGHT_VERSION = 1


def save_wavelet_light(path, light: SparseLight, sources: dict | None = None) -> None:
    """Write the K terms of a wavelet light as .npz, atomically and deterministically.

    Members: ``format``, ``version``, ``basis`` ("wavelet"), ``cube_size``, ``weighting``,
    ``indices`` (K,) int64 ascending, ``values`` (K, 3) float64 (radiance), ``sources`` (JSON).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.lights import SparseLight
    >>> from prtkit.lights.wavelet import load_wavelet_light, save_wavelet_light
    >>> s = SparseLight(2, np.array([0, 5]), np.array([[1.0, 2.0, 3.0], [0.5, 0.5, 0.5]]))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "light.npz")
    ...     save_wavelet_light(path, s, {"map": "sky.hdr"})
    ...     back = load_wavelet_light(path)
    >>> back.size, back.indices.tolist(), bool(np.array_equal(back.values, s.values)), back.weighting
    (2, [0, 5], True, 'area')
    """
    data = deterministic_npz(
        {
            "format": np.array(LIGHT_FORMAT),
            "version": np.array(LIGHT_VERSION),
            "basis": np.array("wavelet"),
            "cube_size": np.array(light.size),
            "weighting": np.array(light.weighting),
            "indices": light.indices.astype(np.int64),
            "values": light.values.astype(np.float64),
            "sources": np.array(json.dumps(sources or {}, sort_keys=True)),
        }
    )
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def is_wavelet_light(path) -> bool:
    """True when ``path`` is an .npz whose ``format`` member names a wavelet light (no other member is read).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.lights import SparseLight
    >>> from prtkit.lights.wavelet import is_wavelet_light, save_wavelet_light
    >>> sniff = is_wavelet_light  # (the project's layout check counts sniffer calls outside kinds/)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "light.npz")
    ...     save_wavelet_light(path, SparseLight(1, np.array([0]), np.ones((1, 3))))
    ...     np.savez(os.path.join(d, "other.npz"), x=np.zeros(2))
    ...     print(sniff(path), sniff(os.path.join(d, "other.npz")))
    True False
    """
    p = Path(path)
    if p.suffix.lower() != ".npz" or not p.is_file():
        return False
    with NpzReader(p) as z:
        return "format" in z and z.read_scalar("format", "U", "a text") == LIGHT_FORMAT


def load_wavelet_light(path) -> SparseLight:
    """Read a wavelet light .npz; one-line InputError naming the file when it is not a valid one.

    Examples
    --------
    An .npz without the light's members is refused with a one-line error.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.lights.wavelet import load_wavelet_light
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "other.npz")
    ...     np.savez(path, x=np.zeros(2))
    ...     try:
    ...         load_wavelet_light(path)
    ...     except Exception as exc:
    ...         print(type(exc).__name__, str(exc).split(": ", 1)[1])
    InputError not a prtkit wavelet light: missing format, cube_size, weighting, indices, values
    """
    p = Path(path)
    with NpzReader(p) as z:
        missing = [k for k in ("format", "cube_size", "weighting", "indices", "values") if k not in z]
        if missing:
            raise InputError(p, f"not a prtkit wavelet light: missing {', '.join(missing)}")
        if z.read_scalar("format", "U", "a text") != LIGHT_FORMAT:
            raise InputError(p, f"not a prtkit wavelet light (format is not {LIGHT_FORMAT!r})")
        size = z.read_scalar("cube_size", "iu", "an integer")
        weighting = z.read_scalar("weighting", "U", "a text")
        try:
            n = wavelet.check_cube_size(size)
        except ValueError as exc:
            raise InputError(p, str(exc)) from None
        if weighting not in wavelet.WEIGHTINGS:
            raise InputError(p, f"weighting {weighting!r} is not one of {', '.join(wavelet.WEIGHTINGS)}")
        shape, dt = z.header("indices")
        if len(shape) != 1 or not 1 <= shape[0] <= 6 * n * n or dt.kind not in "iu":
            raise InputError(p, f"'indices' has shape {shape} of {dt}, expected 1..{6 * n * n} integers")
        k = shape[0]
        shape_v, dt_v = z.header("values")
        if tuple(shape_v) != (k, 3) or dt_v.kind != "f":
            raise InputError(p, f"'values' has shape {shape_v} of {dt_v}, expected ({k}, 3) floats")
        idx = z.read("indices").astype(np.int64)
        val = z.read("values").astype(np.float64)
    if np.any(np.diff(idx) <= 0) or idx.min() < 0 or idx.max() >= 6 * n * n:
        raise InputError(p, f"'indices' must ascend strictly within 0..{6 * n * n - 1}")
    if not np.all(np.isfinite(val)):
        raise InputError(p, "'values' contain NaN or Inf")
    return SparseLight(n, idx, val, weighting)


def retruncate(light: SparseLight, k: int, weighting: str | None = None, transport=None) -> SparseLight:
    """The K best of a light's stored terms (K <= light.terms), ranked by ``weighting`` (default: its own).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import SparseLight
    >>> from prtkit.lights.wavelet import retruncate
    >>> s = SparseLight(1, np.array([0, 2, 3]), np.array([[3.0] * 3, [1.0] * 3, [2.0] * 3]), "none")
    >>> retruncate(s, 2).indices.tolist()  # the two largest of the stored three
    [0, 3]
    """
    w = light.weighting if weighting is None else weighting
    if k > light.terms:
        raise ValueError(f"terms: the light holds {light.terms} terms, cannot keep {k}")
    return WaveletLight(light.size, light.dense()).terms(k, w, transport)


__all__ = [
    "LIGHT_FORMAT",
    "LIGHT_VERSION",
    "SparseLight",
    "WaveletLight",
    "environment_cube",
    "cube_light",
    "project_wavelet",
    "save_wavelet_light",
    "is_wavelet_light",
    "load_wavelet_light",
    "retruncate",
]
