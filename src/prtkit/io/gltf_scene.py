"""Animated glTF scenes: the node tree, node animations, KHR_lights_punctual lights, meshes in their local frames.

What ``prtkit animate`` needs from a glTF 2.0 file (.glb or .gltf):

* the node hierarchy of the default scene and each node's rest transform
  (``matrix`` or T * R * S, :func:`prtkit.io.gltf.node_matrix`);
* node animations (glTF 2.0 section 3.11): channels targeting
  ``translation``, ``rotation`` or ``scale``, with LINEAR (slerp for
  rotations), STEP or CUBICSPLINE (Hermite) samplers; times outside a
  sampler's range hold its first or last key; ``weights`` channels (morph
  targets) are ignored;
* ``KHR_lights_punctual`` point and spot lights (colour, intensity, spot
  cone angles); a light sits at its node's origin and a spot shines along
  the node's -Z (the extension's spec); directional lights are skipped;
* every node with a mesh, whose triangles are read in the mesh's own frame
  (POSITION, NORMAL, indices, baseColorFactor; Draco is not read here).

Errors are InputError naming the file, one line each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .gltf import gltf_index, load_gltf, read_accessor
from .gltf_indices import read_faces
from .gltf_nodes import node_matrix

PATHS = ("translation", "rotation", "scale")


@dataclass
class SceneLight:
    """A KHR_lights_punctual light on node ``node``: kind "point" or "spot", colour x intensity, cone half-angles."""

    node: int
    kind: str
    color: np.ndarray
    inner: float = 0.0
    outer: float = np.pi / 4


@dataclass
class Channel:
    """One animated property of one node: keys ``times`` (K,) and ``values`` (K, 3 or 4) or (K, 3, 3|4) for cubic."""

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str


@dataclass
class GltfScene:
    """The parts of an animated glTF scene; :meth:`world_matrices` poses it at a time."""

    path: Path
    gltf: Any
    parents: list[int]
    order: list[int]  # nodes of the default scene, parents before children
    mesh_nodes: list[tuple[int, int]]  # (node, mesh) in node order
    lights: list[SceneLight]
    channels: list[Channel] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return max((float(c.times[-1]) for c in self.channels), default=0.0)

    def world_matrices(self, t: float) -> np.ndarray:
        """World matrices (N, 4, 4) of every node at time ``t`` seconds."""
        nodes = self.gltf.nodes
        local = {}
        animated: dict[int, dict[str, np.ndarray]] = {}
        for c in self.channels:
            animated.setdefault(c.node, {})[c.path] = sample_channel(c, t)
        for i in self.order:
            node = nodes[i]
            if i not in animated:
                local[i] = node_matrix(self.path, node, i)
                continue
            a = animated[i]
            tr = a.get("translation", np.asarray(node.translation or [0.0, 0.0, 0.0], float))
            q = a.get("rotation", np.asarray(node.rotation or [0.0, 0.0, 0.0, 1.0], float))
            s = a.get("scale", np.asarray(node.scale or [1.0, 1.0, 1.0], float))
            local[i] = trs_matrix(tr, q, s)
        world = np.tile(np.eye(4), (len(nodes), 1, 1))
        for i in self.order:
            p = self.parents[i]
            world[i] = (world[p] if p >= 0 else np.eye(4)) @ local[i]
        return world


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation of a quaternion (x, y, z, w) (normalised here)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def trs_matrix(t, q, s) -> np.ndarray:
    """4x4 T * R * S (glTF 2.0 section 3.5.3)."""
    m = np.eye(4)
    m[:3, :3] = quat_matrix(q) * np.asarray(s, float)[None, :]
    m[:3, 3] = t
    return m


def _slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    dot = float(a @ b)
    if dot < 0:  # the shorter arc
        b, dot = -b, -dot
    if dot > 0.9995:
        r = a + u * (b - a)
    else:
        th = np.arccos(dot)
        r = (np.sin((1 - u) * th) * a + np.sin(u * th) * b) / np.sin(th)
    return r / np.linalg.norm(r)


def sample_channel(c: Channel, t: float) -> np.ndarray:
    """The channel's value at time ``t`` (glTF 2.0 Appendix C interpolation)."""
    cubic = c.interpolation == "CUBICSPLINE"
    vals = c.values[:, 1] if cubic else c.values
    if t <= c.times[0] or len(c.times) == 1:
        return vals[0].copy()
    if t >= c.times[-1]:
        return vals[-1].copy()
    k = int(np.searchsorted(c.times, t, side="right")) - 1
    t0, t1 = float(c.times[k]), float(c.times[k + 1])
    u = (t - t0) / (t1 - t0)
    if c.interpolation == "STEP":
        return vals[k].copy()
    if cubic:
        dt = t1 - t0
        v0, b0, a1, v1 = c.values[k, 1], c.values[k, 2], c.values[k + 1, 0], c.values[k + 1, 1]
        u2, u3 = u * u, u * u * u
        r = (2 * u3 - 3 * u2 + 1) * v0 + (u3 - 2 * u2 + u) * dt * b0 + (-2 * u3 + 3 * u2) * v1 + (u3 - u2) * dt * a1
        return r / np.linalg.norm(r) if c.path == "rotation" else r
    if c.path == "rotation":
        return _slerp(vals[k], vals[k + 1], u)
    return (1 - u) * vals[k] + u * vals[k + 1]


def _tree(p: Path, gltf) -> tuple[list[int], list[int]]:
    nodes = gltf.nodes if isinstance(gltf.nodes, list) else []
    parents = [-1] * len(nodes)
    for i, node in enumerate(nodes):
        children = node.children or []
        if not isinstance(children, list):
            raise InputError(p, f"node {i}: children is not a list")
        for c in children:
            gltf_index(p, c, nodes, f"node {i} child")
            if parents[c] >= 0 or c == i:
                raise InputError(p, f"node {c} has more than one parent (the node hierarchy is not a tree)")
            parents[c] = i
    if gltf.scenes:
        si = gltf_index(p, 0 if gltf.scene is None else gltf.scene, gltf.scenes, "scene")
        roots = list(gltf.scenes[si].nodes or [])
    else:
        roots = [i for i in range(len(nodes)) if parents[i] < 0]
    order: list[int] = []
    seen: set[int] = set()  # a set: a list's ``in`` made 50,000 nodes take 18 s
    stack = list(reversed(roots))
    while stack:
        i = stack.pop()
        gltf_index(p, i, nodes, "scene node")
        if i in seen or len(order) > len(nodes):
            raise InputError(p, "the node hierarchy has a cycle")
        seen.add(i)
        order.append(i)
        stack.extend(reversed(nodes[i].children or []))
    return parents, order


def _channels(p: Path, gltf, cache: dict) -> list[Channel]:
    out = []
    for ai, anim in enumerate(gltf.animations or []):
        for ci, ch in enumerate(anim.channels or []):
            tgt = ch.target
            if tgt is None or tgt.path not in PATHS or tgt.node is None:
                continue  # morph weights and pointer targets do not move geometry rigidly
            gltf_index(p, tgt.node, gltf.nodes, f"animation {ai} channel {ci}: node")
            sampler = anim.samplers[gltf_index(p, ch.sampler, anim.samplers, f"animation {ai} channel {ci}: sampler")]
            interp = sampler.interpolation or "LINEAR"
            if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
                raise InputError(p, f"animation {ai}: unknown interpolation {interp!r}")
            times = np.asarray(read_accessor(gltf, p, sampler.input, cache), float).ravel()
            values = np.asarray(read_accessor(gltf, p, sampler.output, cache), float)
            width = 4 if tgt.path == "rotation" else 3
            per = 3 if interp == "CUBICSPLINE" else 1
            if values.ndim != 2 or values.shape[1] != width or len(values) != per * len(times) or not len(times):
                raise InputError(
                    p, f"animation {ai} channel {ci}: {len(values)} {tgt.path} values for {len(times)} keys"
                )
            if np.any(np.diff(times) <= 0) or not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
                raise InputError(p, f"animation {ai} channel {ci}: key times must be finite and increasing")
            if per == 3:
                values = values.reshape(len(times), 3, width)
            out.append(Channel(int(tgt.node), tgt.path, times, values, interp))
    return out


def _lights(p: Path, gltf) -> list[SceneLight]:
    ext = (gltf.extensions or {}).get("KHR_lights_punctual") or {}
    defs = ext.get("lights", []) if isinstance(ext, dict) else []
    out = []
    for ni, node in enumerate(gltf.nodes or []):
        ref = (node.extensions or {}).get("KHR_lights_punctual")
        if not isinstance(ref, dict) or "light" not in ref:
            continue
        li = ref["light"]
        if not isinstance(li, int) or not 0 <= li < len(defs):
            raise InputError(p, f"node {ni}: KHR_lights_punctual light {li!r} does not exist")
        d = defs[li]
        kind = d.get("type")
        if kind == "directional":
            continue
        if kind not in ("point", "spot"):
            raise InputError(p, f"light {li}: unknown type {kind!r}")
        color = np.asarray(d.get("color", [1.0, 1.0, 1.0]), float) * float(d.get("intensity", 1.0))
        if color.shape != (3,) or not np.all(np.isfinite(color)) or np.any(color < 0):
            raise InputError(p, f"light {li}: colour and intensity must be finite and >= 0")
        if np.any(color > np.finfo(np.float32).max):  # the radiance it gives is float32
            raise InputError(p, f"light {li}: colour x intensity {color.max():.3g} is beyond float32 (3.4e38)")
        spot = d.get("spot") or {}
        inner, outer = float(spot.get("innerConeAngle", 0.0)), float(spot.get("outerConeAngle", np.pi / 4))
        if kind == "spot" and not 0 <= inner < outer <= np.pi / 2:
            raise InputError(p, f"light {li}: spot cone angles need 0 <= inner < outer <= pi/2")
        out.append(SceneLight(ni, kind, color, inner, outer))
    return out


def read_scene(path, rigid: bool = False) -> GltfScene:
    """Read an animated glTF scene (no buffers but the animation keys are read yet).

    ``rigid``: its meshes move rigidly with baked transfer (``prtkit animate``): a mesh node with a
    non-uniform scale, shear or mirror is refused in one line (:func:`is_similarity`).
    """
    p = Path(path)
    gltf = load_gltf(p)
    try:
        parents, order = _tree(p, gltf)
        cache: dict = {}
        mesh_nodes = []
        for i in order:
            m = gltf.nodes[i].mesh
            if m is not None:
                mesh_nodes.append((i, gltf_index(p, m, gltf.meshes, f"node {i}: mesh")))
        if not mesh_nodes:
            raise InputError(p, "the scene has no meshes")
        mesh_nodes.sort()
        scene = GltfScene(p, gltf, parents, order, mesh_nodes, _lights(p, gltf), _channels(p, gltf, cache))
        if rigid:
            _check_similarities(scene)
        return scene
    except (TypeError, AttributeError, KeyError):
        raise InputError(p, "malformed glTF (a field has the wrong type)") from None


def is_similarity(m: np.ndarray) -> bool:
    """Whether the 4x4 affine ``m`` is a rotation x uniform positive scale + translation: the only node
    transforms baked transfer can follow (no non-uniform scale, shear or mirror; the tolerances of
    :func:`prtkit.relight.dynamic.rigid_parts`)."""
    lin = np.asarray(m, float)[:3, :3]
    scales = np.linalg.norm(lin, axis=0)
    s = float(scales.mean())
    if not s > 0 or np.ptp(scales) > 1e-6 * s:
        return False
    rot = lin / s
    return bool(np.abs(rot.T @ rot - np.eye(3)).max() <= 1e-5 and np.linalg.det(rot) > 0)


def _check_similarities(scene: GltfScene) -> None:
    """Refuse a mesh node whose transform baked transfer cannot follow, as the SH .glb reader refuses its
    node (``prtkit.kinds.sh.glb``): its world matrix at rest (time 0) and every scale key of it and its
    ancestors must be a similarity (:func:`is_similarity`)."""
    world = scene.world_matrices(0.0)
    for node, _ in scene.mesh_nodes:
        ok = is_similarity(world[node])
        i = node
        while ok and i >= 0:
            for c in scene.channels:
                if c.node == i and c.path == "scale":
                    keys = c.values[:, 1] if c.values.ndim == 3 else c.values  # a cubic key's value
                    ok = ok and bool(np.all(keys > 0) and np.all(np.ptp(keys, axis=1) <= 1e-6 * keys.mean(axis=1)))
            i = scene.parents[i]
        if not ok:
            name = scene.gltf.nodes[node].name or "unnamed"
            raise InputError(
                scene.path,
                f"node {node} ({name}) has a non-uniform scale, shear or mirror, which baked transfer cannot "
                "follow: apply it to the mesh",
            )


def read_mesh_local(scene: GltfScene, mesh_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Triangles of mesh ``mesh_index`` in its own frame.

    Returns positions (V, 3), faces (F, 3), normals (V, 3) or None, albedo (V, 3).
    """
    p, gltf = scene.path, scene.gltf
    cache: dict = {}
    pos_l, face_l, nrm_l, col_l = [], [], [], []
    base = 0
    for prim in gltf.meshes[mesh_index].primitives or []:
        if (prim.mode if prim.mode is not None else 4) != 4:
            continue
        if (prim.extensions or {}).get("KHR_draco_mesh_compression") is not None:
            raise InputError(p, f"mesh {mesh_index} is Draco-compressed, which prtkit animate does not read")
        attrs = prim.attributes
        if attrs is None or attrs.POSITION is None:
            raise InputError(p, f"mesh {mesh_index}: a primitive has no POSITION attribute")
        pos = read_accessor(gltf, p, attrs.POSITION, cache)
        if pos.ndim != 2 or pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
            raise InputError(p, f"mesh {mesh_index}: POSITION must be finite VEC3")
        if prim.indices is not None:
            faces = read_faces(gltf, p, prim.indices, cache, f"mesh {mesh_index}: indices")
        else:
            faces = np.arange(len(pos) - len(pos) % 3).reshape(-1, 3)
        if faces.size and (faces.min() < 0 or faces.max() >= len(pos)):
            raise InputError(p, f"mesh {mesh_index}: face index out of range")
        nrm = read_accessor(gltf, p, attrs.NORMAL, cache) if attrs.NORMAL is not None else None
        if nrm is not None and nrm.shape != pos.shape:
            raise InputError(p, f"mesh {mesh_index}: NORMAL does not match POSITION")
        color = np.ones(3)
        if prim.material is not None:
            mat = gltf.materials[gltf_index(p, prim.material, gltf.materials, "material")]
            pbr = mat.pbrMetallicRoughness
            if pbr is not None and pbr.baseColorFactor is not None:
                color = np.asarray(pbr.baseColorFactor, float)[:3]
        pos_l.append(pos)
        face_l.append(faces + base)
        nrm_l.append(nrm)
        col_l.append(np.tile(color, (len(pos), 1)))
        base += len(pos)
    if not pos_l or base == 0:
        raise InputError(p, f"mesh {mesh_index} has no triangles to bake")
    normals = None if any(n is None for n in nrm_l) else np.vstack([n for n in nrm_l if n is not None])
    return np.vstack(pos_l), np.vstack(face_l), normals, np.vstack(col_l)


@dataclass
class NodeSpec:
    """A node for :func:`scene_glb`: a mesh (positions, faces) or a light (``light`` = KHR light dict), its rest
    translation/rotation and optional keys ``times`` (K,) with ``translations`` (K, 3) / ``rotations`` (K, 4)."""

    name: str
    positions: np.ndarray | None = None
    faces: np.ndarray | None = None
    color: tuple = (0.8, 0.8, 0.8)
    light: dict | None = None
    translation: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = (0.0, 0.0, 0.0, 1.0)
    times: np.ndarray | None = None
    translations: np.ndarray | None = None
    rotations: np.ndarray | None = None


def scene_glb(specs: list[NodeSpec]) -> bytes:
    """The .glb bytes of a flat scene of ``specs`` (one root node each, LINEAR animations, one animation).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.gltf_scene import NodeSpec, read_mesh_local, read_scene, scene_glb
    >>> keys = dict(times=[0.0, 2.0], translations=[[0.0, 0, 0], [2, 0, 0]])  # LINEAR: x = 1 at t = 1
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = open(os.path.join(d, "s.glb"), "wb").write(scene_glb([NodeSpec("t", np.eye(3), [[0, 1, 2]], **keys)]))
    ...     s = read_scene(os.path.join(d, "s.glb"), rigid=True)
    ...     pos, faces, _, albedo = read_mesh_local(s, 0)
    >>> s.duration, s.world_matrices(1.0)[0, :3, 3].tolist(), faces.tolist(), np.round(albedo[0], 4).tolist()
    (2.0, [1.0, 0.0, 0.0], [[0, 1, 2]], [0.8, 0.8, 0.8])
    """
    import pygltflib as g

    from .glb_builder import GlbBuilder

    b = GlbBuilder()
    nodes, meshes, materials, lights = [], [], [], []
    samplers, channels = [], []
    for i, sp in enumerate(specs):
        node = g.Node(
            name=sp.name, translation=list(map(float, sp.translation)), rotation=list(map(float, sp.rotation))
        )
        if sp.positions is not None and sp.faces is not None:
            pos = b.add(np.asarray(sp.positions, np.float32), "VEC3", 5126, 34962, minmax=True)
            idx = b.add(np.asarray(sp.faces, np.uint32).ravel(), "SCALAR", 5125, 34963)
            materials.append(g.Material(pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[*sp.color, 1.0])))
            prim = g.Primitive(attributes=g.Attributes(POSITION=pos), indices=idx, mode=4, material=len(materials) - 1)
            meshes.append(g.Mesh(name=sp.name, primitives=[prim]))
            node.mesh = len(meshes) - 1
        if sp.light is not None:
            lights.append(sp.light)
            node.extensions = {"KHR_lights_punctual": {"light": len(lights) - 1}}
        if sp.times is not None:
            tin = b.add(np.asarray(sp.times, np.float32), "SCALAR", 5126, None, minmax=False)
            b.accessors[tin].min, b.accessors[tin].max = [float(sp.times[0])], [float(sp.times[-1])]
            for path, keys, kind in (("translation", sp.translations, "VEC3"), ("rotation", sp.rotations, "VEC4")):
                if keys is not None:
                    out = b.add(np.asarray(keys, np.float32), kind, 5126, None)
                    samplers.append(g.AnimationSampler(input=tin, output=out, interpolation="LINEAR"))
                    channels.append(
                        g.AnimationChannel(
                            sampler=len(samplers) - 1, target=g.AnimationChannelTarget(node=i, path=path)
                        )
                    )
        nodes.append(node)
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=list(range(len(nodes))))],
        nodes=nodes,
        meshes=meshes,
        materials=materials,
        animations=[g.Animation(samplers=samplers, channels=channels)] if channels else [],
    )
    if lights:
        gltf.extensionsUsed = ["KHR_lights_punctual"]
        gltf.extensions = {"KHR_lights_punctual": {"lights": lights}}
    return b.finish(gltf)


__all__ = [
    "NodeSpec",
    "scene_glb",
    "Channel",
    "GltfScene",
    "SceneLight",
    "is_similarity",
    "read_mesh_local",
    "read_scene",
    "sample_channel",
    "trs_matrix",
]
