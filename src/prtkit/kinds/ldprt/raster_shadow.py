"""``prtkit relight LDPRT --deform POSE --self-shadow rasterize``: the pose's own shadows, rasterised per vertex
(Kautz, Lehtinen & Aila 2004) instead of the bake's rotated lobes (docs/ldprt.md)."""

from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from ...geometry.cluster import cluster_faces
from ...relight.self_shadow import self_shadow_frames
from ...transfer.hemi_raster import raster_transfer
from .model import LdprtBake, ldprt_as_bake
from .params import DEFAULT_PROXY_FACES, PROXY_FACES_RANGE, PROXY_RADIUS_OF_EDGE, RASTER_PROXY


def check_proxy(raster_proxy: str, proxy_faces: int) -> None:
    """ParameterError naming ``raster_proxy`` or ``proxy_faces`` unless they are one of :data:`RASTER_PROXY`
    and an integer in :data:`PROXY_FACES_RANGE`.

    >>> check_proxy("mesh", 2)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: proxy_faces: expected an integer in 4..1000000, got 2
    """
    if raster_proxy not in RASTER_PROXY:
        raise ParameterError("raster_proxy", f"expected one of {', '.join(RASTER_PROXY)}, got {raster_proxy!r}")
    lo, hi = PROXY_FACES_RANGE
    if isinstance(proxy_faces, bool) or not isinstance(proxy_faces, (int, np.integer)) or not lo <= proxy_faces <= hi:
        raise ParameterError("proxy_faces", f"expected an integer in {lo}..{hi}, got {proxy_faces!r}")


def proxy_faces_of(b: LdprtBake, raster_proxy: str = "none", proxy_faces: int = DEFAULT_PROXY_FACES):
    """The far proxy's triangles (Q, 3) int64 indexing the bake's vertices (None for ``"none"``): the vertex
    clustering of the rest pose (positions and normals) to at most ``proxy_faces`` triangles.  Any pose of
    the bake's vertices poses the proxy: ``proxy_mesh=(posed_positions, faces)``."""
    check_proxy(raster_proxy, proxy_faces)
    if raster_proxy == "none":
        return None
    return cluster_faces(b.positions, b.faces, int(proxy_faces), b.normals)


def proxy_radius(b: LdprtBake, radius: float | None, faces) -> float | None:
    """The cut-off radius with a proxy (``faces`` of :func:`proxy_faces_of`, or None): :func:`raster_radius`,
    else (a proxy, no radius anywhere) :data:`PROXY_RADIUS_OF_EDGE` times the median longest edge of the
    proxy's triangles in the rest pose."""
    r = raster_radius(b, radius)
    if r is None and faces is not None and len(faces):
        corners = np.asarray(b.positions, np.float64)[faces]
        longest = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(1)
        r = PROXY_RADIUS_OF_EDGE * float(np.median(longest))
    return r if r is None or r > 0 else None


def bake_albedo(b: LdprtBake, radius: float | None, proxy_faces=None) -> np.ndarray | None:
    """The albedo (V, C) the bake's lobes carry, or None for albedo 1 (``meta`` albedo "1").

    Another albedo (mesh colours, an override) is not stored apart from the lobes: it is read back as the
    ratio of the rest pose's DC transfer to the rasterised rest pose's (with the far proxy ``proxy_faces``
    of :func:`proxy_faces_of`, if any), clipped to [0, 1].
    """
    src = b.meta.get("source_meta", {}) if isinstance(b.meta.get("source_meta"), dict) else {}
    if src.get("albedo", "1") == "1":
        return None
    rest = ldprt_as_bake(b).transfer[:, :, 0].astype(np.float64)
    coarse = None if proxy_faces is None else (b.positions, proxy_faces)
    raster = raster_transfer(b.positions, b.normals, b.faces, 1, radius=radius, proxy_mesh=coarse)
    # (V, 1), against the lobes' (V, C); a (V,) would broadcast to V x V
    raster = raster[:, :, 0].astype(np.float64)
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


def raster_radiance(
    b: LdprtBake,
    light,
    positions,
    normals,
    radius: float | None = None,
    *,
    raster_proxy: str = "none",
    proxy_faces: int = DEFAULT_PROXY_FACES,
) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a pose (positions, normals (V, 3)) of ``b``'s mesh, shadowed by its own
    posed triangles within ``radius`` (default: the source bake's ``max_distance``, else every triangle).

    ``raster_proxy="mesh"``: the triangles beyond the radius are stood in for by a coarse copy of the mesh
    (:func:`proxy_faces_of`, at most ``proxy_faces`` triangles) in the same pose, the paper's near/far split;
    without a radius from either place the radius is then :data:`PROXY_RADIUS_OF_EDGE` times the proxy's median
    longest edge.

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
    coarse = proxy_faces_of(b, raster_proxy, proxy_faces)
    r = proxy_radius(b, radius, coarse)
    p = np.asarray(positions, np.float64)[None]
    n = np.asarray(normals, np.float64)[None]
    mesh = None if coarse is None else (p[0], coarse)
    return self_shadow_frames(p, n, b.faces, light, radius=r, proxy_mesh=mesh, albedo=bake_albedo(b, r, coarse))[0]


__all__ = [
    "DEFAULT_PROXY_FACES",
    "PROXY_FACES_RANGE",
    "PROXY_RADIUS_OF_EDGE",
    "RASTER_PROXY",
    "bake_albedo",
    "check_proxy",
    "proxy_faces_of",
    "proxy_radius",
    "raster_radiance",
    "raster_radius",
]
