"""A light source's light on itself: the glow of its emissive surface and its own emitters lighting the rest of
it (the inside of a lampshade), per vertex in its own frame.

Source radiance fields (:mod:`prtkit.transfer.source_field`, Zhou et al. 2005) carry a source's light to *other*
objects.  A rigid source also shows two things of its own, both fixed in its frame, so baked once:

* **glow**: a vertex of an emissive triangle shows the emission, the area-weighted mean of its triangles'
  (``emissiveFactor`` x strength; a non-emissive triangle counts 0, so a vertex on the border of a lamp's
  bulb and its socket glows by the emissive share of its area);
* **self-lighting**: at each vertex, the exit radiance per unit albedo from the source's own emitters,
  E / pi = (1 / pi) int L_self(w) max(n . w, 0) dw, estimated with ``rays`` cosine-distributed directions
  about the vertex normal (a fixed spherical-Fibonacci pattern, no seed): L_self is the emission where the
  first hit is the front of an emissive triangle (either side of a double-sided one) and 0 elsewhere, so the
  source's own shade blocks it.  E / pi = (1 / M) sum_j L(w_j); the hits are counted per distinct emission
  (exact integers; per-corner emission, a texture: each ray its hit point's radiance, summed in the rays'
  order), so the bytes depend on the mesh, the emission and ``rays`` alone.

Neither is shadowed by other objects (a blocker inside the shade does not darken its inside): said in
docs/dynamic.md.

Example
-------
A vertex at the centre of the floor of a closed box whose inside is all emissive (radiance 2) sees emission
in every direction: E / pi = 2.

>>> import numpy as np, trimesh
>>> box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
>>> inward = box.faces[:, ::-1]  # facing inside
>>> pts = np.array([[0.0, -0.5 + 1e-4, 0.0]]); up = np.array([[0.0, 1.0, 0.0]])
>>> light = self_lighting(box.vertices, inward, np.full((12, 3), 2.0), pts, up, rays=64)
>>> light.round(6).tolist()
[[2.0, 2.0, 2.0]]
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..geometry.raycast import RayScene
from .shadow_field import complete_frame
from .source_field import check_emission, corner_radiance, emission_groups, emitting_group, hit_barycentrics

#: Rays per vertex of :func:`self_lighting` (the CLI's default).
SELF_LIGHT_RAYS = 256
#: How far above the surface (times the mesh's bounding-box diagonal) the rays start.
OFFSET = 1e-5


def vertex_glow(positions, faces, emission) -> np.ndarray:
    """(V, 3): each vertex's area-weighted mean emission over its triangles (non-emissive triangles count 0);
    ``emission`` (F, 3) per face or (F, 3, 3) per corner (a texture: each triangle gives the vertex its corner's).

    >>> vertex_glow(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]), [[0, 1, 2], [1, 3, 2]],
    ...             [[4.0, 2, 0], [0, 0, 0]]).tolist()
    [[4.0, 2.0, 0.0], [2.0, 1.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
    """
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    e = np.asarray(emission, dtype=np.float64)
    corner = e if e.ndim == 3 else np.broadcast_to(e[:, None, :], (len(e), 3, 3))
    area = 0.5 * np.linalg.norm(np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]]), axis=1)
    weight = np.zeros(len(pos))
    glow = np.zeros((len(pos), 3))
    for k in range(3):  # corners in order, each a bincount (one fixed order)
        weight += np.bincount(tri[:, k], area, len(pos))
        glow += np.stack([np.bincount(tri[:, k], area * corner[:, k, c], len(pos)) for c in range(3)], axis=1)
    return np.where(weight[:, None] > 0, glow / np.where(weight > 0, weight, 1.0)[:, None], 0.0)


def _cosine_pattern(rays: int) -> np.ndarray:
    """(M, 3) cosine-distributed unit directions about +Z: spherical-Fibonacci azimuths, sin^2 theta uniform."""
    i = np.arange(rays, dtype=np.float64)
    u = (i + 0.5) / rays
    phi = 2.0 * np.pi * ((i * 0.6180339887498949) % 1.0)
    r = np.sqrt(u)
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1.0 - u)], axis=1)


def self_lighting(
    positions,
    faces,
    emission,
    points,
    normals,
    rays: int = SELF_LIGHT_RAYS,
    double_sided=None,
    block: int | None = None,
) -> np.ndarray:
    """(N, 3): exit radiance per unit albedo at ``points`` (N, 3) with unit ``normals`` (N, 3) from the mesh's own
    emitters (module docstring).  ParameterError naming ``rays`` (1..65536) or ``emission``."""
    if isinstance(rays, bool) or not isinstance(rays, (int, np.integer)) or not 1 <= rays <= 65536:
        raise ParameterError("rays", f"must be an integer 1..65536, got {rays!r}")
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    e, two = check_emission(emission, len(tri), double_sided, corners=True)
    per_corner = e.ndim == 3
    rad, group = emission_groups(e.max(axis=1) if per_corner else e)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    scene = RayScene(pos, tri)
    _ = scene.face_normal  # computed once here, not per block
    pattern = _cosine_pattern(int(rays))
    lift = OFFSET * float(np.linalg.norm(pos.max(0) - pos.min(0)))
    out = np.zeros((len(pts), 3))
    block = block or max(1, (1 << 20) // int(rays))  # about a million rays a block, whatever ``rays``
    for lo in range(0, len(pts), block):
        hi = min(lo + block, len(pts))
        n = nrm[lo:hi]
        t1, t2 = complete_frame(n)
        px, py, pz = pattern[None, :, 0], pattern[None, :, 1], pattern[None, :, 2]
        d = np.stack(
            [(px * t1[:, None, k] + py * t2[:, None, k]) + pz * n[:, None, k] for k in range(3)], axis=-1
        )  # each component three products in written order
        flat = d.reshape(-1, 3)
        origin = np.repeat(pts[lo:hi] + lift * n, rays, axis=0)
        prim, g = emitting_group(scene, origin, flat, group, two)
        lit = g >= 0
        row = np.repeat(np.arange(hi - lo, dtype=np.int64), rays)
        if per_corner:  # a texture: each ray its hit point's radiance, summed in the rays' order
            at = np.flatnonzero(lit)
            u, v = hit_barycentrics(origin[at], flat[at], pos[tri[prim[at]]])
            radiance = corner_radiance(e, prim[at], u, v)
            sums = [np.bincount(row[at], radiance[:, c], hi - lo) for c in range(3)]
            out[lo:hi] = np.stack(sums, axis=1) / rays
            continue
        counts = np.bincount(row[lit] * len(rad) + g[lit], minlength=(hi - lo) * len(rad)).reshape(hi - lo, len(rad))
        acc = np.zeros((hi - lo, 3))
        for j in range(len(rad)):  # one fixed order, elementwise
            acc += counts[:, j, None] * rad[j][None, :]
        out[lo:hi] = acc / rays
    return out


__all__ = ["OFFSET", "SELF_LIGHT_RAYS", "self_lighting", "vertex_glow"]
