"""A dynamic object lit by a probe grid: placed along a path, shaded per vertex (docs/probes.md, "Render").

An object that moves through the baked scene (a ball, a character) is not in the bake: each of its
vertices x with unit normal n gets the irradiance E(x, n) of :func:`prtkit.kinds.probes.probe_irradiance`
and, as a diffuse surface of albedo a, the exit radiance

    B(x) = a E(x, n) / pi

(docs/conventions.md: prtkit's diffuse transfer includes a / pi, so a white surface under a constant unit
radiance in an open sky, E = pi, reflects exactly 1).  The object does not shadow itself or the scene.

:func:`place_object` puts a mesh's bounding-box centre at a point, scaled to a bounding radius;
:func:`path_points` samples a polyline evenly by arc length (the frames of an animation along it).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError
from .model import ProbeBake
from .shade import probe_irradiance

#: The albedo of an object whose mesh has none (linear RGB): a light grey.
DEFAULT_ALBEDO = (0.8, 0.8, 0.8)


def _albedo(albedo, n: int) -> np.ndarray:
    a = np.asarray(DEFAULT_ALBEDO if albedo is None else albedo, dtype=np.float64)
    if a.ndim == 1 and a.shape == (3,):
        a = np.broadcast_to(a, (n, 3))
    if a.shape != (n, 3) or not np.all(np.isfinite(a)) or a.min() < 0 or a.max() > 1:
        raise ParameterError(
            "albedo", f"expected R,G,B (or (N, 3)) linear values in 0..1, got shape {np.shape(albedo)}"
        )
    return a


def object_radiance(
    bake: ProbeBake,
    incident,
    points,
    normals,
    albedo=None,
    *,
    window: str = "none",
    width: float | None = None,
    leak: str = "chebyshev",
) -> np.ndarray:
    """Exit radiance B (N, 3) = albedo E / pi of a diffuse object's vertices ``points`` (N, 3) with unit
    ``normals``, lit by the probes' ``incident`` SH (P, n^2, 3); ``albedo`` R,G,B or (N, 3) in 0..1
    (default :data:`DEFAULT_ALBEDO`); ``window``, ``width`` and ``leak`` as :func:`probe_irradiance`."""
    e = probe_irradiance(bake, incident, points, normals, window=window, width=width, leak=leak)
    return _albedo(albedo, len(e)) * e / math.pi


def place_object(positions, at, radius: float) -> np.ndarray:
    """``positions`` (V, 3) moved so that their bounding-box centre is at ``at`` (3,) and scaled (uniformly,
    so normals keep their directions) to the bounding radius ``radius`` (the largest distance from that
    centre): (V, 3) float64."""
    p = np.asarray(positions, dtype=np.float64)
    c = np.asarray(at, dtype=np.float64).reshape(-1)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ParameterError("positions", f"expected finite (V, 3), got shape {p.shape}")
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ParameterError("at", f"expected a finite point X,Y,Z, got {np.shape(at)}")
    if not (radius > 0 and math.isfinite(radius)):
        raise ParameterError("radius", f"must be a positive number, got {radius!r}")
    mid = (p.min(0) + p.max(0)) / 2.0
    r = float(np.sqrt(((p - mid) ** 2).sum(1)).max())
    return (p - mid) * (radius / r if r > 0 else 1.0) + c


def path_points(path, frames: int) -> np.ndarray:
    """``frames`` points (F, 3) evenly spaced by arc length along the polyline ``path`` (K, 3), first and
    last included (a one-point path: that point ``frames`` times)."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0 or not np.all(np.isfinite(pts)):
        raise ParameterError("path", "expected one or more finite points X,Y,Z")
    if frames < 1:
        raise ParameterError("frames", f"must be >= 1, got {frames}")
    seg = np.sqrt((np.diff(pts, axis=0) ** 2).sum(1))
    total = float(seg.sum())
    if len(pts) == 1 or total == 0.0:
        return np.repeat(pts[:1], frames, axis=0)
    s = np.linspace(0.0, total, frames) if frames > 1 else np.zeros(1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return np.stack([np.interp(s, cum, pts[:, a]) for a in range(3)], axis=1)
