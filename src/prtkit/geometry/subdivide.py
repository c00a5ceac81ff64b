"""Conforming refinement of triangle meshes by longest-edge bisection (Rivara 1984).

:func:`refine_edges` splits a chosen set of edges at their midpoints and keeps
the mesh conforming (no T-junctions): every triangle that has a split edge
also has its longest edge split (the closure, iterated until nothing
changes), and is then cut into 2, 3 or 4 triangles by bisecting its longest
edge first (Rivara's 4T longest-edge partition).  Because each triangle is
always bisected through its longest edge, repeated refinement keeps the
smallest angle bounded below (at least half the smallest angle of the input,
Rivara 1984, "Algorithms for refining triangular grids suitable for adaptive
and multigrid techniques"), which a plain red-green scheme only does if it
undoes its green triangles first.

Vertex order: the input vertices keep their indices and positions; the new
ones are appended, one per split edge, in the order of the edge list of
:func:`mesh_edges` (edges sorted by their vertex pair).  A new vertex sits at
its edge's midpoint, so the refined surface is the same piecewise-flat
surface (a smooth surface, e.g. Loop's or PN triangles, would move it onto
the limit surface instead; prtkit keeps the geometry, which is what the
baker traced); its normal is the renormalised sum of the endpoint normals
and its albedo their mean.  Triangles keep their winding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..limits import check_limit
from .mesh import Mesh


def mesh_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges and each face's edges.

    Returns edges (E, 2) int64, each row (lo, hi) with lo < hi, sorted
    lexicographically; and face_edge (F, 3): face_edge[f, c] is the edge from
    corner c to corner (c + 1) % 3 of face f.

    >>> import numpy as np
    >>> from prtkit.geometry.subdivide import mesh_edges
    >>> edges, face_edge = mesh_edges(np.array([[0, 1, 2], [2, 1, 3]]))
    >>> edges.tolist(), face_edge.tolist()
    ([[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]], [[0, 2, 1], [2, 3, 4]])
    """
    f = np.asarray(faces, dtype=np.int64)
    if f.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0, 3), np.int64)
    a = f.reshape(-1)
    b = np.roll(f, -1, axis=1).reshape(-1)
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    edges, inverse = np.unique(pairs, axis=0, return_inverse=True)
    return edges, inverse.reshape(-1, 3)


def edge_lengths(positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(E,) Euclidean length of each edge, in the mesh's units.

    >>> import numpy as np
    >>> from prtkit.geometry.subdivide import edge_lengths
    >>> edge_lengths(np.array([[0.0, 0, 0], [3, 4, 0], [0, 0, 2]]), np.array([[0, 1], [0, 2]])).tolist()
    [5.0, 2.0]
    """
    return np.linalg.norm(positions[edges[:, 1]] - positions[edges[:, 0]], axis=1)


@dataclass
class Refinement:
    """The result of :func:`refine_edges`.

    positions (V', 3), normals (V', 3), faces (F', 3), albedo (V', 3) or None,
    with V' = V + K; parents (K, 2): the endpoints of the edge each new vertex
    (V + k) bisects; closure: how many edges the conformity closure added to
    the ones asked for.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> from prtkit.geometry.subdivide import refine_edges
    >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> r = refine_edges(m, np.ones(3, bool))
    >>> r.n_new, r.faces.shape, r.positions.shape
    (3, (4, 3), (6, 3))
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    albedo: np.ndarray | None
    parents: np.ndarray
    closure: int

    @property
    def n_new(self) -> int:
        """K, the number of new vertices (one per bisected edge).

        Examples
        --------
        >>> import numpy as np
        >>> from prtkit.geometry.mesh import finish_mesh
        >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
        >>> refine_edges(m, np.array([False, False, True])).n_new
        1
        """
        return int(self.parents.shape[0])


def conforming_marks(positions, faces, marked) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Close a set of marked edges so longest-edge bisection stays conforming.

    marked : (E,) bool over :func:`mesh_edges`'s edges.  Returns (marked, edges,
    face_edge, longest) with marked closed: every face with a marked edge has
    its longest edge marked; longest (F,) is the corner whose edge is longest
    (ties go to the lowest corner).  The closure only ever adds edges at least
    as long as an edge already marked in the same face.

    >>> import numpy as np
    >>> from prtkit.geometry.subdivide import conforming_marks
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> marked, edges, face_edge, longest = conforming_marks(p, np.array([[0, 1, 2]]), np.array([True, False, False]))
    >>> marked.tolist(), longest.tolist()
    ([True, False, True], [1])
    """
    edges, fe = mesh_edges(faces)
    m = np.asarray(marked, dtype=bool).copy()
    if m.shape != (len(edges),):
        raise ValueError(f"marked: expected ({len(edges)},) booleans, got shape {m.shape}")
    length = edge_lengths(np.asarray(positions, float), edges)
    longest = np.argmax(length[fe], axis=1) if len(fe) else np.zeros(0, np.int64)
    long_edge = fe[np.arange(len(fe)), longest]
    while True:
        need = m[fe].any(axis=1) & ~m[long_edge]
        if not need.any():
            return m, edges, fe, longest
        m[long_edge[need]] = True


def refine_edges(mesh: Mesh, marked, check=None) -> Refinement:
    """Bisect the marked edges of ``mesh`` (and the closure), conforming; see the module docstring.

    marked : (E,) bool over the edges of :func:`mesh_edges` (``mesh.faces``).
    A face with only its longest edge split becomes 2 triangles, with one
    more edge 3, with all three 4.  Faces come out in the order of their
    parents, children together.  ``check(vertices, faces)``, if given, is
    called with the refined mesh's size before anything of that size is made
    (it raises to refuse it); the size is then checked against the limit
    ``mesh_elements`` (vertices, and face indices).

    Marking one edge of a lone triangle closes over its longest edge (the hypotenuse, edge (1, 2)):

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> from prtkit.geometry.subdivide import refine_edges
    >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> r = refine_edges(m, np.array([True, False, False]))  # edges (0, 1), (0, 2), (1, 2)
    >>> r.parents.tolist(), r.closure, len(r.faces)
    ([[0, 1], [1, 2]], 1, 3)
    """
    m0 = np.asarray(marked, dtype=bool)
    m, edges, fe, longest = conforming_marks(mesh.positions, mesh.faces, m0)
    v = mesh.n_vertices
    split = np.flatnonzero(m)
    n_faces = mesh.n_faces + int(m[fe].sum())  # a face with k split edges becomes k + 1 triangles
    if check is not None:
        check(v + len(split), n_faces)
    check_limit("mesh_elements", v + len(split), "the refined mesh's vertices")
    check_limit("mesh_elements", 3 * n_faces, "the refined mesh's face indices")
    mid = np.full(len(edges), -1, np.int64)
    mid[split] = v + np.arange(len(split))
    parents = edges[split]
    pa, pb = mesh.positions[parents[:, 0]], mesh.positions[parents[:, 1]]
    na, nb = mesh.normals[parents[:, 0]], mesh.normals[parents[:, 1]]
    n = na + nb
    norm = np.linalg.norm(n, axis=1)
    # Opposite endpoint normals (a crease folded flat) have no mean direction: keep the first one.
    n = np.where(norm[:, None] > 1e-12, n / np.maximum(norm, 1e-300)[:, None], na)
    albedo = None
    if mesh.albedo is not None:
        albedo = np.vstack([mesh.albedo, 0.5 * (mesh.albedo[parents[:, 0]] + mesh.albedo[parents[:, 1]])])

    f = mesh.faces
    rows = np.arange(len(f))
    # Rotate every face so corner 0 starts its longest edge: (a, b) longest, c opposite.
    k = longest
    a, b, c = f[rows, k], f[rows, (k + 1) % 3], f[rows, (k + 2) % 3]
    e_ab, e_bc, e_ca = fe[rows, k], fe[rows, (k + 1) % 3], fe[rows, (k + 2) % 3]
    mab, mbc, mca = mid[e_ab], mid[e_bc], mid[e_ca]
    s_ab, s_bc, s_ca = m[e_ab], m[e_bc], m[e_ca]
    keep = ~s_ab
    only = s_ab & ~s_bc & ~s_ca
    with_bc = s_ab & s_bc & ~s_ca
    with_ca = s_ab & ~s_bc & s_ca
    every = s_ab & s_bc & s_ca
    pieces = [
        (keep, [(f[:, 0], f[:, 1], f[:, 2])]),
        (only, [(a, mab, c), (mab, b, c)]),
        (with_bc, [(a, mab, c), (mab, b, mbc), (mab, mbc, c)]),
        (with_ca, [(a, mab, mca), (mca, mab, c), (mab, b, c)]),
        (every, [(a, mab, mca), (mca, mab, c), (mab, b, mbc), (mab, mbc, c)]),
    ]
    tris, owner, slot = [], [], []
    for sel, children in pieces:
        idx = np.flatnonzero(sel)
        for j, (x, y, z) in enumerate(children):
            tris.append(np.stack([x[idx], y[idx], z[idx]], axis=1))
            owner.append(idx)
            slot.append(np.full(len(idx), j))
    order = np.lexsort((np.concatenate(slot), np.concatenate(owner)))
    faces = np.concatenate(tris)[order]
    return Refinement(
        positions=np.vstack([mesh.positions, 0.5 * (pa + pb)]),
        normals=np.vstack([mesh.normals, n]),
        faces=faces,
        albedo=albedo,
        parents=parents,
        closure=int(m.sum() - m0.sum()),
    )


def refined_mesh(mesh: Mesh, r: Refinement, level: int | None = None) -> Mesh:
    """The :class:`Mesh` of a refinement (name and statistics carried over).

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> from prtkit.geometry.subdivide import refine_edges, refined_mesh
    >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> refined_mesh(m, refine_edges(m, np.array([False, False, True]))).positions[3].tolist()
    [0.5, 0.5, 0.0]
    """
    stats = dict(mesh.stats)
    if level is not None:
        stats["subdivision_level"] = level
    return Mesh(r.positions, r.faces, r.normals, r.albedo, name=mesh.name, stats=stats)


def subdivide_uniform(mesh: Mesh, levels: int) -> Mesh:
    """Split every edge ``levels`` times (each level: 4 triangles per triangle; vertex order as above).

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> from prtkit.geometry.subdivide import subdivide_uniform
    >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> s = subdivide_uniform(m, 2)
    >>> s.n_faces, s.n_vertices
    (16, 15)
    """
    if not isinstance(levels, (int, np.integer)) or levels < 0:
        raise ValueError(f"levels: must be an integer >= 0, got {levels!r}")
    out = mesh
    for lev in range(1, int(levels) + 1):
        edges, _ = mesh_edges(out.faces)
        out = refined_mesh(out, refine_edges(out, np.ones(len(edges), bool)), lev)
    return out
