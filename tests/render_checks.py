"""What the render tests share: the vertices whose pixel shows them (tests/runtimes, tests/kinds)."""

from __future__ import annotations

import numpy as np


def visible_vertices(camera, positions, depth, tol):
    """Vertices whose pixel's depth buffer holds the vertex's own eye distance (within ``tol``,
    world units: the surface under the pixel centre is a sub-pixel step away), away from
    silhouettes (the 3x3 neighbourhood is covered) and the border."""
    xy, z, front = camera.project(positions)
    j, i = np.floor(xy[:, 0]).astype(int), np.floor(xy[:, 1]).astype(int)
    h, w = depth.shape
    inside = front & (i >= 1) & (i < h - 1) & (j >= 1) & (j < w - 1)
    n, f = camera.near, camera.far

    def eye_z(d):  # window depth -> eye-space distance (inverse of the GL perspective depth)
        return 2 * n * f / (f + n - (2 * d - 1) * (f - n))

    ok = np.zeros(len(positions), bool)
    idx = np.nonzero(inside)[0]
    d = depth[i[idx], j[idx]]
    nb = np.max([depth[i[idx] + di, j[idx] + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1)], axis=0)
    ok[idx] = (np.abs(eye_z(d) - eye_z(z[idx])) < tol) & (nb < 1.0)
    return ok, i, j
