"""Skins for LDPRT bakes: :class:`LdprtSkin` (a glTF skin with one rotation animation), reading one from a
skinned mesh (:func:`read_skin`), writing a plain skinned mesh, the skinned pose of vertices and frames, and the
procedural bending tube of the demo and the tests (glTF 2.0 sections 3.7.3 and 3.11; docs/ldprt.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import read_accessor

#: Most joints an LDPRT skin takes: the vertex shader's uniform mat4 array (64 x 16 floats stays within
#: GL 3.3's minimum).  Checked before any per-joint work, by the reader and by the writer alike.
MAX_JOINTS = 64


@dataclass
class LdprtSkin:
    """A glTF skin with one rotation animation, for an LDPRT .glb (glTF 2.0 sections 3.7.3 and 3.11).

    joints (V, 4) int joint indices and weights (V, 4) per vertex (rows sum to 1);
    parents (J,) the parent joint (-1 for a root); translations (J, 3) and rotations (J, 4)
    (x, y, z, w) the rest local transforms; times (K,) seconds and key_rotations (K, J, 4)
    the animated local rotations (LINEAR).  The rest pose of the joints is the bind pose.

    Examples
    --------
    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
    >>> skin.parents.tolist(), skin.times.tolist(), bool(np.allclose(skin.weights.sum(1), 1.0))
    ([-1, 0], [0.0, 1.0, 2.0], True)
    """

    joints: np.ndarray
    weights: np.ndarray
    parents: np.ndarray
    translations: np.ndarray
    rotations: np.ndarray
    times: np.ndarray
    key_rotations: np.ndarray
    #: (J, 4, 4) inverse bind matrices; None: the inverse of the joints' rest world matrices.
    inverse_bind: np.ndarray | None = None

    def rest_world(self) -> np.ndarray:
        """World matrices (J, 4, 4) of the joints in the rest (bind) pose.

        Examples
        --------
        The tube's second joint sits one unit up the first (height 2, two joints):

        >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
        >>> skin.rest_world()[1, :3, 3].tolist()
        [0.0, 1.0, 0.0]
        """
        return _chain(self.parents, self.translations, self.rotations)

    def key_world(self, k: int) -> np.ndarray:
        """World matrices (J, 4, 4) of the joints at animation key ``k``.

        Examples
        --------
        The bend starts from the rest pose and turns each joint about +Z:

        >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
        >>> rest = skin.rest_world()
        >>> bool(np.allclose(skin.key_world(0), rest)), bool(np.allclose(skin.key_world(1), rest))
        (True, False)
        """
        return _chain(self.parents, self.translations, self.key_rotations[k])


def _chain(parents, translations, rotations) -> np.ndarray:
    from ...io.gltf_scene import trs_matrix

    world = np.zeros((len(parents), 4, 4))
    for j, p in enumerate(parents):  # parents come before children
        local = trs_matrix(translations[j], rotations[j], np.ones(3))
        world[j] = local if p < 0 else world[p] @ local
    return world


def save_skinned_mesh(path, positions, faces, skin: LdprtSkin) -> None:
    """A plain skinned, animated .glb of a mesh (POSITION, NORMAL, JOINTS_0, WEIGHTS_0; e.g. the demo tube).

    Examples
    --------
    >>> import tempfile
    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_skinned_mesh(Path(d) / "tube.glb", p, f, skin)
    ...     back = read_skin(Path(d) / "tube.glb", len(p))
    >>> bool(np.array_equal(back.joints, skin.joints)), back.times.tolist()
    (True, [0.0, 1.0, 2.0])
    """
    import pygltflib as g

    from ...geometry import angle_weighted_normals

    builder = GlbBuilder()
    p = np.asarray(positions, np.float32)
    attrs = {
        "POSITION": builder.add(p, "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": builder.add(
            angle_weighted_normals(p.astype(float), faces).astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER
        ),
    }
    idx = builder.add(np.asarray(faces, np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    data = _skinned(builder, attrs, idx, {}, skin)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _skinned(builder, attrs: dict, indices: int, extras: dict, skin: LdprtSkin) -> bytes:
    import pygltflib as g

    add = builder.add
    j = len(skin.parents)
    attrs["JOINTS_0"] = add(skin.joints.astype(np.uint16), "VEC4", g.UNSIGNED_SHORT, g.ARRAY_BUFFER)
    attrs["WEIGHTS_0"] = add(skin.weights.astype(np.float32), "VEC4", g.FLOAT, g.ARRAY_BUFFER)
    ibm = np.linalg.inv(skin.rest_world()) if skin.inverse_bind is None else np.asarray(skin.inverse_bind, float)
    # glTF stores matrices column-major: each matrix's transpose, row by row.
    ibm_acc = add(np.ascontiguousarray(np.swapaxes(ibm, 1, 2)).reshape(j, 16).astype(np.float32), "MAT4", g.FLOAT, None)
    nodes = [g.Node(mesh=0, skin=0, name="ldprt")]
    for k in range(j):
        children = [int(c) + 1 for c in np.flatnonzero(skin.parents == k)]
        nodes.append(
            g.Node(
                name=f"joint{k}",
                translation=[float(x) for x in skin.translations[k]],
                rotation=[float(x) for x in skin.rotations[k]],
                children=children or None,
            )
        )
    roots = [int(k) + 1 for k in np.flatnonzero(skin.parents < 0)]
    t_acc = add(skin.times.astype(np.float32).reshape(-1, 1), "SCALAR", g.FLOAT, None, minmax=True)
    samplers, channels = [], []
    for k in range(j):
        out = add(skin.key_rotations[:, k].astype(np.float32), "VEC4", g.FLOAT, None)
        samplers.append(g.AnimationSampler(input=t_acc, output=out, interpolation="LINEAR"))
        channels.append(g.AnimationChannel(sampler=k, target=g.AnimationChannelTarget(node=k + 1, path="rotation")))
    prim = g.Primitive(attributes=g.Attributes(), indices=indices, mode=4)
    for key, accessor in attrs.items():
        setattr(prim.attributes, key, accessor)
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0, *roots])],
        nodes=nodes,
        meshes=[g.Mesh(name="ldprt", primitives=[prim], extras=extras or None)],
        skins=[g.Skin(joints=list(range(1, j + 1)), inverseBindMatrices=ibm_acc, skeleton=roots[0])],
        animations=[g.Animation(name="bend", samplers=samplers, channels=channels)],
    )
    return builder.finish(gltf)


def skinned_pose(joints, weights, joint_mats, positions, normals, tangents):
    """Linear blend skinning on the CPU: positions, unit normals and unit tangents (V, 3) posed by
    ``joint_mats`` (J, 4, 4) (world(t) @ inverse bind).  Normals and tangents use the blended 3x3
    (the joints are rigid here), as the vertex shader prt_ldprt.vert does.

    Examples
    --------
    Identity joint matrices leave the pose as it is; a translation moves positions but not directions.

    >>> pos, nrm, tan = np.eye(3), np.tile([0, 1.0, 0], (3, 1)), np.tile([1.0, 0, 0], (3, 1))
    >>> joints, weights = np.zeros((3, 4), int), np.tile([1.0, 0, 0, 0], (3, 1))
    >>> move = np.eye(4)[None].copy(); move[0, :3, 3] = [0, 0, 5]
    >>> p, n, t = skinned_pose(joints, weights, move, pos, nrm, tan)
    >>> p[0].tolist(), n[0].tolist(), t[0].tolist()
    ([1.0, 0.0, 5.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    """
    m = np.einsum("vk,vkij->vij", weights, joint_mats[joints])
    p = np.einsum("vij,vj->vi", m[:, :3, :3], positions) + m[:, :3, 3]
    n = np.einsum("vij,vj->vi", m[:, :3, :3], normals)
    t = np.einsum("vij,vj->vi", m[:, :3, :3], tangents)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return p, n, t


def bending_tube(
    rings: int = 32, around: int = 24, n_joints: int = 4, bend_deg: float = 100.0, keys: int = 25, seconds: float = 2.0
):
    """The procedural demo asset: a bumpy open tube along +Y (height 2, radius 0.3) and a joint chain that bends
    it about +Z and back over ``seconds`` (one loop).  Returns (positions (V, 3), faces (F, 3), LdprtSkin).

    The bumps (a 6 x 5 pattern, 12% of the radius) shadow themselves: local transfer that LDPRT keeps
    under the bend.  Each vertex is weighted between its two nearest joints (linear in height).

    Examples
    --------
    (``rings`` + 1) x ``around`` vertices, two triangles per quad between rings:

    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
    >>> p.shape, f.shape, skin.key_rotations.shape, float(p[:, 1].max() - p[:, 1].min())
    ((30, 3), (48, 3), (3, 2, 4), 2.0)
    """
    h, r0 = 2.0, 0.3
    y = np.linspace(0.0, h, rings + 1)
    th = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    yy, tt = np.meshgrid(y, th, indexing="ij")
    r = r0 * (1.0 + 0.12 * np.sin(6 * tt) * np.sin(5 * np.pi * yy / h))
    pos = np.stack([r * np.sin(tt), yy, r * np.cos(tt)], -1).reshape(-1, 3)
    idx = np.arange((rings + 1) * around).reshape(rings + 1, around)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    faces = np.vstack([np.stack([a.ravel(), b.ravel(), c.ravel()], 1), np.stack([b.ravel(), d.ravel(), c.ravel()], 1)])
    seg = h / n_joints
    u = np.clip(pos[:, 1] / seg - 0.5, 0.0, n_joints - 1.0)
    j0 = np.floor(u).astype(int)
    j1 = np.minimum(j0 + 1, n_joints - 1)
    w1 = u - j0
    joints = np.stack([j0, j1, np.zeros_like(j0), np.zeros_like(j0)], 1)
    weights = np.stack([1 - w1, w1, np.zeros_like(w1), np.zeros_like(w1)], 1)
    parents = np.arange(n_joints) - 1
    trans = np.zeros((n_joints, 3))
    trans[1:, 1] = seg
    rest = np.tile([0.0, 0.0, 0.0, 1.0], (n_joints, 1))
    times = np.linspace(0.0, seconds, keys)
    ang = np.radians(bend_deg / max(1, n_joints - 1)) * np.sin(np.pi * times / seconds) ** 2
    key = np.zeros((keys, n_joints, 4))
    key[..., 3] = 1.0
    key[:, 1:, 2] = np.sin(ang / 2)[:, None]
    key[:, 1:, 3] = np.cos(ang / 2)[:, None]
    return pos, faces, LdprtSkin(joints, weights, parents, trans, rest, times, key)


def read_skin(path, n_vertices: int) -> LdprtSkin:
    """The skin and rotation animation of a skinned glTF whose first skinned mesh has ``n_vertices`` vertices.

    The subset LDPRT plays: JOINTS_0 / WEIGHTS_0 on a single primitive, joints with
    translation/rotation rest transforms (no matrix, unit scale), root joints at the scene
    root, and rotation channels on the joints (any interpolation, resampled at the union of
    their key times).  Anything else is a one-line InputError naming the file.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.kinds.sh.glb import save_glb
    >>> from prtkit.kinds.sh.model import Bake
    >>> sh = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_glb(Path(d) / "sh.glb", sh)
    ...     try:
    ...         read_skin(Path(d) / "sh.glb", 3)
    ...     except InputError as exc:
    ...         print(exc.problem)
    has no skinned mesh (a node with both mesh and skin)
    """
    from ...io.gltf_scene import read_scene, sample_channel

    p = Path(path)
    scene = read_scene(p)
    gltf = scene.gltf
    skins = gltf.skins or []  # type: ignore[attr-defined]
    node_i = next((i for i, n in enumerate(gltf.nodes) if n.skin is not None and n.mesh is not None), None)  # type: ignore[attr-defined]
    if not skins or node_i is None:
        raise InputError(p, "has no skinned mesh (a node with both mesh and skin)")
    node = gltf.nodes[node_i]  # type: ignore[attr-defined]
    if not 0 <= int(node.skin) < len(skins):
        raise InputError(p, f"node {node_i}: skin {node.skin} is out of range (the file has {len(skins)} skins)")
    skin = skins[int(node.skin)]
    prims = gltf.meshes[int(node.mesh)].primitives  # type: ignore[attr-defined]
    if len(prims) != 1:
        raise InputError(p, f"the skinned mesh has {len(prims)} primitives; LDPRT skins take one")
    attrs = {k: v for k, v in vars(prims[0].attributes).items() if v is not None}
    if "JOINTS_0" not in attrs or "WEIGHTS_0" not in attrs:
        raise InputError(p, "the skinned mesh needs JOINTS_0 and WEIGHTS_0")
    cache: dict = {}
    joints = np.asarray(read_accessor(gltf, p, attrs["JOINTS_0"], cache)).reshape(-1, 4).astype(np.int64)
    weights = np.asarray(read_accessor(gltf, p, attrs["WEIGHTS_0"], cache), float).reshape(-1, 4)
    if len(joints) != n_vertices or len(weights) != n_vertices:
        raise InputError(p, f"the skinned mesh has {len(joints)} vertices, the LDPRT bake {n_vertices}")
    jn = [int(j) for j in (skin.joints or [])]
    if len(jn) > MAX_JOINTS:
        raise InputError(p, f"skin: {len(jn):,} joints; LDPRT skins take at most {MAX_JOINTS}")
    if not jn or joints.min() < 0 or joints.max() >= len(jn):
        raise InputError(p, "skin: no joints, or a JOINTS_0 index past the joint list")
    bad = next((j for j in jn if not 0 <= j < len(gltf.nodes)), None)  # type: ignore[attr-defined]
    if bad is not None:
        raise InputError(p, f"skin: joint node {bad} is out of range (the file has {len(gltf.nodes)} nodes)")  # type: ignore[attr-defined]
    if not np.all(np.isfinite(weights)):
        raise InputError(p, "skin: WEIGHTS_0 contain NaN or Inf")
    depth = {}
    for j in jn:
        d, q = 0, scene.parents[j]
        while q >= 0:
            if q not in jn:
                raise InputError(p, f"joint node {j} has a parent (node {q}) outside the skin; not supported")
            d, q = d + 1, scene.parents[q]
        depth[j] = d
    order = sorted(range(len(jn)), key=lambda k: (depth[jn[k]], k))  # parents before children
    new_of = np.empty(len(jn), np.int64)
    new_of[order] = np.arange(len(jn))
    nodes = [jn[k] for k in order]
    parents = np.array([nodes.index(scene.parents[n]) if scene.parents[n] >= 0 else -1 for n in nodes])
    trans, rots = np.zeros((len(nodes), 3)), np.zeros((len(nodes), 4))
    for k, n in enumerate(nodes):
        nd = gltf.nodes[n]  # type: ignore[attr-defined]
        if nd.matrix is not None or (nd.scale is not None and not np.allclose(nd.scale, 1.0)):
            raise InputError(p, f"joint node {n}: a matrix or scale rest transform is not supported")
        trans[k] = nd.translation or [0.0, 0.0, 0.0]
        rots[k] = nd.rotation or [0.0, 0.0, 0.0, 1.0]
    chans = {}
    for c in scene.channels:
        if c.node in nodes:
            if c.path != "rotation":
                raise InputError(p, f"joint node {c.node}: {c.path} animation is not supported (rotations only)")
            chans[nodes.index(c.node)] = c
    times = np.unique(np.concatenate([c.times for c in chans.values()])) if chans else np.zeros(1)
    keys = np.tile(rots, (len(times), 1, 1))
    for k, c in chans.items():
        keys[:, k] = [sample_channel(c, float(t)) for t in times]
    ibm = None
    if skin.inverseBindMatrices is not None:
        raw = np.asarray(read_accessor(gltf, p, skin.inverseBindMatrices, cache), float).reshape(-1, 16)
        if len(raw) != len(jn):
            raise InputError(p, f"skin: {len(raw)} inverse bind matrices for {len(jn)} joints")
        ibm = np.swapaxes(raw.reshape(-1, 4, 4), 1, 2)[order]
        if not np.all(np.isfinite(ibm)):
            raise InputError(p, "skin: the inverse bind matrices contain NaN or Inf")
    return LdprtSkin(new_of[joints], weights, parents, trans, rots, times, keys, ibm)
