"""Triangle meshes for baking: loading, checking, normals, albedo.

The user's vertex order is kept exactly (no merging, no re-ordering), so a
bake's per-vertex arrays line up with the input file.  OBJ, PLY, STL and OFF
go through trimesh with ``process=False``; glTF/GLB (Draco-compressed too) is
read directly with pygltflib and DracoPy so node transforms, vertex colours
and material base colours are applied exactly as the glTF 2.0 spec says.

Positions are in the file's units, in the glTF frame (+Y up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.gltf import load_gltf, read_accessor, view_bytes
from ..io.images import srgb_to_linear

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


@dataclass
class Mesh:
    """A triangle mesh.

    positions : (V, 3) float64; faces : (F, 3) int64 indices into positions;
    normals : (V, 3) float64 unit vertex normals; albedo : (V, 3) float64
    linear RGB diffuse albedo in [0, 1], or None when the file has none.
    ``stats`` records what loading did (e.g. computed normals, degenerate faces).
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray | None = None
    name: str = "mesh"
    stats: dict = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return self.positions.shape[0]

    @property
    def n_faces(self) -> int:
        return self.faces.shape[0]

    def bounds_diagonal(self) -> float:
        if self.n_vertices == 0:
            return 0.0
        return float(np.linalg.norm(self.positions.max(0) - self.positions.min(0)))


# ---------------------------------------------------------------------------
# normals and checks


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (F, 3) of counter-clockwise triangles, and face areas (F,)."""
    p = positions[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(area2[:, None] > 0, n / np.where(area2 > 0, area2, 1.0)[:, None], 0.0)
    return unit, 0.5 * area2


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Vertex normals weighted by each face's corner angle (Thurmer & Wuthrich 1998).

    Angle weighting makes the normal independent of how a surface is
    triangulated.  Vertices with no (non-degenerate) face get +Y.
    """
    fn, area = face_normals(positions, faces)
    p = positions[faces]
    out = np.zeros_like(positions, dtype=float)
    for c in range(3):
        e1 = p[:, (c + 1) % 3] - p[:, c]
        e2 = p[:, (c + 2) % 3] - p[:, c]
        denom = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cosang = np.where(denom > 0, np.einsum("ij,ij->i", e1, e2) / np.where(denom > 0, denom, 1), 1.0)
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        w = fn * ang[:, None]
        for k in range(3):
            out[:, k] += np.bincount(faces[:, c], weights=w[:, k], minlength=len(positions))
    norm = np.linalg.norm(out, axis=1)
    good = norm > 1e-30
    out[good] /= norm[good, None]
    out[~good] = (0.0, 1.0, 0.0)
    return out


def check_mesh(path, positions, faces) -> tuple[np.ndarray, np.ndarray]:
    """Validate raw arrays; raise InputError naming ``path`` on any problem."""
    pos = np.asarray(positions, dtype=float)
    f = np.asarray(faces)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] == 0:
        raise InputError(path, "mesh has no vertices")
    if f.ndim != 2 or f.shape[0] == 0:
        raise InputError(path, "mesh has no triangles")
    if f.shape[1] != 3:
        raise InputError(path, f"faces must be triangles, got {f.shape[1]} indices per face")
    if not np.issubdtype(f.dtype, np.integer):
        raise InputError(path, "face indices are not integers")
    if not np.all(np.isfinite(pos)):
        bad = int(np.argmax(~np.all(np.isfinite(pos), axis=1)))
        raise InputError(path, f"vertex {bad} has a NaN or Inf position")
    if f.min() < 0 or f.max() >= pos.shape[0]:
        raise InputError(path, f"face index out of range (indices {f.min()}..{f.max()}, {pos.shape[0]} vertices)")
    return pos, f.astype(np.int64)


def finish_mesh(path, positions, faces, normals=None, albedo=None, name="mesh") -> Mesh:
    """Check arrays, compute missing normals, count degenerate faces; keeps vertex order."""
    pos, f = check_mesh(path, positions, faces)
    _, area = face_normals(pos, f)
    scale = max(float(np.linalg.norm(pos.max(0) - pos.min(0))), 1e-300)
    degenerate = area <= (1e-12 * scale) ** 2
    stats: dict[str, int | str] = {"degenerate_faces": int(degenerate.sum())}
    if normals is not None:
        n = np.asarray(normals, dtype=float)
        if n.shape != pos.shape or not np.all(np.isfinite(n)):
            raise InputError(path, "vertex normals have the wrong shape or contain NaN/Inf")
        length = np.linalg.norm(n, axis=1)
        bad = length < 1e-12
        if np.any(bad):
            # A zero normal in the file: fall back to the geometric normal for those vertices only.
            n = n.copy()
            n[bad] = angle_weighted_normals(pos, f[~degenerate])[bad]
            length = np.linalg.norm(n, axis=1)
            stats["zero_normals_replaced"] = int(bad.sum())
        n = n / length[:, None]
        stats["normals"] = "from file"
    else:
        n = angle_weighted_normals(pos, f[~degenerate])
        stats["normals"] = "computed (angle-weighted)"
    if albedo is not None:
        albedo = np.clip(np.asarray(albedo, dtype=float)[:, :3], 0.0, 1.0)
        if albedo.shape != pos.shape:
            raise InputError(path, "vertex colours do not match the vertex count")
    return Mesh(pos, f, n, albedo, name=name, stats=stats)


# ---------------------------------------------------------------------------
# loading


def load_mesh(path) -> Mesh:
    """Load a mesh file (OBJ, PLY, STL, OFF, glTF, GLB) keeping its vertex order.

    Raises :class:`prtkit.errors.InputError` (one line, naming the file) for a
    missing or unreadable file, an unknown format, an empty mesh, NaN/Inf
    positions or face indices out of range.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(p, "no such file")
    suffix = p.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(p, f"unknown mesh format {suffix!r} (expected one of {', '.join(MESH_SUFFIXES)})")
    if suffix in (".glb", ".gltf"):
        return _load_gltf(p)
    return _load_trimesh(p)


def _load_trimesh(p: Path) -> Mesh:
    import trimesh

    try:
        loaded = trimesh.load(str(p), process=False, maintain_order=True, force="mesh")
    except Exception as exc:  # trimesh raises many types for broken files
        raise InputError(
            p, f"cannot read mesh ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
        ) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError(p, "file holds no triangle mesh")
    pos = np.asarray(loaded.vertices)
    faces = np.asarray(loaded.faces)
    normals = None
    if "vertex_normals" in loaded._cache and len(pos):
        normals = np.asarray(loaded._cache["vertex_normals"])
    albedo = None
    try:
        visual = loaded.visual
        if isinstance(visual, trimesh.visual.ColorVisuals) and visual.kind == "vertex":
            albedo = srgb_to_linear(np.asarray(visual.vertex_colors)[:, :3] / 255.0)
        elif isinstance(visual, trimesh.visual.TextureVisuals) and visual.kind == "texture":
            albedo = srgb_to_linear(np.asarray(visual.to_color().vertex_colors)[:, :3] / 255.0)
    except Exception:
        albedo = None  # colours are optional; geometry is what matters
    return finish_mesh(p, pos, faces, normals, albedo, name=p.stem)


# --- glTF ------------------------------------------------------------------


def _node_matrix(node) -> np.ndarray:
    if node.matrix is not None and len(node.matrix) == 16:
        return np.asarray(node.matrix, dtype=float).reshape(4, 4).T  # glTF stores column-major
    t = np.asarray(node.translation if node.translation is not None else [0, 0, 0], dtype=float)
    x, y, z, w = node.rotation if node.rotation is not None else [0, 0, 0, 1]
    s = np.asarray(node.scale if node.scale is not None else [1, 1, 1], dtype=float)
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


def _load_gltf(p: Path) -> Mesh:
    gltf = load_gltf(p)
    cache: dict = {}
    parts_pos, parts_faces, parts_nrm, parts_col = [], [], [], []
    any_normals_missing = False
    any_colour = False
    base = 0

    def visit(ni: int, parent: np.ndarray, depth: int = 0):
        nonlocal base, any_normals_missing, any_colour
        if depth > 64 or ni >= len(gltf.nodes):
            raise InputError(p, "node hierarchy is cyclic or refers to a missing node")
        node = gltf.nodes[ni]
        world = parent @ _node_matrix(node)
        if node.mesh is not None:
            for prim in gltf.meshes[node.mesh].primitives:
                mode = 4 if prim.mode is None else prim.mode
                if mode != 4:
                    continue  # points/lines carry no surface to bake
                pos, faces, nrm, col = _read_primitive(gltf, p, prim, cache)
                lin = world[:3, :3]
                pos = pos @ lin.T + world[:3, 3]
                if nrm is not None:
                    nrm = nrm @ np.linalg.inv(lin)  # inverse transpose, applied to row vectors
                if np.linalg.det(lin) < 0:
                    faces = faces[:, ::-1]  # mirrored node: keep the front faces outward
                parts_pos.append(pos)
                parts_faces.append(faces + base)
                parts_nrm.append(nrm)
                any_normals_missing |= nrm is None
                parts_col.append(col)
                any_colour |= col is not None
                base += len(pos)
        for child in node.children or []:
            visit(child, world, depth + 1)

    scene_index = gltf.scene if gltf.scene is not None else 0
    if not gltf.scenes:
        roots = list(range(len(gltf.nodes)))
    else:
        if scene_index >= len(gltf.scenes):
            raise InputError(p, f"scene {scene_index} does not exist")
        roots = gltf.scenes[scene_index].nodes or []
    for r in roots:
        visit(r, np.eye(4))
    if not parts_pos:
        raise InputError(p, "glTF scene holds no triangle mesh")
    pos = np.vstack(parts_pos)
    faces = np.vstack(parts_faces)
    normals = None if any_normals_missing else np.vstack(parts_nrm)
    albedo = None
    if any_colour:
        albedo = np.vstack([c if c is not None else np.ones((len(q), 3)) for c, q in zip(parts_col, parts_pos)])
    return finish_mesh(p, pos, faces, normals, albedo, name=p.stem)


def _read_primitive(gltf, p: Path, prim, cache):
    ext = (prim.extensions or {}).get("KHR_draco_mesh_compression")
    attrs = prim.attributes
    if ext is not None:
        import DracoPy

        data, off, _ = view_bytes(gltf, p, ext["bufferView"], cache)
        view = gltf.bufferViews[ext["bufferView"]]
        try:
            dm = DracoPy.decode(data[off : off + view.byteLength])
        except Exception:
            raise InputError(p, "cannot decode the Draco-compressed mesh") from None
        pos = np.asarray(dm.points, dtype=float).reshape(-1, 3)
        faces = np.asarray(dm.faces, dtype=np.int64).reshape(-1, 3)
        nrm = (
            np.asarray(dm.normals, dtype=float).reshape(-1, 3)
            if getattr(dm, "normals", None) is not None and len(dm.normals)
            else None
        )
        col = None
        colours = getattr(dm, "colors", None)
        if colours is not None and len(colours):
            c = np.asarray(colours).reshape(len(pos), -1)[:, :3]
            col = c / 255.0 if c.dtype == np.uint8 else c.astype(float)
    else:
        if attrs.POSITION is None:
            raise InputError(p, "a mesh primitive has no POSITION attribute")
        pos = read_accessor(gltf, p, attrs.POSITION, cache)
        nrm = read_accessor(gltf, p, attrs.NORMAL, cache) if attrs.NORMAL is not None else None
        if prim.indices is not None:
            idx = read_accessor(gltf, p, prim.indices, cache).astype(np.int64)
            if idx.size % 3:
                raise InputError(p, "triangle index count is not a multiple of 3")
            faces = idx.reshape(-1, 3)
        else:
            if len(pos) % 3:
                raise InputError(p, "non-indexed triangle vertex count is not a multiple of 3")
            faces = np.arange(len(pos)).reshape(-1, 3)
        col = read_accessor(gltf, p, attrs.COLOR_0, cache)[:, :3] if attrs.COLOR_0 is not None else None
    if faces.size and (faces.min() < 0 or faces.max() >= len(pos)):
        raise InputError(p, f"face index out of range (indices {faces.min()}..{faces.max()}, {len(pos)} vertices)")
    # glTF colours are linear; the material's base colour factor multiplies them.
    factor = None
    if prim.material is not None and prim.material < len(gltf.materials):
        pbr = gltf.materials[prim.material].pbrMetallicRoughness
        if pbr is not None and pbr.baseColorFactor is not None:
            factor = np.asarray(pbr.baseColorFactor[:3], dtype=float)
    if factor is not None:
        col = (np.ones((len(pos), 3)) if col is None else col) * factor
    return pos, faces, nrm, col


def combine(meshes: list[Mesh]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Concatenate meshes into one (positions, faces) and the vertex offset of each."""
    offs, pos, faces = [], [], []
    base = 0
    for m in meshes:
        offs.append(base)
        pos.append(m.positions)
        faces.append(m.faces + base)
        base += m.n_vertices
    return np.vstack(pos), np.vstack(faces), offs


__all__ = [
    "Mesh",
    "load_mesh",
    "finish_mesh",
    "check_mesh",
    "angle_weighted_normals",
    "face_normals",
    "combine",
    "MESH_SUFFIXES",
]
