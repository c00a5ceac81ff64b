"""Analytic lights in closed form, as SH radiance coefficients (order**2, 3).

All constructors take a colour (a scalar or an RGB triple, linear, finite
and >= 0: a ValueError otherwise) and an order 1..16, and return float64
arrays (order**2, 3) in prtkit's convention
(docs/conventions.md).  Directions are glTF-frame vectors (normalised here).

Normalisation of the "light-like" constructors (:func:`directional`,
:func:`sphere_light`) follows D3DX's ``D3DXSHEvalDirectionalLight`` /
``D3DXSHEvalConeLight`` (Sloan, "Stupid Spherical Harmonics (SH) Tricks",
GDC 2008, section 2.3 / appendix): a white (albedo 1) diffuse surface facing
the light has exit radiance equal to the intensity, **for the truncated
order actually returned**.  Exit radiance of a white diffuse surface is
B(n) = (1/pi) sum_lm A_l L_lm Y_lm(n) (Ramamoorthi & Hanrahan 2001, eq. 7-8,
A_l the clamped-cosine factors).  A light whose unnormalised coefficients
are g_l-zonal about d, L_lm = s_l Y_lm(d), gives facing d

    B(d) = (1/pi) sum_{l<order} A_l s_l (2l+1) / (4 pi)

by the addition theorem, so the coefficients are scaled by I / B(d).  For a
directional light s_l = 1 (the projection of a delta is Y(d)) and
B(d) = CosWtInt / pi with D3DX's ``CosWtInt`` = sum A_l (2l+1) / (4 pi) =
1/4, 3/4, 17/16, 17/16, 31/32, ... for orders 1, 2, 3, 4, 5, i.e. the
coefficients are I pi Y(d) / CosWtInt.  D3DX sums bands up to l = 4 only
(and requires order >= 2), which equals this up to order 6 since A_5 = 0;
prtkit sums every band below the requested order, so the "facing = I"
property holds at every order 1..16.

:func:`cone` is physical instead: uniform **radiance** inside a cone, zero
outside, with the exact zonal coefficients of the cap indicator

    z_0 = sqrt(pi) (1 - c),  z_l = sqrt(pi / (2l+1)) (P_{l-1}(c) - P_{l+1}(c)),

c = cos(half angle), from  integral_c^1 P_l = (P_{l-1}(c) - P_{l+1}(c)) / (2l+1);
it is pointed with :func:`prtkit.sh.rotate_zonal`.  :func:`hemisphere` and
:func:`constant` are radiance too.
"""

from __future__ import annotations

import math

import numpy as np

from .. import sh
from .checks import check_light_order
from .params import DEFAULT_LIGHT_ORDER


def _color(value, name: str) -> np.ndarray:
    """A colour (3,): finite and >= 0, since a light emits; negative radiance is not a light."""
    c = np.asarray(value, dtype=float)
    if c.ndim == 0:
        c = np.full(3, float(c))
    if c.shape != (3,):
        raise ValueError(f"{name}: expected a number or an RGB triple, got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name}: must be finite")
    if np.any(c < 0):
        raise ValueError(f"{name}: must be >= 0 (a light emits, it cannot absorb), got {c.tolist()}")
    return c


def _unit(direction, name: str = "direction") -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ValueError(f"{name}: expected a finite 3-vector, got {direction!r}")
    big = float(np.max(np.abs(d)))
    if big == 0.0:
        raise ValueError(f"{name}: must not be the zero vector")
    d = d / big  # scaled first: the norm of 1e308,1e308,1e308 (or of 1e-320,0,0) neither overflows nor underflows
    return d / float(np.linalg.norm(d))


def _legendre(x: float, lmax: int) -> np.ndarray:
    """P_0..P_lmax at x by the Bonnet recurrence."""
    p = np.empty(lmax + 1)
    p[0] = 1.0
    if lmax >= 1:
        p[1] = x
    for l in range(1, lmax):
        p[l + 1] = ((2 * l + 1) * x * p[l] - l * p[l - 1]) / (l + 1)
    return p


def cap_zonal(cos_half_angle: float, order: int) -> np.ndarray:
    """Zonal coefficients z_l (order,) about +Y of the indicator of the cap y >= cos_half_angle.

    Examples
    --------
    The whole sphere (cos = -1) is the constant 1, z = (sqrt(4 pi), 0, ...);
    the upper hemisphere (cos = 0) has z_0 = sqrt(pi) and no even bands above 0.

    >>> import numpy as np
    >>> from prtkit.lights import cap_zonal
    >>> bool(np.allclose(cap_zonal(-1.0, 4), [np.sqrt(4 * np.pi), 0, 0, 0]))
    True
    >>> z = cap_zonal(0.0, 3)
    >>> bool(np.isclose(z[0], np.sqrt(np.pi))), bool(np.isclose(z[2], 0))
    (True, True)
    """
    order = check_light_order(order)
    c = float(cos_half_angle)
    if not -1.0 <= c <= 1.0:
        raise ValueError(f"cos_half_angle: must be in [-1, 1], got {cos_half_angle!r}")
    p = _legendre(c, order)
    z = np.empty(order)
    z[0] = math.sqrt(math.pi) * (1.0 - c)
    l = np.arange(1, order)
    z[1:] = np.sqrt(math.pi / (2 * l + 1)) * (p[l - 1] - p[l + 1])
    return z


def diffuse_facing_response(zonal_scale) -> float:
    """Exit radiance of a white diffuse surface facing a light with L_lm = s_l Y_lm(d).

    ``zonal_scale``: the s_l (order,).  Returns (1/pi) sum A_l s_l (2l+1)/(4 pi).

    Examples
    --------
    With s_l = 1 (a directional light) this is D3DX's CosWtInt / pi: 1/4, 3/4, 17/16 for orders 1, 2, 3.

    >>> import numpy as np
    >>> from prtkit.lights import diffuse_facing_response
    >>> [round(diffuse_facing_response(np.ones(n)) * np.pi, 10) for n in (1, 2, 3)]
    [0.25, 0.75, 1.0625]
    """
    s = np.asarray(zonal_scale, dtype=float)
    l = np.arange(s.size)
    return float(np.sum(sh.clamped_cosine(s.size) * s * (2 * l + 1)) / (4.0 * math.pi * math.pi))


def directional(direction, intensity=1.0, order: int = DEFAULT_LIGHT_ORDER) -> np.ndarray:
    """Directional light toward ``direction`` (the direction *to* the light), D3DX-normalised.

    Coefficients Y(d) (x) I * pi / CosWtInt(order); a white diffuse surface
    with normal d then has exit radiance I per channel (at this order).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import diffuse_exit_radiance, directional
    >>> L = directional([0, 1, 0], intensity=2.0, order=3)  # (9, 3)
    >>> np.round(diffuse_exit_radiance(L, [[0, 1, 0]]), 12).tolist()
    [[2.0, 2.0, 2.0]]
    """
    order = check_light_order(order)
    d = _unit(direction)
    col = _color(intensity, "intensity")
    y = sh.eval_basis(d, order)
    norm = diffuse_facing_response(np.ones(order))
    return np.outer(y / norm, col)


def cone(direction, half_angle_deg: float, radiance=1.0, order: int = DEFAULT_LIGHT_ORDER) -> np.ndarray:
    """Uniform ``radiance`` inside a cone of ``half_angle_deg`` (0 < a <= 180) about ``direction``.

    Examples
    --------
    A 180-degree cone is the whole sphere: the same as :func:`constant`.  A
    narrower one has DC term radiance x solid angle 2 pi (1 - cos a) / sqrt(4 pi).

    >>> import numpy as np
    >>> from prtkit.lights import cone, constant
    >>> bool(np.allclose(cone([0, 1, 0], 180.0, 2.0), constant(2.0)))
    True
    >>> L = cone([1, 0, 0], 30.0, [1.0, 0.5, 0.0], order=4)
    >>> omega = 2 * np.pi * (1 - np.cos(np.pi / 6))
    >>> L.shape, bool(np.allclose(L[0], np.array([1.0, 0.5, 0.0]) * omega / np.sqrt(4 * np.pi)))
    ((16, 3), True)
    """
    order = check_light_order(order)
    d = _unit(direction)
    col = _color(radiance, "radiance")
    a = float(half_angle_deg)
    if not (np.isfinite(a) and 0.0 < a <= 180.0):
        raise ValueError(f"half_angle_deg: must be in (0, 180], got {half_angle_deg!r}")
    z = cap_zonal(math.cos(math.radians(a)), order)
    return np.outer(sh.rotate_zonal(z, d), col)


#: Degrees: a :func:`sphere_light` smaller than this is the :func:`directional` light.
POINT_RADIUS_DEG = 3e-3


def sphere_light(direction, angular_radius_deg: float, intensity=1.0, order: int = DEFAULT_LIGHT_ORDER) -> np.ndarray:
    """A disc/sphere light of angular radius ``angular_radius_deg``, D3DX-normalised.

    A uniform cone (as :func:`cone`) scaled so that a white diffuse surface
    facing it has exit radiance ``intensity`` at this order, like
    ``D3DXSHEvalConeLight``; as the radius goes to 0 it becomes
    :func:`directional`.  Radius in (0, 90] degrees (a light larger than a
    hemisphere has no well-defined "facing" normalisation).  Below
    :data:`POINT_RADIUS_DEG` it *is* :func:`directional`: the two agree to
    1e-7 there (order 16), and the cap's coefficients, differences of
    numbers near 1, lose their precision (0/0 once cos(radius) rounds to 1).

    Examples
    --------
    Normalised so that a white diffuse surface facing it shows its intensity.

    >>> import numpy as np
    >>> from prtkit.lights import diffuse_exit_radiance, sphere_light
    >>> L = sphere_light([0, 0, 1], 20.0, intensity=[1.0, 2.0, 3.0], order=3)
    >>> np.round(diffuse_exit_radiance(L, [[0, 0, 1]]), 10).tolist()
    [[1.0, 2.0, 3.0]]
    """
    order = check_light_order(order)
    d = _unit(direction)
    col = _color(intensity, "intensity")
    a = float(angular_radius_deg)
    if not (np.isfinite(a) and 0.0 < a <= 90.0):
        raise ValueError(f"angular_radius_deg: must be in (0, 90], got {angular_radius_deg!r}")
    if a < POINT_RADIUS_DEG:
        return directional(d, col, order)
    z = cap_zonal(math.cos(math.radians(a)), order)
    scale = z * np.sqrt(4.0 * math.pi / (2 * np.arange(order) + 1))  # L_lm = scale_l Y_lm(d)
    return np.outer(sh.rotate_zonal(z, d) / diffuse_facing_response(scale), col)


def hemisphere(sky=1.0, ground=0.0, order: int = DEFAULT_LIGHT_ORDER, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Radiance ``sky`` over the hemisphere around ``up`` (+Y by default), ``ground`` below it.

    Examples
    --------
    Sky 1 over ground 0: a white surface facing up receives E = pi exactly (the
    truncation drops nothing the clamped cosine sees), exit radiance 1; equal
    sky and ground is a constant light.

    >>> import numpy as np
    >>> from prtkit.lights import constant, diffuse_exit_radiance, hemisphere
    >>> L = hemisphere(sky=1.0, ground=0.0, order=3)
    >>> np.round(diffuse_exit_radiance(L, [[0, 1, 0], [0, -1, 0]]), 10).tolist()
    [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    >>> bool(np.allclose(hemisphere(0.5, 0.5), constant(0.5)))
    True
    """
    order = check_light_order(order)
    s, g = _color(sky, "sky"), _color(ground, "ground")
    u = _unit(up, "up")
    upper = sh.rotate_zonal(cap_zonal(0.0, order), u)
    out = np.outer(upper, s - g)
    out[0] += g * (2.0 * math.sqrt(math.pi))
    return out


def constant(radiance=1.0, order: int = DEFAULT_LIGHT_ORDER) -> np.ndarray:
    """Uniform radiance from every direction: only c_0 = 2 sqrt(pi) L is non-zero.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import constant
    >>> L = constant([1.0, 0.5, 0.25], order=2)
    >>> L.shape, bool(np.allclose(L[0], np.array([1.0, 0.5, 0.25]) * 2 * np.sqrt(np.pi))), bool(np.all(L[1:] == 0))
    ((4, 3), True, True)
    """
    order = check_light_order(order)
    out = np.zeros((order * order, 3))
    out[0] = _color(radiance, "radiance") * (2.0 * math.sqrt(math.pi))
    return out


__all__ = ["cap_zonal", "diffuse_facing_response", "directional", "cone", "sphere_light", "hemisphere", "constant"]
