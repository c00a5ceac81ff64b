"""The SH bases of three.js, Filament and Unity, as their sources write them, and the maps to them.

Each engine evaluates 9 coefficients per colour (order 3) against its own
nine functions of a unit direction in its own world frame.  Rather than a
hand-made table of signs and factors, :func:`engine_map` evaluates prtkit's
basis (docs/conventions.md) and the engine's basis at a Gauss-Legendre set
(:func:`prtkit.sh.gauss_legendre`, exact for these degree-4 products), solves
for the 9 x 9 matrix M with

    sum_i (M c)_i B_i(u) = sum_k kernel_k c_k Y_k(F u)      for every unit u,

(B_i the engine's functions, u an engine-frame direction, F the engine ->
glTF axis map, kernel the per-band factors that turn radiance into what the
engine evaluates) and checks that the fit is exact before handing M out.

The bases (x, y, z are the components of an engine-frame unit vector):

* ``three_radiance`` -- three.js ``SphericalHarmonics3.getAt`` (r187,
  src/math/SphericalHarmonics3.js): 0.282095, 0.488603 (y, z, x),
  1.092548 (xy, yz), 0.315392 (3z^2 - 1), 1.092548 xz, 0.546274 (x^2 - y^2).
* ``three_irradiance`` -- ``SphericalHarmonics3.getIrradianceAt`` (the same
  constants as the shader chunk ``shGetIrradianceAt``): 0.886227,
  2 * 0.511664 (y, z, x), 2 * 0.429043 (xy, yz), 0.743125 z^2 - 0.247708,
  2 * 0.429043 xz, 0.429043 (x^2 - y^2).  Its six-digit constants are not
  exactly the getAt ones times A_l, so the map fitted to it reproduces the
  irradiance exactly and getAt to about 1e-6.
* ``filament_sh`` -- Filament's real orthonormal SH (libs/ibl CubemapSH:
  ``computeShBasis`` times ``Ki``, written out as its debug ``TSH``):
  Condon-Shortley phase, polar axis z, phi = atan2(y, x).
* ``polynomial`` -- the pre-scaled form both Filament's shader
  (``Irradiance_SphericalHarmonics``, light_indirect.fs) and Unity's
  ``ShadeSH9`` (UnityCG.cginc, after ``GetShaderConstantsFromNormalizedSH``)
  evaluate: 1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

import numpy as np

from ... import sh

#: The SH order every engine here uses (9 coefficients per colour).
ENGINE_ORDER = 3

#: Unity's frame from glTF's: X negated (glTFast and UnityGLTF import glTF this way).  Its own inverse.
UNITY_FROM_GLTF = np.diag([-1.0, 1.0, 1.0])
#: three.js and Filament use glTF's frame (right-handed, +Y up); their loaders do not convert axes.
IDENTITY = np.eye(3)

_SQRT_PI = math.sqrt(math.pi)


def _three_radiance(d: np.ndarray) -> np.ndarray:
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack(
        [
            np.full_like(x, 0.282095),
            0.488603 * y,
            0.488603 * z,
            0.488603 * x,
            1.092548 * (x * y),
            1.092548 * (y * z),
            0.315392 * (3.0 * z * z - 1.0),
            1.092548 * (x * z),
            0.546274 * (x * x - y * y),
        ],
        axis=1,
    )


def _three_irradiance(d: np.ndarray) -> np.ndarray:
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack(
        [
            np.full_like(x, 0.886227),
            2.0 * 0.511664 * y,
            2.0 * 0.511664 * z,
            2.0 * 0.511664 * x,
            2.0 * 0.429043 * x * y,
            2.0 * 0.429043 * y * z,
            0.743125 * z * z - 0.247708,
            2.0 * 0.429043 * x * z,
            0.429043 * (x * x - y * y),
        ],
        axis=1,
    )


def _filament_sh(d: np.ndarray) -> np.ndarray:
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    s3, s15, s5 = math.sqrt(3.0), math.sqrt(15.0), math.sqrt(5.0)
    return np.stack(
        [
            np.full_like(x, 1.0 / (2.0 * _SQRT_PI)),
            -s3 * y / (2.0 * _SQRT_PI),
            s3 * z / (2.0 * _SQRT_PI),
            -s3 * x / (2.0 * _SQRT_PI),
            s15 * y * x / (2.0 * _SQRT_PI),
            -s15 * y * z / (2.0 * _SQRT_PI),
            s5 * (3.0 * z * z - 1.0) / (4.0 * _SQRT_PI),
            -s15 * z * x / (2.0 * _SQRT_PI),
            s15 * (x * x - y * y) / (4.0 * _SQRT_PI),
        ],
        axis=1,
    )


def _polynomial(d: np.ndarray) -> np.ndarray:
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack(
        [np.ones_like(x), y, z, x, x * y, y * z, 3.0 * z * z - 1.0, x * z, x * x - y * y],
        axis=1,
    )


#: name -> the engine's nine functions of engine-frame unit directions (N, 3) -> (N, 9).
ENGINE_BASES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "three_radiance": _three_radiance,
    "three_irradiance": _three_irradiance,
    "filament_sh": _filament_sh,
    "polynomial": _polynomial,
}

#: What the engine's functions reproduce, per prtkit band l: radiance (1), irradiance (A_l),
#: or the exit radiance of a white diffuse surface (A_l / pi).
KERNELS = ("radiance", "irradiance", "exit")

#: The engine frames: name -> F, the matrix taking an engine-frame direction to glTF's (d = F u).
FRAMES = {"gltf": IDENTITY, "unity": UNITY_FROM_GLTF}


def _kernel(kind: str) -> np.ndarray:
    a = sh.clamped_cosine(ENGINE_ORDER)[sh.bands(ENGINE_ORDER)]
    if kind == "radiance":
        return np.ones(ENGINE_ORDER**2)
    if kind == "irradiance":
        return a
    if kind == "exit":
        return a / math.pi
    raise ValueError(f"kernel: expected one of {KERNELS}, got {kind!r}")


@cache
def _engine_map(basis: str, kernel: str, frame: str) -> np.ndarray:
    if basis not in ENGINE_BASES:
        raise ValueError(f"basis: expected one of {sorted(ENGINE_BASES)}, got {basis!r}")
    if frame not in FRAMES:
        raise ValueError(f"frame: expected one of {sorted(FRAMES)}, got {frame!r}")
    q = sh.gauss_legendre(6)
    u = q.dirs
    b = ENGINE_BASES[basis](u)  # (N, 9) engine functions at engine directions
    t = sh.eval_basis(u @ FRAMES[frame].T, ENGINE_ORDER) * _kernel(kernel)  # (N, 9) targets at d = F u
    w = np.sqrt(q.weights)[:, None]
    m, *_ = np.linalg.lstsq(b * w, t * w, rcond=None)
    m[np.abs(m) < 1e-13] = 0.0  # rounding noise of the solve, not part of the map
    # The engine's functions span the same space (polynomials of degree <= 2 on the sphere), so the
    # fit must be exact: refuse a map that is not.
    resid = float(np.max(np.abs(b @ m - t)))
    if not resid < 1e-12:
        raise RuntimeError(f"engine_map({basis!r}, {kernel!r}, {frame!r}): fit is not exact (residual {resid:.2e})")
    m.setflags(write=False)
    return m


def engine_map(basis: str, kernel: str = "radiance", frame: str = "gltf") -> np.ndarray:
    """The 9 x 9 matrix M taking prtkit order-3 coefficients c to the engine's, ``M @ c``.

    ``basis``: a key of :data:`ENGINE_BASES`; ``kernel``: what the engine's
    sum reproduces (:data:`KERNELS`: ``radiance``, ``irradiance`` = sum A_l
    c_lm Y_lm, or ``exit`` = irradiance / pi); ``frame``: a key of
    :data:`FRAMES` (``unity`` negates X).  Fitted once by weighted least
    squares at a Gauss-Legendre set and checked exact (residual < 1e-12),
    then cached.

    Examples
    --------
    The polynomial basis with the ``exit`` kernel evaluates E / pi: a constant light of radiance 1
    (c_0 = 2 sqrt(pi)) gives E / pi = 1 in the constant term.

    >>> import numpy as np
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.engine_bases import engine_map
    >>> m = engine_map("polynomial", "exit")
    >>> m.shape, np.round(m @ constant(1.0, order=3)[:, 0], 10).tolist()[:2]
    ((9, 9), [1.0, 0.0])
    """
    return np.array(_engine_map(basis, kernel, frame))


__all__ = ["ENGINE_ORDER", "UNITY_FROM_GLTF", "ENGINE_BASES", "KERNELS", "FRAMES", "engine_map"]
