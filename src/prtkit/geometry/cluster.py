"""A coarse copy of a mesh by vertex clustering (Rossignac & Borrel 1993), for far-field shadow proxies.

The vertices are binned in a uniform grid over the mesh's bounding box, and, when normals are given, by the
dominant axis of their normal (six bins: the two sides of a thin wall stay apart instead of collapsing into
an edge).  Each bin keeps one of its own vertices, the one nearest its mean position (ties: the lowest
index), and every triangle is carried to its corners' kept vertices; triangles whose corners fall into
fewer than three bins vanish, and of triangles with the same three corners the first stays.  The grid is
the finest of a binary search over cells per axis that leaves at most ``max_faces`` triangles.

Because the kept vertices are vertices of the mesh, the coarse faces index the fine vertex array: a pose
of the fine mesh (skinned, deformed, with the same vertices in order) is a pose of the coarse one, with
exactly the fine vertices' skinning weights.  :func:`prtkit.transfer.hemi_raster.raster_masks`'s
``proxy_mesh=(posed_positions, coarse_faces)`` takes it as it is.

>>> import numpy as np
>>> u = np.linspace(0.0, 1.0, 9)
>>> grid = np.stack(np.meshgrid(u, u, indexing="ij"), -1).reshape(-1, 2)
>>> pos = np.column_stack([grid[:, 0], np.zeros(81), grid[:, 1]])
>>> q = np.arange(81).reshape(9, 9)[:-1, :-1].ravel()
>>> faces = np.vstack([np.stack([q, q + 1, q + 9], 1), np.stack([q + 1, q + 10, q + 9], 1)])
>>> coarse = cluster_faces(pos, faces, 32)
>>> len(faces), len(coarse) <= 32, bool(np.isin(coarse, np.arange(81)).all())
(128, True, True)
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

#: The finest grid the search tries, in cells along the bounding box's longest axis.
MAX_CELLS = 1 << 12


def _normal_bins(normals: np.ndarray) -> np.ndarray:
    """0..5: the axis of each normal's largest component (0, 1, 2) and its sign (+3 when negative)."""
    axis = np.argmax(np.abs(normals), axis=1)
    negative = normals[np.arange(len(normals)), axis] < 0.0
    return axis + 3 * negative


def cluster_vertices(positions, cells: int, normals=None) -> np.ndarray:
    """Each vertex's kept vertex (V,) int64 on a grid of ``cells`` cells along the longest bounding-box axis
    (cubic cells), bins split by normal direction when ``normals`` (V, 3) are given (module docstring)."""
    p = np.asarray(positions, np.float64)
    lo = p.min(0)
    extent = float((p.max(0) - lo).max())
    size = extent / cells if extent > 0.0 else 1.0
    ijk = np.minimum(((p - lo) / size).astype(np.int64), cells - 1)
    dims = ijk.max(0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    if normals is not None:
        key = key * 6 + _normal_bins(np.asarray(normals, np.float64))
    _, bin_of = np.unique(key, return_inverse=True)
    bin_of = bin_of.ravel()
    count = np.bincount(bin_of).astype(np.float64)
    mean = np.stack([np.bincount(bin_of, p[:, a]) for a in range(3)], 1) / count[:, None]
    d = p - mean[bin_of]
    dist = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]  # written order: ties break alike on any CPU
    # the nearest vertex of each bin, lowest index first among equals: sort by (bin, distance, index)
    order = np.lexsort((np.arange(len(p)), dist, bin_of))
    first = np.ones(len(p), bool)
    first[1:] = bin_of[order][1:] != bin_of[order][:-1]
    rep = np.empty(int(bin_of.max()) + 1, np.int64)
    rep[bin_of[order][first]] = order[first]
    out: np.ndarray = rep[bin_of]
    return out


def collapse_faces(faces, kept) -> np.ndarray:
    """``faces`` (F, 3) carried to the kept vertices ``kept`` (V,): the triangles left with three distinct
    corners, the first of each set of corners, in their original order and winding."""
    f = np.asarray(kept)[np.asarray(faces, np.int64)]
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    f = f[ok]
    if len(f) == 0:
        return np.zeros((0, 3), np.int64)
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    out: np.ndarray = f[np.sort(first)]
    return out


def cluster_faces(positions, faces, max_faces: int, normals=None) -> np.ndarray:
    """The coarse copy's triangles (Q, 3) int64, Q <= ``max_faces``, indexing ``positions`` (V, 3): the finest
    vertex clustering (module docstring) that leaves at most ``max_faces`` triangles; ``faces`` (F, 3) int
    themselves when F <= max_faces.  ParameterError naming ``max_faces`` unless it is an integer >= 1."""
    if isinstance(max_faces, bool) or not isinstance(max_faces, (int, np.integer)) or max_faces < 1:
        raise ParameterError("max_faces", f"expected an integer >= 1, got {max_faces!r}")
    f = np.asarray(faces, np.int64)
    if len(f) <= max_faces:
        return f.copy()
    best = np.zeros((0, 3), np.int64)
    lo, hi = 1, MAX_CELLS  # cells per axis: the face count grows with them (as a rule; each try is checked)
    while lo <= hi:
        mid = (lo + hi) // 2
        got = collapse_faces(f, cluster_vertices(positions, mid, normals))
        if len(got) <= max_faces:
            if len(got) > len(best):  # the face count is not monotone in the cells at small budgets: keep the most
                best = got
            lo = mid + 1
        else:
            hi = mid - 1
    return best


__all__ = ["MAX_CELLS", "cluster_faces", "cluster_vertices", "collapse_faces"]
