"""How far a shadow field's interpolated look-up is from the exact occlusion between its samples.

:func:`field_error` bakes a second, small field of the same mesh whose sample points all lie between the
field's own: one shell at the geometric middle of each pair of neighbouring shells, and a direction grid
whose rows and columns fall between the field's (its step counts are coprime with the field's, so only the
poles and the azimuth 0 coincide).  Those points are traced by the baker itself
(:func:`prtkit.transfer.shadow_field.bake_occlusion_field`, the same rays and the same exact sums), and
the field's look-up (:func:`prtkit.relight.shadow_field.field_occlusion`) is compared with them: the relative
rms over all points and coefficients, sqrt(sum |O_lookup - O_exact|^2 / sum |O_exact|^2).  The number is
stored with the field in the cache and printed by ``prtkit info SCENE.fields.npz``.  It covers the
whole field, the inner shells inside the bounding sphere (receivers near the surface) too; measured:
0.171 for a 1 x 0.5 x 1 box with the default options (tests/kinds/test_fields_info.py).

Example
-------
>>> import trimesh
>>> from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field
>>> ball, opt = trimesh.creation.icosphere(1, radius=0.5), FieldOptions(2, shells=4, n_theta=5, n_phi=8, rays=64)
>>> f = bake_occlusion_field(ball.vertices, ball.faces, opt)
>>> e = field_error(ball.vertices, ball.faces, f, opt)  # 4 x 5 x 8 is coarse: most of the sphere's cap is lost
>>> 0.5 < e < 1.0
True
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...relight.shadow_field import field_occlusion
from ...transfer.shadow_field import FieldOptions, OcclusionField, bake_occlusion_field, sample_points

#: The direction grid of the probe has at least this many latitude steps and longitudes (before coprimality).
PROBE_THETA_STEPS = 4
PROBE_PHI = 7
#: The stored error keeps this many significant digits: the look-up's trigonometry may differ in the last
#: bits between CPUs (SIMD libm), and the cache's bytes should not.
ERROR_DIGITS = 3


def _coprime_from(start: int, other: int) -> int:
    m = start
    while math.gcd(m, other) != 1:
        m += 1
    return m


def probe_options(options: FieldOptions) -> FieldOptions:
    """The options of the probe field: shells between the field's, directions between its grid's.

    Examples
    --------
    Sixteen shells give fifteen middles; 17 x 32 directions (16 steps) give 6 rows (5 steps, coprime with 16)
    and 7 longitudes (coprime with 32): 630 points.

    >>> p = probe_options(FieldOptions())
    >>> p.shells, p.n_theta, p.n_phi, p.rays
    (15, 6, 7, 256)
    >>> ratio = (8.0 / 0.25) ** (1 / 15)  # one shell step
    >>> bool(np.isclose(p.inner, 0.25 * ratio**0.5) and np.isclose(p.outer, 8.0 / ratio**0.5))
    True
    """
    s, q = options.shells, options.outer / options.inner
    if s >= 3:  # the middle of each pair of neighbouring shells, in log r
        inner, outer, shells = options.inner * q ** (0.5 / (s - 1)), options.outer / q ** (0.5 / (s - 1)), s - 1
    else:  # two shells: the thirds between them
        inner, outer, shells = options.inner * q ** (1 / 3), options.inner * q ** (2 / 3), 2
    return dataclasses.replace(
        options,
        shells=shells,
        inner=inner,
        outer=outer,
        n_theta=_coprime_from(PROBE_THETA_STEPS, options.n_theta - 1) + 1,
        n_phi=_coprime_from(PROBE_PHI, options.n_phi),
    )


def field_error(positions, faces, field: OcclusionField, options: FieldOptions, threads: int | None = None) -> float:
    """The relative rms of ``field``'s look-up against the exact occlusion at the probe points (module docstring).

    positions (V, 3), faces (F, 3): the mesh ``field`` was baked from with ``options``.  0.0 when the exact
    occlusion is zero everywhere there.  Rounded to :data:`ERROR_DIGITS` significant digits.
    """
    opt = probe_options(options)
    probe = bake_occlusion_field(positions, faces, opt, threads=threads)
    pts = sample_points(probe.center, probe.radii, opt.n_theta, opt.n_phi).reshape(-1, 3)
    exact = probe.coeffs.astype(np.float64).reshape(len(pts), -1)
    diff = field_occlusion(field, pts) - exact
    den = float(np.sum(exact * exact))
    if den == 0.0:
        return 0.0
    return float(f"{math.sqrt(float(np.sum(diff * diff)) / den):.{ERROR_DIGITS}g}")


__all__ = ["ERROR_DIGITS", "field_error", "probe_options"]
