"""``prtkit relight LDPRT --deform POSE --self-shadow rasterize``: the pose's own shadows, rasterised per vertex
(Kautz, Lehtinen & Aila 2004) instead of the bake's rotated lobes (docs/ldprt.md)."""

from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from ...relight.self_shadow import self_shadow_frames
from ...transfer.hemi_raster import raster_transfer
from .model import LdprtBake, ldprt_as_bake


def bake_albedo(b: LdprtBake, radius: float | None) -> np.ndarray | None:
    """The albedo (V, C) the bake's lobes carry, or None for albedo 1 (``meta`` albedo "1").

    Another albedo (mesh colours, an override) is not stored apart from the lobes: it is read back as the
    ratio of the rest pose's DC transfer to the rasterised rest pose's, clipped to [0, 1].
    """
    src = b.meta.get("source_meta", {}) if isinstance(b.meta.get("source_meta"), dict) else {}
    if src.get("albedo", "1") == "1":
        return None
    rest = ldprt_as_bake(b).transfer[:, :, 0].astype(np.float64)
    raster = raster_transfer(b.positions, b.normals, b.faces, 1, radius=radius)[:, 0, 0].astype(np.float64)
    return np.clip(rest / np.maximum(raster, 1e-6), 0.0, 1.0)


def raster_radius(b: LdprtBake, radius: float | None) -> float | None:
    """The cut-off distance of rasterised shadows: ``radius``, else the source bake's ``max_distance``, else
    None (every triangle); ParameterError unless it is a finite distance > 0.

    Examples
    --------
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> raster_radius(b, None), raster_radius(b, 0.5)
    (None, 0.5)
    >>> raster_radius(b, -1.0)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: radius: expected a distance > 0, got -1.0
    """
    r = radius if radius is not None else b.meta.get("max_distance")
    if r is not None and not (isinstance(r, (int, float)) and np.isfinite(r) and r > 0):
        raise ParameterError("radius", f"expected a distance > 0, got {r!r}")
    return None if r is None else float(r)


def raster_radiance(b: LdprtBake, light, positions, normals, radius: float | None = None) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a pose (positions, normals (V, 3)) of ``b``'s mesh, shadowed by its own
    posed triangles within ``radius`` (default: the source bake's ``max_distance``, else every triangle).

    Examples
    --------
    An unshadowed quad lit by a DC-only light: Y00 * L00 in every channel.

    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> ax, z = np.tile([0, 1.0, 0], (4, 1, 1)), np.ones((4, 1, 1, 2))
    >>> b = LdprtBake(corners, ax[:, 0], np.array([[0, 2, 1], [0, 3, 2]]), ax, z, np.full(4, -1), 2, "shadowed")
    >>> L = np.zeros((4, 3)); L[0] = 1.0
    >>> np.round(raster_radiance(b, L, b.positions, b.normals)[0].astype(float), 3).tolist()
    [0.282, 0.282, 0.282]
    """
    r = raster_radius(b, radius)
    p = np.asarray(positions, np.float64)[None]
    n = np.asarray(normals, np.float64)[None]
    return self_shadow_frames(p, n, b.faces, light, radius=r, albedo=bake_albedo(b, r))[0]


__all__ = ["bake_albedo", "raster_radiance", "raster_radius"]
