"""Polygons to triangles in the orders trimesh uses, so the fast readers give trimesh's faces exactly.

Two orders exist in trimesh (``process=False``), and which applies depends on the format:

* :func:`grouped` -- ``trimesh.geometry.triangulate_quads``, used for PLY and OFF faces and for OBJ
  faces that all have the same number of corners: the triangles first (in file order), then the
  first half ``(0, 1, 2)`` of every quad, then the second halves ``(2, 3, 0)``, then the polygons of
  five or more corners as fans ``(0, i + 1, i + 2)``, polygon after polygon.
* :func:`in_file_order` -- the loop of trimesh's OBJ reader for faces of mixed sizes: each face's
  triangles where the face is, a quad as ``(0, 1, 2), (2, 3, 0)``, larger polygons as fans.

Both take the corner count of each face and return (T, 3) indices into the flat array of corners
(the faces' corners one after another).  Every count must be at least 3 (the callers leave smaller
faces to trimesh, which drops them).
"""

from __future__ import annotations

import numpy as np


def _fans(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Fan triangles (s, s + i + 1, s + i + 2) of faces starting at corner ``starts``, face after face."""
    n_tri = counts - 2
    s = np.repeat(starts, n_tri)
    i = np.arange(len(s)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    return np.stack([s, s + i + 1, s + i + 2], 1)


def _starts(counts: np.ndarray) -> np.ndarray:
    return np.cumsum(counts) - counts


def grouped(counts: np.ndarray) -> np.ndarray:
    """Corner indices (T, 3) of ``trimesh.geometry.triangulate_quads`` (triangles, quad halves, fans).

    A triangle then a quad (corners 3..6): the triangle, then the quad's halves (0, 1, 2) and (2, 3, 0):

    >>> from prtkit.geometry.polygons import grouped
    >>> grouped([3, 4]).tolist()
    [[0, 1, 2], [3, 4, 5], [5, 6, 3]]
    """
    counts = np.asarray(counts, np.int64)
    starts = _starts(counts)
    tri = starts[counts == 3]
    quad = starts[counts == 4]
    parts = [tri[:, None] + np.arange(3)]
    parts += [quad[:, None] + np.array([0, 1, 2]), quad[:, None] + np.array([2, 3, 0])]
    big = counts > 4
    parts.append(_fans(starts[big], counts[big]))
    return np.concatenate(parts).astype(np.int64)


def in_file_order(counts: np.ndarray) -> np.ndarray:
    """Corner indices (T, 3) of trimesh's OBJ loop for mixed faces: fans, except a quad's (2, 3, 0).

    >>> from prtkit.geometry.polygons import in_file_order
    >>> in_file_order([4, 3]).tolist()
    [[0, 1, 2], [2, 3, 0], [4, 5, 6]]
    """
    counts = np.asarray(counts, np.int64)
    starts = _starts(counts)
    out = _fans(starts, counts)
    # The second triangle of each quad: (2, 3, 0) where a fan has (0, 2, 3).
    first = np.cumsum(counts - 2) - (counts - 2)
    second = first[counts == 4] + 1
    s = starts[counts == 4]
    out[second] = np.stack([s + 2, s + 3, s], 1)
    return out
