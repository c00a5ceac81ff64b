"""Per-vertex local frames that deform with a mesh: the frames LDPRT expresses transfer in.

A frame is a rotation F (3, 3) whose columns are (tangent, normal,
bitangent) in the glTF frame, so that the local +Y (the SH polar axis) is
the normal and F maps local directions to world ones; bitangent = tangent x
normal keeps it right-handed (Sloan, Luna & Snyder 2005, section 5: the
transfer is stored in a frame that follows the surface).

The tangent comes from one of two sources:

* texture coordinates (``uv_tangents``: the direction of increasing u,
  Lengyel's per-triangle solve averaged at the vertices), when the mesh has
  them;
* otherwise a fixed neighbouring edge (``edge_neighbours``): each vertex
  picks, once on the rest pose, the adjacent vertex whose edge is the most
  perpendicular to the normal, and its tangent is that edge projected onto
  the tangent plane.  The same neighbour index is used on every deformed
  pose, so the tangent turns with the surface around it.

Either way the tangent is Gram-Schmidt orthogonalised against the normal; a
vertex whose tangent vanishes (no faces, or an edge along the normal) falls
back to the world axis least aligned with its normal.
"""

from __future__ import annotations

import numpy as np


def _fallback_tangent(n: np.ndarray) -> np.ndarray:
    """The world axis least aligned with each normal, made perpendicular to it."""
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    t = axis - np.einsum("vi,vi->v", axis, n)[:, None] * n
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def frames_from_tangents(normals: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Frames (V, 3, 3), columns (tangent, normal, bitangent), from unit normals and rough tangents (V, 3).

    The tangent is orthogonalised against the normal; where it is (nearly)
    parallel to the normal or zero, the fallback axis is used.

    >>> import numpy as np
    >>> from prtkit.geometry.tangents import frames_from_tangents
    >>> f = frames_from_tangents(np.array([[0.0, 0, 1]]), np.array([[2.0, 0, 1]]))
    >>> f[0, :, 0].tolist(), f[0, :, 1].tolist(), bool(np.allclose(f[0].T @ f[0], np.eye(3)))
    ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], True)
    """
    n = np.asarray(normals, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    t = np.asarray(tangents, dtype=np.float64)
    t = t - np.einsum("vi,vi->v", t, n)[:, None] * n
    length = np.linalg.norm(t, axis=1, keepdims=True)
    raw = np.linalg.norm(np.asarray(tangents, dtype=np.float64), axis=1, keepdims=True)
    bad = (length <= 1e-6 * np.maximum(raw, 1e-300)) | (length == 0)
    t = np.where(bad, _fallback_tangent(n), t / np.where(length > 0, length, 1.0))
    b = np.cross(t, n)
    return np.stack([t, n, b], axis=2)


def edge_neighbours(positions: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """For each vertex the adjacent vertex (V,) int64 whose edge is the most perpendicular to its normal.

    Ties go to the lower index, so the choice is deterministic; -1 for a vertex in no face.

    >>> import numpy as np
    >>> from prtkit.geometry.tangents import edge_neighbours
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [9, 9, 9]])
    >>> edge_neighbours(p, np.tile([0.0, 0, 1], (4, 1)), np.array([[0, 1, 2]])).tolist()
    [1, 0, 0, -1]
    """
    p = np.asarray(positions, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    v = len(p)
    out = np.full(v, -1, np.int64)
    if f.size == 0:
        return out
    src = np.concatenate([f[:, 0], f[:, 1], f[:, 2], f[:, 0], f[:, 1], f[:, 2]])
    dst = np.concatenate([f[:, 1], f[:, 2], f[:, 0], f[:, 2], f[:, 0], f[:, 1]])
    e = p[dst] - p[src]
    el = np.linalg.norm(e, axis=1)
    cos = np.abs(np.einsum("ei,ei->e", e, n[src])) / np.where(el > 0, el, 1.0)
    score = np.where(el > 0, cos, 2.0)  # a zero-length edge is the worst choice
    order = np.lexsort((dst, score, src))
    first = np.ones(len(order), bool)
    first[1:] = src[order][1:] != src[order][:-1]
    out[src[order][first]] = dst[order][first]
    return out


def edge_frames(positions: np.ndarray, normals: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """Frames (V, 3, 3) from the fixed neighbour edges of :func:`edge_neighbours` (on this pose's positions).

    >>> import numpy as np
    >>> from prtkit.geometry.tangents import edge_frames
    >>> p = np.array([[0.0, 0, 0], [0, 3, 0]])
    >>> edge_frames(p, np.tile([0.0, 0, 1], (2, 1)), np.array([1, 0]))[0, :, 0].tolist()
    [0.0, 1.0, 0.0]
    """
    p = np.asarray(positions, dtype=np.float64)
    nb = np.asarray(neighbours, dtype=np.int64)
    t = np.where((nb >= 0)[:, None], p[np.maximum(nb, 0)] - p, 0.0)
    return frames_from_tangents(normals, t)


def uv_tangents(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray) -> np.ndarray:
    """Per-vertex tangents (V, 3): the direction of increasing u, area-weighted over the faces (not unit).

    Per triangle, T solves e1 = du1 T + dv1 B, e2 = du2 T + dv2 B (Lengyel,
    "Computing Tangent Space Basis Vectors for an Arbitrary Mesh", 2001);
    triangles with a degenerate uv map add nothing.

    u along +x in the plane z = 0:

    >>> import numpy as np
    >>> from prtkit.geometry.tangents import uv_tangents
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> t = uv_tangents(p, np.array([[0, 1, 2]]), p[:, :2])
    >>> (t / np.linalg.norm(t, axis=1, keepdims=True)).tolist()
    [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    """
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    uv = np.asarray(uvs, dtype=np.float64)
    e1, e2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    # Weighting by |det| (the uv area) keeps the sum area-weighted, whatever the uv scale's sign.
    tri_t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * (r * np.abs(det))[:, None]
    t = np.zeros_like(p)
    for c in range(3):
        np.add.at(t, f[:, c], tri_t)
    return t


def vertex_frames(
    positions: np.ndarray,
    normals: np.ndarray,
    faces: np.ndarray,
    *,
    uvs: np.ndarray | None = None,
    neighbours: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Local frames (V, 3, 3) of a pose and the neighbour indices they used.

    With ``uvs`` (V, 2) the tangent follows u (the returned neighbours are
    None); otherwise the edge to ``neighbours`` (chosen by
    :func:`edge_neighbours` on this pose when None: pass the rest pose's
    choice when framing a deformed pose).

    >>> import numpy as np
    >>> from prtkit.geometry.tangents import vertex_frames
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> frames, nb = vertex_frames(p, np.tile([0.0, 0, 1], (3, 1)), np.array([[0, 1, 2]]))
    >>> frames.shape, nb.tolist(), frames[0, :, 1].tolist()
    ((3, 3, 3), [1, 0, 0], [0.0, 0.0, 1.0])
    """
    if uvs is not None:
        return frames_from_tangents(normals, uv_tangents(positions, faces, uvs)), None
    nb = edge_neighbours(positions, normals, faces) if neighbours is None else np.asarray(neighbours, np.int64)
    return edge_frames(positions, normals, nb), nb
