"""A skinned LDPRT animation shaded per frame on the CPU: the bake's rotated lobes (Sloan, Luna & Snyder 2005)
or each pose's own shadows rasterised per vertex (Kautz, Lehtinen & Aila 2004; docs/ldprt.md, "Animated
self-shadow by rasterisation").

:func:`skin_frames` poses the rest mesh at each time by linear blend skinning, as the vertex shader
prt_ldprt.vert and the viewer do (``uJoints[j]`` = world(joint j, t) @ inverse bind, the 4 x 4 blended by
WEIGHTS_0, normals and tangents by its 3 x 3 and renormalised); :func:`animate_ldprt` shades those poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from ...geometry.tangents import frames_from_tangents
from ...relight.ldprt import relight_ldprt
from ...relight.self_shadow import self_shadow_frames
from .model import pose_frames
from .raster_shadow import DEFAULT_PROXY_FACES, bake_albedo, check_proxy, proxy_faces_of, proxy_radius
from .skin import AnimatedLdprt, joint_matrices
from .skin_files import skinned_pose

#: What shades each frame: the bake's own lobes turned with the skinned frames, or the posed triangles
#: rasterised into each vertex's hemisphere.
SELF_SHADOW = ("lobes", "rasterize")


@dataclass
class LdprtFrames:
    """Shaded frames of a skinned LDPRT animation, the arrays ``prtkit animate`` writes: radiance (F, V, 3)
    float32, positions (F, V, 3) float64 (the skinned poses), times (F,) seconds, faces (T, 3) int64."""

    radiance: np.ndarray
    positions: np.ndarray
    times: np.ndarray
    faces: np.ndarray


def skin_frames(anim: AnimatedLdprt, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Skinned positions, unit normals and unit tangents, each (F, V, 3) float64, at ``times`` (F,) seconds.

    Linear blend skinning of the rest pose by :func:`prtkit.kinds.ldprt.skin.joint_matrices` at each time,
    as prt_ldprt.vert does: the tangent is the bake's frame's first column (the shader's ``aTangent``).

    Examples
    --------
    A static bake (no skin) stays in its rest pose:

    >>> from prtkit.kinds.ldprt.model import LdprtBake
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> anim = AnimatedLdprt(b, np.zeros((3, 4), int), np.tile([1.0, 0, 0, 0], (3, 1)), np.zeros(0, int),
    ...                      np.eye(4)[None], None)
    >>> p, n, t = skin_frames(anim, [0.0, 0.5])
    >>> p.shape, bool(np.allclose(p[1], np.eye(3))), bool(np.allclose(n[0], [0, 1, 0]))
    ((2, 3, 3), True, True)
    """
    b = anim.bake
    frames = pose_frames(b)
    t = np.asarray(times, np.float64).reshape(-1)
    out = np.empty((3, len(t), b.n_vertices, 3))
    for f, when in enumerate(t):
        mats = joint_matrices(anim, float(when))
        out[0, f], out[1, f], out[2, f] = skinned_pose(
            anim.joints, anim.weights, mats, b.positions, frames[:, :, 1], frames[:, :, 0]
        )
    return out[0], out[1], out[2]


def animate_ldprt(
    anim: AnimatedLdprt,
    light,
    times,
    *,
    self_shadow: str = "rasterize",
    radius: float | None = None,
    raster_proxy: str = "none",
    proxy_faces: int = DEFAULT_PROXY_FACES,
    quiet: bool = True,
) -> LdprtFrames:
    """Exit radiance of each frame of a skinned LDPRT animation under a distant SH light (order**2, 3).

    ``self_shadow="rasterize"``: each pose's transfer rebuilt from its posed triangles within ``radius`` (default:
    the source bake's ``max_distance``, else every triangle; Kautz et al. 2004), so a bent elbow shadows the
    forearm; ``"lobes"``: the bake's lobes turned with the skinned frames, as ``prtkit render --animate`` shows
    them on the GPU (shadows of the rest pose only).  ``raster_proxy="mesh"`` (rasterize only): beyond the radius
    a coarse copy of the mesh (vertex clustering of the rest pose to at most ``proxy_faces`` triangles, whose
    vertices are mesh vertices and so are skinned with their own weights) shadows instead, posed each frame
    (:func:`prtkit.kinds.ldprt.raster_shadow.raster_radiance`).  The light's order must be the bake's.  A progress bar
    counts the frames unless ``quiet``; Ctrl-C stops between frames.

    Examples
    --------
    An unshadowed static quad under a DC-only light: Y00 * L00 in every channel.

    >>> from prtkit.kinds.ldprt.model import LdprtBake
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> ax, z = np.tile([0, 1.0, 0], (4, 1, 1)), np.ones((4, 1, 1, 2))
    >>> b = LdprtBake(corners, ax[:, 0], np.array([[0, 2, 1], [0, 3, 2]]), ax, z, np.full(4, -1), 2, "shadowed")
    >>> anim = AnimatedLdprt(b, np.zeros((4, 4), int), np.tile([1.0, 0, 0, 0], (4, 1)), np.zeros(0, int),
    ...                      np.eye(4)[None], None)
    >>> L = np.zeros((4, 3)); L[0] = 1.0
    >>> r = animate_ldprt(anim, L, [0.0], self_shadow="rasterize")
    >>> r.radiance.shape, round(float(r.radiance[0, 0, 0]), 3)
    ((1, 4, 3), 0.282)
    """
    from ... import progress

    if self_shadow not in SELF_SHADOW:
        raise ParameterError("self_shadow", f"expected one of {', '.join(SELF_SHADOW)}, got {self_shadow!r}")
    b = anim.bake
    L = np.asarray(light, np.float64)
    if L.shape != (b.order**2, 3):
        raise ParameterError("light", f"expected SH coefficients ({b.order**2}, 3) for the bake's order {b.order}, "
                             f"got {L.shape}")  # fmt: skip
    t = np.asarray(times, np.float64).reshape(-1)
    if len(t) == 0 or not np.all(np.isfinite(t)):
        raise ParameterError("times", "expected one or more finite times in seconds")
    rasterize = self_shadow == "rasterize"
    check_proxy(raster_proxy, proxy_faces)
    if raster_proxy != "none" and not rasterize:
        raise ParameterError("raster_proxy", "a far proxy applies to self_shadow='rasterize' only")
    coarse = proxy_faces_of(b, raster_proxy, proxy_faces) if rasterize else None
    r = proxy_radius(b, radius, coarse) if rasterize else None
    albedo = bake_albedo(b, r, coarse) if rasterize else None
    positions, normals, tangents = skin_frames(anim, t)
    radiance = np.empty(positions.shape, np.float32)
    with progress.progress(len(t), "frames", unit="frame", quiet=quiet) as bar:
        for f in range(len(t)):
            if rasterize:
                mesh = None if coarse is None else (positions[f], coarse)
                radiance[f] = self_shadow_frames(
                    positions[f : f + 1], normals[f : f + 1], b.faces, L, radius=r, proxy_mesh=mesh, albedo=albedo
                )[0]
            else:  # the frame prt_ldprt.vert builds from the skinned normal and tangent
                radiance[f] = relight_ldprt(frames_from_tangents(normals[f], tangents[f]), b.axes, b.coeffs, L)
            bar.update(1)
    return LdprtFrames(radiance, positions, t, np.asarray(b.faces, np.int64))


__all__ = ["SELF_SHADOW", "LdprtFrames", "animate_ldprt", "skin_frames"]
