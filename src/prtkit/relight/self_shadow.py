"""Self-shadowing of deforming meshes per frame by hemispherical rasterisation (Kautz, Lehtinen & Aila 2004).

Each frame's transfer is rebuilt from the posed triangles
(:func:`prtkit.transfer.hemi_raster.raster_transfer`) and dotted with the
light; nothing is baked ahead, so any deformation (skinning, blend shapes,
simulation) shadows itself correctly, at the cost of one rasterisation per
vertex and frame.  docs/ldprt.md compares it with LDPRT's rotated lobes.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..transfer.hemi_grid import DEFAULT_GRID, DEFAULT_LUT
from ..transfer.hemi_raster import raster_transfer
from .diffuse import relight


def self_shadow_frames(
    positions,
    normals,
    faces,
    light,
    *,
    radius: float | None = None,
    proxy=None,
    proxy_mesh=None,
    albedo=None,
    size: int = DEFAULT_GRID,
    lut_size: int = DEFAULT_LUT,
) -> np.ndarray:
    """Exit radiance (F, V, 3) float32 of F poses of one mesh under a distant SH light (order**2, 3).

    positions, normals (F, V, 3): each frame's vertices (e.g. skinned); faces (F_tri, 3) shared.  The light's
    order sets the transfer's.  ``proxy``: a callable frame -> (centres (S, 3), radii (S,)) of blocker spheres
    beyond ``radius`` (or None); ``proxy_mesh``: a callable frame -> (positions, faces) of a coarse copy of the
    pose for the far triangles (or None); ``radius``, ``albedo``, ``size``, ``lut_size`` as in ``raster_transfer``.

    Examples
    --------
    A flat plate lit from straight above by a DC-only light is unshadowed: B = Y00 * L00 per channel.

    >>> p = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 0, 1]]])
    >>> n = np.tile([0.0, 1, 0], (1, 3, 1))
    >>> L = np.zeros((4, 3)); L[0] = 1.0
    >>> np.round(self_shadow_frames(p, n, np.array([[0, 2, 1]]), L).astype(float), 3).tolist()[0][0]
    [0.282, 0.282, 0.282]
    """
    p = np.asarray(positions, np.float64)
    n = np.asarray(normals, np.float64)
    if p.ndim != 3 or p.shape[2] != 3 or n.shape != p.shape:
        raise ParameterError("positions", f"expected positions and normals (F, V, 3), got {p.shape} and {n.shape}")
    L = np.asarray(light, np.float64)
    if L.ndim != 2 or L.shape[1] != 3:
        raise ParameterError("light", f"expected SH coefficients (order**2, 3), got {L.shape}")
    order = int(round(np.sqrt(L.shape[0])))
    if order * order != L.shape[0] or not 1 <= order <= 8:
        raise ParameterError("light", f"{L.shape[0]} coefficients is not order**2 for an order 1..8")
    out = np.empty(p.shape[:2] + (3,), np.float32)
    for f in range(len(p)):
        blockers = proxy(f) if callable(proxy) else proxy
        coarse = proxy_mesh(f) if callable(proxy_mesh) else proxy_mesh
        t = raster_transfer(
            p[f], n[f], faces, order, radius=radius, proxy=blockers, proxy_mesh=coarse, albedo=albedo, size=size,
            lut_size=lut_size,
        )  # fmt: skip
        out[f] = relight(t, L)
    return out


__all__ = ["self_shadow_frames"]
