"""Per-frame shading of a dynamic scene: own transfer x (blocker visibility * light), local lights by SH gradients.

The CPU math of ``prtkit animate`` (docs/dynamic.md), with no files:

* Each object keeps the transfer T (V, C, n^2) baked in its own frame
  (self-shadowing, interreflection).  Everything else is carried into that
  frame each frame -- the distant light rotated by R^T, the other objects'
  blocker spheres and the local lights moved by the inverse node transform
  -- so the bake is never rotated per vertex.
* Blockers: the visibility V_p (n^2,) at each vertex from the other objects'
  sphere sets, by SH exponentiation (:mod:`prtkit.sh.exponentiation`) or the
  exact product chain.  Exit radiance, Ren et al. 2006 section 3:

      B_p = integral T_p V_p L_p  =  sum_ijk G_ijk T_p,i V_p,j L_p,k

  with the Gaunt tensor G (:func:`prtkit.sh.gaunt_tensor`), i.e. the
  receiver's transfer dotted with the SH product of visibility and light.
* Local lights: per object the light's SH at the object's centre and its
  3 x n^2 gradient (analytic, :mod:`prtkit.lights.gradient`), extrapolated to
  each vertex (Annen et al. 2004) and added to the distant light before the
  product, so blockers shadow local lights too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..lights.gradient import extrapolate, point_light, sphere_light_local
from ..sh import gaunt_tensor, order_of

#: Vertices shaded per block (bounds the memory of the Gaunt contraction).
CHUNK = 4096


@dataclass
class LocalLight:
    """A local light in some frame: kind "point", "spot" or "sphere"; colour (3,) (W/sr, or radiance for spheres).

    position (3,); axis (3,) the spot's shining direction; inner/outer the spot
    half-angles (radians); radius of a sphere light.

    Examples
    --------
    Moved into a node's frame scaled by 2, a point light's intensity is divided
    by 4 (distances halve); its SH at a point 2 below it is I Y(up) / d^2.

    >>> import numpy as np
    >>> from prtkit.relight import LocalLight
    >>> light = LocalLight("point", np.array([0.0, 2.0, 0.0]), np.ones(3))
    >>> local = light.transformed(np.eye(3), np.zeros(3), 2.0)
    >>> local.position.tolist(), local.color.tolist()
    ([0.0, 1.0, 0.0], [0.25, 0.25, 0.25])
    >>> L, dL = light.sh(np.zeros((1, 3)), 1)
    >>> L.shape, dL.shape, bool(np.isclose(L[0, 0, 0], 0.282095 / 4, atol=1e-6))
    ((1, 1, 3), (1, 3, 1, 3), True)
    """

    kind: str
    position: np.ndarray
    color: np.ndarray
    axis: np.ndarray | None = None
    inner: float = 0.0
    outer: float = np.pi / 4
    radius: float = 0.0

    def transformed(self, rot: np.ndarray, trans: np.ndarray, scale: float) -> LocalLight:
        """The light in the frame where a world point x is at R^T (x - t) / s (a node's local frame).

        A sphere light keeps its radiance; its position and radius shrink with the frame:

        >>> s = LocalLight("sphere", np.array([4.0, 0, 0]), np.ones(3), radius=1.0)
        >>> t = s.transformed(np.eye(3), np.array([2.0, 0, 0]), 2.0)
        >>> t.position.tolist(), t.radius, t.color.tolist()
        ([1.0, 0.0, 0.0], 0.5, [1.0, 1.0, 1.0])
        """
        pos = (np.asarray(self.position) - trans) @ rot / scale
        axis = None if self.axis is None else np.asarray(self.axis) @ rot
        # Distances shrink by 1/s in the local frame; point intensities are per distance^2, so scale them.
        color = self.color / scale**2 if self.kind != "sphere" else self.color
        return LocalLight(self.kind, pos, color, axis, self.inner, self.outer, self.radius / scale)

    def sh(self, points: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        """L (V, n^2, 3) and its gradient (V, 3, n^2, 3) at ``points`` (V, 3).

        A point light of intensity 4 at distance 2 straight up: L = (I / d^2) Y(+Y), and Y_10 (m = 0 about +Y,
        prtkit's convention) is sqrt(3 / (4 pi)) there:

        >>> L, dL = LocalLight("point", np.array([0.0, 2.0, 0.0]), np.full(3, 4.0)).sh(np.zeros((1, 3)), 2)
        >>> L[0, :, 0].round(6).tolist(), round(float(np.sqrt(3 / (4 * np.pi))), 6), dL.shape
        ([0.282095, 0.0, 0.488603, 0.0], 0.488603, (1, 3, 4, 3))
        """
        if self.kind == "sphere":
            return sphere_light_local(self.position, self.radius, self.color, points, order)
        spot = (self.axis, self.inner, self.outer) if self.kind == "spot" else None
        return point_light(self.position, self.color, points, order, spot=spot)


def rigid_parts(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(R (3, 3), t (3,), s) of a 4x4 rotation x uniform scale + translation; ValueError otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight.dynamic import rigid_parts
    >>> from prtkit.sh import axis_angle
    >>> m = np.eye(4)
    >>> m[:3, :3] = 3.0 * axis_angle([0, 1, 0], 0.5)
    >>> m[:3, 3] = [1.0, 2.0, 3.0]
    >>> R, t, s = rigid_parts(m)
    >>> bool(np.allclose(R, axis_angle([0, 1, 0], 0.5))), t.tolist(), round(s, 12)
    (True, [1.0, 2.0, 3.0], 3.0)
    >>> rigid_parts(np.diag([1.0, 2.0, 1.0, 1.0]))
    Traceback (most recent call last):
    ...
    ValueError: node transform has a non-uniform scale (a rigid or uniformly scaled node is needed)
    """
    m = np.asarray(matrix, dtype=float)
    lin = m[:3, :3]
    scales = np.linalg.norm(lin, axis=0)
    s = float(scales.mean())
    if not s > 0 or np.ptp(scales) > 1e-6 * s:
        raise ValueError("node transform has a non-uniform scale (a rigid or uniformly scaled node is needed)")
    rot = lin / s
    if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-5 or np.linalg.det(rot) < 0:
        raise ValueError("node transform is sheared or mirrored (a rigid or uniformly scaled node is needed)")
    return rot, m[:3, 3].copy(), s


def local_light_field(lights: list[LocalLight], center: np.ndarray, points: np.ndarray, order: int) -> np.ndarray:
    """Sum of the local lights at ``points`` (V, 3), extrapolated from ``center`` by their gradients: (V, n^2, 3).

    Examples
    --------
    At the centre it is the light's own SH.

    >>> import numpy as np
    >>> from prtkit.relight import LocalLight
    >>> from prtkit.relight.dynamic import local_light_field
    >>> light = LocalLight("point", np.array([0.0, 3.0, 0.0]), np.ones(3))
    >>> pts = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    >>> F = local_light_field([light, light], np.zeros(3), pts, 2)
    >>> F.shape, bool(np.allclose(F[0], 2 * light.sh(pts[:1], 2)[0][0]))
    ((2, 4, 3), True)
    """
    out = np.zeros((len(points), order * order, 3))
    for light in lights:
        value, grad = light.sh(np.asarray(center, float)[None], order)
        out += extrapolate(value[0], grad[0], center, points)
    return out


def shade_shadowed(transfer: np.ndarray, visibility: np.ndarray | None, light: np.ndarray) -> np.ndarray:
    """Exit radiance (V, 3): sum_ijk G_ijk T_i V_j L_k (Ren et al. 2006), or T . L without blockers.

    transfer : (V, C, n^2) with C = 1 or 3; visibility : (V, n^2) or None;
    light : (n^2, 3) shared or (V, n^2, 3) per vertex, in the transfer's frame.

    Examples
    --------
    With full visibility (V = 1, c_0 = sqrt(4 pi)) it is the plain T . L; no
    visibility at all (V = 0) leaves the vertex black.

    >>> import numpy as np
    >>> from prtkit.relight import relight, shade_shadowed
    >>> T = np.random.default_rng(0).random((2, 1, 4))
    >>> L = np.random.default_rng(1).random((4, 3))
    >>> full = np.zeros((2, 4))
    >>> full[:, 0] = np.sqrt(4 * np.pi)
    >>> bool(np.allclose(shade_shadowed(T, full, L), relight(T, L), atol=1e-6))
    True
    >>> bool(np.allclose(shade_shadowed(T, np.zeros((2, 4)), L), 0)), shade_shadowed(T, None, L).shape
    (True, (2, 3))
    """
    t = np.asarray(transfer, dtype=float)
    lt = np.asarray(light, dtype=float)
    vis = None if visibility is None else np.asarray(visibility, dtype=float)
    out = np.empty((t.shape[0], 3))
    # Blocks of vertices bound the (block, C, n^2, n^2) intermediate.
    for s in range(0, t.shape[0], CHUNK):
        e = min(s + CHUNK, t.shape[0])
        out[s:e] = _shade_block(t[s:e], None if vis is None else vis[s:e], lt if lt.ndim == 2 else lt[s:e])
    return out


def _shade_block(t: np.ndarray, vis: np.ndarray | None, lt: np.ndarray) -> np.ndarray:
    n2 = t.shape[2]
    order = order_of(n2)
    if vis is None:
        tv = t  # (V, C, n^2): no blockers, plain T . L
    else:
        g = gaunt_tensor(order, order, order).reshape(n2 * n2, n2)
        # (T G V)_k = sum_ij (T_i V_j) G_ijk: the outer products T V^T of every vertex and channel,
        # flattened, times G as one BLAS matrix product.
        outer = (t[:, :, :, None] * vis[:, None, None, :]).reshape(-1, n2 * n2)
        tv = (outer @ g).reshape(t.shape[0], t.shape[1], n2)
    tv = np.broadcast_to(tv, (t.shape[0], 3, n2))
    out: np.ndarray = np.einsum("vck,kc->vc", tv, lt) if lt.ndim == 2 else np.einsum("vck,vkc->vc", tv, lt)
    return out


__all__ = ["LocalLight", "local_light_field", "rigid_parts", "shade_shadowed"]
