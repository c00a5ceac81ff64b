"""glTF node transforms: a node's local matrix (its ``matrix`` or T * R * S) and a mesh's world transform."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .gltf import gltf_index


def node_matrix(p: Path, node, i: int) -> np.ndarray:
    """The 4x4 local transform of node ``i``: its ``matrix`` (column-major) or T * R * S (glTF 2.0 section 3.5.3)."""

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
