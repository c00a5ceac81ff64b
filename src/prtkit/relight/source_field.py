"""Source-radiance-field look-up and shading: local lights with shape (Zhou et al. 2005, section 4).

The per-frame half of source radiance fields (:mod:`prtkit.transfer.source_field` bakes them):

* :func:`posed_radiance`: the SH (N, n^2, 3) of the radiance arriving from a source placed in the
  receiver's frame by x = s R p + t, at receiver points: each channel looked up and rotated exactly as an
  occlusion field is (:func:`prtkit.relight.shadow_field.posed_occlusion`, the channels being
  :class:`~prtkit.transfer.shadow_field.OcclusionField` s of the same grid): trilinear in (log r, theta,
  phi) in the per-direction frames, r^2-weighted, then rotated by R.  Radiance does not change with the
  source's scale (both the source and its distance scale), so s only maps the point.
* :func:`shade_source`: a receiver's exit radiance from one source, B = T . (S * V) with V the other
  blockers' visibility prod_j (1 - O_j) (:func:`prtkit.relight.shadow_field.field_visibility`) or any
  visibility given, the triple product by :func:`prtkit.relight.dynamic.shade_shadowed` (Zhou et al.'s
  B = (S * V_1 * ... * V_m) . T).

Example
-------
A small emissive ball (radiance 1) 2 above a floor point facing up: the floor's irradiance is close to
pi (r / d)^2 = pi / 64, and an albedo-1 diffuse transfer (the clamped cosine / pi) at order 2 returns 3/4
of 1 / 64 (order 2's clamped cosine is 3/4 at the normal):

>>> import numpy as np, trimesh
>>> from prtkit.transfer.shadow_field import FieldOptions
>>> from prtkit.transfer.source_field import bake_source_field
>>> ball = trimesh.creation.icosphere(3, radius=0.25)
>>> opt = FieldOptions(order=2, shells=6, n_theta=5, n_phi=8, rays=128)
>>> f = bake_source_field(ball.vertices, ball.faces, np.ones((len(ball.faces), 3)), opt)
>>> t = np.array([[[1 / (2 * np.sqrt(np.pi)), 0, 1 / np.sqrt(3 * np.pi), 0]]])  # +Y is c_2 (y up)
>>> b = shade_source(t, np.zeros((1, 3)), f, (np.eye(3), np.array([0.0, 2.0, 0.0]), 1.0))
>>> bool(abs(b[0, 0] * 64 / 0.75 - 1) < 0.03)
True
"""

from __future__ import annotations

import numpy as np

from ..transfer.source_field import SourceField
from .dynamic import shade_shadowed
from .shadow_field import field_visibility, posed_occlusion


def posed_radiance(field: SourceField, points, rotation, translation, scale: float = 1.0) -> np.ndarray:
    """S (N, n^2, 3): the SH of the radiance from ``field``'s source at ``points`` (N, 3) of a frame in which the
    source's point p sits at s R p + t (R (3, 3) proper orthogonal, t (3,), s > 0), in that frame.

    A source turned half a turn about Y and moved by t is seen from t + R p as the unmoved one from p, its SH
    rotated:

    >>> from prtkit.sh import rotate
    >>> rng = np.random.default_rng(0)
    >>> f = SourceField(np.zeros(3), 1.0, np.array([1.0, 2.0]), rng.random((2, 3, 4, 4, 3)).astype(np.float32))
    >>> r = np.diag([-1.0, 1.0, -1.0]); t = np.array([0.0, 5.0, 0.0])
    >>> p = np.array([[0.3, 1.2, -0.4]])
    >>> moved, still = posed_radiance(f, t + p @ r.T, r, t), posed_radiance(f, p, np.eye(3), np.zeros(3))
    >>> bool(np.allclose(moved[0], rotate(still[0], r)))
    True
    """
    chans = [posed_occlusion(c, points, rotation, translation, scale) for c in field.channel_fields()]
    return np.stack(chans, axis=-1)


def shade_source(
    transfer, points, field: SourceField, pose, blockers=(), visibility: np.ndarray | None = None
) -> np.ndarray:
    """Exit radiance (N, 3) at ``points`` (N, 3) of a receiver with ``transfer`` (N, C, n^2) (its own shadowed
    diffuse transfer, albedo in it or multiplied after) lit by the source ``field`` posed by ``pose`` = (R, t, s)
    in the receiver's frame.

    blockers : other objects' occlusion fields posed in the receiver's frame, [(OcclusionField, R, t, s)], as
    :func:`~prtkit.relight.shadow_field.field_visibility` takes them; visibility : (N, n^2), the blockers'
    visibility computed otherwise (a sphere set's), used instead of ``blockers``.  Every field of the
    transfer's order.

    A blocker that hides everything (O = the constant 1, c_0 = sqrt(4 pi)) leaves the receiver dark:

    >>> f = SourceField(np.zeros(3), 1.0, np.array([1.0, 2.0]), np.ones((2, 3, 4, 4, 3), np.float32))
    >>> t = np.ones((1, 1, 4))
    >>> shade_source(t, np.zeros((1, 3)), f, (np.eye(3), np.array([0.0, 1.5, 0]), 1.0), visibility=np.zeros((1, 4)))
    array([[0., 0., 0.]])
    """
    rot, trans, scale = pose
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    order = field.order
    if np.shape(transfer)[-1] != order * order:
        raise ValueError(f"transfer: {np.shape(transfer)[-1]} coefficients, the source field's order is {order}")
    s = posed_radiance(field, pts, rot, trans, scale)
    vis = visibility
    if vis is None and len(blockers):
        vis = field_visibility(pts, list(blockers), order)
    return shade_shadowed(transfer, vis, s)


__all__ = ["posed_radiance", "shade_source"]
