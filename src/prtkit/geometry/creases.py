"""Hard edges: the normals computed for a mesh without its own are split at a crease angle.

A box without normals used to get one normal per corner, 54 degrees off each of its faces (a dark lens on a
floor where it meets a wall).  :func:`split_creases` gives the vertices on edges whose faces meet at more
than the crease angle one copy per smoothing group, after the mesh's own vertices, so that
angle-weighted normals (:func:`prtkit.geometry.mesh.angle_weighted_normals`) are smooth within a group and
hard across the edge.  :func:`prtkit.geometry.mesh.finish_mesh` calls it for every mesh format.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from .params import CREASE_ANGLE_RANGE, DEFAULT_CREASE_ANGLE

#: Faces (or pairs) per slice of the passes over a whole mesh: tens of MB of temporaries at most.
_ROWS = 1 << 15


def _slices(n: int):
    return ((a, min(n, a + _ROWS)) for a in range(0, n, _ROWS))


def _unit_normals(p: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals of the triangles with corners ``p`` (F, 3, 3); zero for a zero-area one."""
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(length[:, None] > 0, n / np.where(length > 0, length, 1.0)[:, None], 0.0)


def check_crease_angle(value) -> float:
    """``value`` (degrees) as a float in :data:`CREASE_ANGLE_RANGE`; ParameterError naming ``crease_angle``.

    >>> from prtkit.geometry.creases import check_crease_angle
    >>> check_crease_angle(30)
    30.0
    >>> check_crease_angle(200)
    Traceback (most recent call last):
    prtkit.errors.ParameterError: crease_angle: must be 0..180 degrees, got 200
    """
    lo, hi = CREASE_ANGLE_RANGE
    real = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not real or not lo <= float(value) <= hi:  # NaN fails the comparison
        raise ParameterError("crease_angle", f"must be {lo:g}..{hi:g} degrees, got {value!r}")
    return float(value)


def split_creases(pos, f, degenerate, normals, angle: float) -> np.ndarray:
    """Re-index ``f`` in place so that the corners of each smoothing group of a vertex share one vertex;
    returns the source vertex of each new one (vertex ``len(pos) + k`` copies ``source[k]``).

    The corners of a vertex are in one group when a chain of faces joins them, each pair of neighbours
    sharing an edge at the vertex and meeting at ``angle`` degrees or less.  The group of the vertex's
    first corner (in face order) keeps the vertex; the others get new vertices, ordered by source vertex
    and then by first corner: the same split every run.  Only the vertices where some face's normal is
    more than half the angle from the smooth vertex normal ``normals`` can have a crease (two faces
    farther apart than the angle cannot both be within half of it of one direction), so a smooth mesh
    costs one pass over its faces and no more memory.

    Two faces folded at 90 degrees, split at 60: the two vertices of the fold get one copy each:

    >>> import numpy as np
    >>> from prtkit.geometry.creases import split_creases
    >>> from prtkit.geometry.mesh import angle_weighted_normals
    >>> p, f = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]), np.array([[0, 1, 2], [0, 3, 1]])
    >>> sorted(split_creases(p, f, np.zeros(2, bool), angle_weighted_normals(p, f), 60.0).tolist())
    [0, 1]
    >>> int(f.max())  # f re-indexed in place: the copies are vertices 4 and 5
    5
    """
    none = np.zeros(0, np.int64)
    if angle >= CREASE_ANGLE_RANGE[1] or len(f) == 0:
        return none
    n_vertices = len(pos)
    half = math.cos(math.radians(angle) / 2) + 1e-9  # a little wide: rounding never hides a crease
    candidate = np.zeros(n_vertices, bool)
    for a, b in _slices(len(f)):
        fa = f[a:b][~degenerate[a:b]]
        fn = _unit_normals(pos[fa])
        for c in range(3):
            candidate[fa[np.einsum("ij,ij->i", fn, normals[fa[:, c]]) < half, c]] = True
    if not candidate.any():
        return none
    touched = np.zeros(len(f), bool)
    for a, b in _slices(len(f)):
        touched[a:b] = candidate[f[a:b]].any(axis=1)
    sub = np.flatnonzero(touched)  # every face around a candidate vertex: its whole fan
    fs = f[sub]
    fn_sub = np.empty((len(sub), 3))
    for a, b in _slices(len(sub)):
        fn_sub[a:b] = _unit_normals(pos[fs[a:b]])
    flat_sub = degenerate[sub]
    rows, slots = np.nonzero(candidate[fs])  # the corners at candidate vertices, in corner order
    vert = fs[rows, slots]
    n_corners = len(rows)
    # Two corners of one vertex are neighbours across an edge (vertex, other end) both their faces have:
    # equal keys, next to each other once sorted (entry k and k + n_corners are corner k's two edges).
    key = np.concatenate([vert * n_vertices + fs[rows, (slots + 1) % 3], vert * n_vertices + fs[rows, (slots + 2) % 3]])
    del fs
    order = np.argsort(key, kind="stable")
    key = key[order]
    same = np.flatnonzero(key[1:] == key[:-1])
    del key
    i, j = order[same] % n_corners, order[same + 1] % n_corners
    del order, same
    keep = np.empty(len(i), bool)
    cos_angle = math.cos(math.radians(angle)) - 1e-12  # a little wide: a flat pair is never split
    for a, b in _slices(len(i)):
        fi, fj = rows[i[a:b]], rows[j[a:b]]
        keep[a:b] = (np.einsum("ij,ij->i", fn_sub[fi], fn_sub[fj]) >= cos_angle) | flat_sub[fi] | flat_sub[fj]
    del fn_sub
    label = _components(n_corners, i[keep], j[keep])  # each corner's group: its first corner
    del i, j, keep
    flat = flat_sub[rows]
    area = np.zeros(n_corners, bool)
    area[label[~flat]] = True  # groups with a face of non-zero area (the others stay with the vertex)
    first = np.full(n_vertices, n_corners)
    np.minimum.at(first, vert[~flat], np.flatnonzero(~flat))
    has = first[vert] < n_corners
    primary = label[np.minimum(first[vert], n_corners - 1)]
    move = has & area[label] & (label != primary)
    if not move.any():
        return none
    groups = np.unique(label[move])
    groups = groups[np.lexsort((groups, vert[groups]))]
    new = np.empty(n_corners, np.int64)
    new[groups] = n_vertices + np.arange(len(groups))
    f[sub[rows[move]], slots[move]] = new[label[move]]
    return vert[groups]


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected components of ``n`` nodes joined by the pairs (i, j): each node's smallest node."""
    label = np.arange(n)
    while True:
        low = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, low)
        np.minimum.at(new, j, low)
        while not np.array_equal(jumped := new[new], new):
            new = jumped
        if np.array_equal(new, label):
            return label
        label = new


__all__ = ["DEFAULT_CREASE_ANGLE", "CREASE_ANGLE_RANGE", "check_crease_angle", "split_creases"]
