"""glTF node transforms: a node's local matrix (its ``matrix`` or T * R * S) and a mesh's world transform."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from .gltf import gltf_index


def node_matrix(p: Path, node, i: int) -> np.ndarray:
    """The 4x4 local transform of node ``i``: its ``matrix`` (column-major) or T * R * S (glTF 2.0 section 3.5.3).

    Examples
    --------
    T * R * S: a quarter turn about +Z maps x to y, after the scale and before the translation.

    >>> import numpy as np
    >>> import pygltflib as g
    >>> from pathlib import Path
    >>> from prtkit.io.gltf_nodes import node_matrix
    >>> s = np.sqrt(0.5)
    >>> node = g.Node(translation=[1.0, 0.0, 0.0], rotation=[0.0, 0.0, s, s], scale=[2.0, 2.0, 2.0])
    >>> m = node_matrix(Path("m.glb"), node, 0)
    >>> np.round(m @ [1.0, 0.0, 0.0, 1.0], 6).tolist()
    [1.0, 2.0, 0.0, 1.0]
    >>> node_matrix(Path("m.glb"), g.Node(rotation=[0.0, 0.0, 0.0, 0.0]), 3)
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: m.glb: node 3 rotation is not a unit quaternion (norm 0)
    """

    def numbers(value, n: int, field: str) -> np.ndarray:
        ok = isinstance(value, list) and len(value) == n
        if ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            a = np.array(value, dtype=float)
            if np.all(np.isfinite(a)):
                return a
        raise InputError(p, f"node {i} {field} must be {n} finite numbers")

    if node.matrix is not None:
        m = numbers(node.matrix, 16, "matrix").reshape(4, 4).T
        if not np.allclose(m[3], [0, 0, 0, 1]):
            raise InputError(p, f"node {i} matrix is not affine (its last row is not 0 0 0 1)")
        return m
    t = numbers(node.translation, 3, "translation") if node.translation is not None else np.zeros(3)
    s = numbers(node.scale, 3, "scale") if node.scale is not None else np.ones(3)
    q = numbers(node.rotation, 4, "rotation") if node.rotation is not None else np.array([0.0, 0, 0, 1])
    n = float(np.linalg.norm(q))
    if not 0.5 < n < 2.0:
        raise InputError(p, f"node {i} rotation is not a unit quaternion (norm {n:.3g})")
    x, y, z, w = q / n
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def mesh_world_transform(gltf, p: Path, mesh_index: int) -> tuple[np.ndarray, int | None]:
    """(4x4 world matrix, node index) of the first node that instances mesh ``mesh_index``.

    The world matrix is the product of the local transforms from the root down
    (glTF 2.0 section 3.5.3); a mesh no node refers to gives the identity and
    None.  InputError naming ``p`` for a node hierarchy with a cycle, a node
    with two parents, or a malformed transform.

    Examples
    --------
    The world matrix is the parent's times the child's: translations add.

    >>> import pygltflib as g
    >>> from pathlib import Path
    >>> from prtkit.io.gltf_nodes import mesh_world_transform
    >>> gl = g.GLTF2(nodes=[g.Node(children=[1], translation=[1.0, 0, 0]), g.Node(mesh=0, translation=[0, 2.0, 0])])
    >>> world, node = mesh_world_transform(gl, Path("m.glb"), 0)
    >>> node, world[:3, 3].tolist(), mesh_world_transform(gl, Path("m.glb"), 5)[1]
    (1, [1.0, 2.0, 0.0], None)
    """
    nodes = gltf.nodes if isinstance(gltf.nodes, list) else []
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        for c in node.children or []:
            gltf_index(p, c, nodes, f"node {i} child")
            if c in parent or c == i:
                raise InputError(p, f"node {c} has more than one parent (the node hierarchy is not a tree)")
            parent[c] = i
    owner = next((i for i, n in enumerate(nodes) if n.mesh == mesh_index), None)
    if owner is None:
        return np.eye(4), None
    chain = [owner]
    while chain[-1] in parent:
        if len(chain) > len(nodes):
            raise InputError(p, "the node hierarchy has a cycle")
        chain.append(parent[chain[-1]])
    world = np.eye(4)
    for i in reversed(chain):
        world = world @ node_matrix(p, nodes[i], i)
    return world, owner


class Similarity(NamedTuple):
    """A node transform that baked data can follow: world = [s R | t] with R a rotation and s > 0.

    Examples
    --------
    Normals follow the inverse-transpose: under a uniform scale they only turn with R.

    >>> import numpy as np
    >>> import pygltflib as g
    >>> from pathlib import Path
    >>> from prtkit.io.gltf_nodes import mesh_similarity
    >>> s = np.sqrt(0.5)
    >>> gl = g.GLTF2(nodes=[g.Node(mesh=0, rotation=[0.0, 0.0, s, s], scale=[3.0, 3.0, 3.0])])
    >>> sim = mesh_similarity(gl, Path("m.glb"))
    >>> pos, nrm = sim.apply(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]]))
    >>> np.round(pos, 6).tolist() == [[0.0, 3.0, 0.0]], np.round(nrm, 6).tolist() == [[0.0, 1.0, 0.0]]
    (True, True)
    """

    node: int
    linear: np.ndarray  # (3, 3) = s R
    translation: np.ndarray  # (3,)
    scale: float
    rotation: np.ndarray | None  # R, the nearest rotation (SVD); None when R is the identity (to 1e-7)

    def apply(self, positions: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (float64) under the affine map, normals (float64) under the inverse-transpose, renormalised.

        A scale of 2 and a translation move positions; normals keep their direction and unit length:

        >>> sim = Similarity(0, 2 * np.eye(3), np.array([0.0, 1, 0]), 2.0, None)
        >>> pos, nrm = sim.apply(np.array([[1.0, 0, 0]]), np.array([[0.0, 0, 1]]))
        >>> pos.tolist(), nrm.tolist()
        ([[2.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]])
        """
        pos = np.asarray(positions, np.float64) @ self.linear.T + self.translation
        n = np.asarray(normals, np.float64) @ np.linalg.inv(self.linear)  # rows: (A^-T n)^T
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        return pos, n


def mesh_similarity(gltf, p: Path, mesh_index: int = 0, *, skinned_is_identity: bool = False) -> Similarity | None:
    """The world transform of the node holding mesh ``mesh_index`` as a :class:`Similarity`, None for no node or
    the identity (and, with ``skinned_is_identity``, for a skinned node: glTF ignores its transform).

    A non-uniform scale, a shear or a mirror cannot be followed by baked transfer (it is a function of world
    directions): one-line InputError naming ``p`` and the node.  The one check every bake reader uses.

    Examples
    --------
    The identity is None; a uniform scale is followed; a non-uniform one is refused.

    >>> import pygltflib as g
    >>> from pathlib import Path
    >>> from prtkit.io.gltf_nodes import mesh_similarity
    >>> p = Path("m.glb")
    >>> mesh_similarity(g.GLTF2(nodes=[g.Node(mesh=0)]), p) is None
    True
    >>> sim = mesh_similarity(g.GLTF2(nodes=[g.Node(mesh=0, scale=[2.0, 2.0, 2.0])]), p)
    >>> round(sim.scale, 12), sim.rotation is None
    (2.0, True)
    >>> mesh_similarity(g.GLTF2(nodes=[g.Node(mesh=0, name="box", scale=[1.0, 2.0, 1.0])]), p)
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: m.glb: node 0 (box) has a non-uniform scale, shear or mirror, which baked transfer ...
    """
    world, node = mesh_world_transform(gltf, p, mesh_index)
    if node is None or (skinned_is_identity and gltf.nodes[node].skin is not None):
        return None
    if np.allclose(world, np.eye(4), rtol=0, atol=1e-9):
        return None
    a, t = world[:3, :3], world[:3, 3]
    det = float(np.linalg.det(a))
    scale = float(np.cbrt(det)) if det > 0 else 0.0
    if scale <= 0 or not np.allclose(a.T @ a, scale * scale * np.eye(3), rtol=0, atol=1e-5 * scale * scale):
        raise InputError(
            p,
            f"node {node} ({gltf.nodes[node].name or 'unnamed'}) has a non-uniform scale, shear or mirror, "
            "which baked transfer cannot follow: apply it to the mesh and bake again",
        )
    r = a / scale
    rotation = None
    if not np.allclose(r, np.eye(3), rtol=0, atol=1e-7):
        u, _, vt = np.linalg.svd(r)  # the nearest rotation: r is orthonormal only to the tolerance above
        rotation = u @ vt
    return Similarity(node, a, t, scale, rotation)
