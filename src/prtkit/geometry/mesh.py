"""Triangle meshes for baking: loading, checking, normals, albedo.

The user's vertex order is kept exactly (no merging, no re-ordering), so a
bake's per-vertex arrays line up with the input file.  One exception: a mesh
whose file has no normals gets its normals computed and split at a crease
angle (:data:`DEFAULT_CREASE_ANGLE`, :func:`crease_split`), which appends
copies of the vertices on hard edges after the file's own.  OBJ, PLY, STL and OFF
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
from ..io.gltf import load_gltf
from ..io.images import srgb_to_linear
from .creases import CREASE_ANGLE_RANGE, DEFAULT_CREASE_ANGLE, check_crease_angle, split_creases
from .gltf_mesh import gltf_arrays
from .ply import declares_normals, read_fast

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
_FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Vertices or faces per slice of the checks and of the face areas: tens of MB of temporaries at most.
_ROWS = 1 << 15


def _slices(n: int):
    return ((a, min(n, a + _ROWS)) for a in range(0, n, _ROWS))


@dataclass
class Mesh:
    """A triangle mesh.

    positions : (V, 3) float64; faces : (F, 3) int64 indices into positions;
    normals : (V, 3) float64 unit vertex normals; albedo : (V, 3) float64
    linear RGB diffuse albedo in [0, 1], or None when the file has none.
    uvs : (V, 2) float64 texture coordinates (glTF's TEXCOORD_0 convention: u right,
    v down, (0, 0) the image's top-left corner), or None when the file has none.
    ``stats`` records what loading did (e.g. computed normals, degenerate faces).

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import Mesh
    >>> m = Mesh(np.array([[0.0, 0, 0], [3, 0, 0], [0, 4, 0]]), np.array([[0, 1, 2]]), np.tile([0.0, 0, 1], (3, 1)))
    >>> m.n_vertices, m.n_faces, m.bounds_diagonal()
    (3, 1, 5.0)
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray | None = None
    name: str = "mesh"
    stats: dict = field(default_factory=dict)
    uvs: np.ndarray | None = None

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


def _cross(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) edge cross products of the faces with corners ``p`` (F, 3, 3), and their lengths (twice the areas)."""
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return n, np.linalg.norm(n, axis=1)


def _unit(n: np.ndarray, area2: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(area2[:, None] > 0, n / np.where(area2 > 0, area2, 1.0)[:, None], 0.0)


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (F, 3) of counter-clockwise triangles, and face areas (F,).

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import face_normals
    >>> n, area = face_normals(np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0]]), np.array([[0, 1, 2]]))
    >>> n.tolist(), area.tolist()
    ([[0.0, 0.0, 1.0]], [2.0])
    """
    n, area2 = _cross(positions[faces])
    return _unit(n, area2), 0.5 * area2


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Vertex normals weighted by each face's corner angle (Thurmer & Wuthrich 1998).

    Angle weighting makes the normal independent of how a surface is
    triangulated.  Vertices with no (non-degenerate) face get +Y.

    Computed ``_ROWS`` faces at a time, corner by corner: each corner's weights are summed into the
    vertices in face order (``np.add.at`` continues the sums ``np.bincount`` makes), so the result has
    the bits of the whole-array computation with 24 bytes a vertex of temporaries.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import angle_weighted_normals
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 5]])
    >>> angle_weighted_normals(p, np.array([[0, 1, 2], [0, 2, 3]])).round(6).tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    """
    return _angle_weighted(positions, faces, None)


def _angle_weighted(positions: np.ndarray, faces: np.ndarray, skip: np.ndarray | None) -> np.ndarray:
    """``angle_weighted_normals(positions, faces[~skip])`` without the copy of the faces (skip None: none)."""
    out = np.zeros_like(positions, dtype=float)
    acc = np.empty((3, len(positions)))
    for c in range(3):
        acc[:] = 0.0
        for a, b in _slices(len(faces)):
            f = faces[a:b] if skip is None else faces[a:b][~skip[a:b]]
            p = positions[f]
            fn = _unit(*_cross(p))
            e1 = p[:, (c + 1) % 3] - p[:, c]
            e2 = p[:, (c + 2) % 3] - p[:, c]
            denom = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                cosang = np.where(denom > 0, np.einsum("ij,ij->i", e1, e2) / np.where(denom > 0, denom, 1), 1.0)
            ang = np.arccos(np.clip(cosang, -1.0, 1.0))
            w = fn * ang[:, None]
            for k in range(3):
                np.add.at(acc[k], f[:, c], w[:, k])
        for k in range(3):
            out[:, k] += acc[k]
    del acc
    for a, b in _slices(len(out)):
        o = out[a:b]
        norm = np.linalg.norm(o, axis=1)
        good = norm > 1e-30
        o[good] /= norm[good, None]
        o[~good] = (0.0, 1.0, 0.0)
    return out


def crease_split(positions: np.ndarray, faces: np.ndarray, crease_angle: float = DEFAULT_CREASE_ANGLE):
    """Split the vertices of ``faces`` at the edges whose faces meet at more than ``crease_angle`` degrees.

    Returns (faces (F, 3) re-indexed, source (K,)): the mesh's vertices are then ``positions`` followed
    by ``positions[source]``, and :func:`angle_weighted_normals` of it is smooth
    within each smoothing group and hard across creases.  A zero-area face joins its neighbours' group.

    Two faces folded at 90 degrees: split at 60 degrees the shared edge's two vertices get copies:

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import crease_split
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> faces, source = crease_split(p, np.array([[0, 1, 2], [0, 3, 1]]), 60.0)
    >>> sorted(source.tolist()), crease_split(p, np.array([[0, 1, 2], [0, 3, 1]]), 120.0)[1].tolist()
    ([0, 1], [])
    """
    pos = np.asarray(positions, dtype=float)
    f = np.array(faces, dtype=np.int64)
    angle = check_crease_angle(crease_angle)
    scale = max(float(np.linalg.norm(pos.max(0) - pos.min(0))), 1e-300) if len(pos) else 1.0
    degenerate = 0.5 * _cross(pos[f])[1] <= (1e-12 * scale) ** 2
    return f, split_creases(pos, f, degenerate, _angle_weighted(pos, f, degenerate), angle)


def check_mesh(path, positions, faces) -> tuple[np.ndarray, np.ndarray]:
    """Validate raw arrays; raise InputError naming ``path`` on any problem.  Returns float64 positions
    (``positions`` itself when it is float64) and a new int64 copy of the faces.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import check_mesh
    >>> check_mesh("t.ply", np.zeros((3, 3)), [[0, 1, 3]])
    Traceback (most recent call last):
    prtkit.errors.InputError: t.ply: ...
    """
    pos, f = _check(path, positions, faces)
    return pos, f.astype(np.int64)


def _check(path, positions, faces) -> tuple[np.ndarray, np.ndarray]:
    """:func:`check_mesh` without copying the faces; the checks run slice by slice (no whole-array temporaries)."""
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
    first_big = None
    for a, b in _slices(len(pos)):
        finite = np.isfinite(pos[a:b])
        if not np.all(finite):
            bad = a + int(np.argmax(~np.all(finite, axis=1)))
            raise InputError(path, f"vertex {bad} has a NaN or Inf position")
        # Bakes store and trace positions in float32: a coordinate past its range would become Inf there.
        big = np.abs(pos[a:b]) > _FLOAT32_MAX
        if first_big is None and np.any(big):
            first_big = a + int(np.argmax(np.any(big, axis=1)))
    if first_big is not None:
        raise InputError(path, f"vertex {first_big} has a coordinate beyond the float32 range (|x| > 3.4e38)")
    if not np.linalg.norm(pos.max(0) - pos.min(0)) <= _FLOAT32_MAX:  # compared in float64: no overflowing cast
        raise InputError(path, "the mesh's extent overflows float32 (bounding-box diagonal > 3.4e38)")
    if f.min() < 0 or f.max() >= pos.shape[0]:
        raise InputError(path, f"face index out of range (indices {f.min()}..{f.max()}, {pos.shape[0]} vertices)")
    return pos, f


def finish_mesh(path, positions, faces, normals=None, albedo=None, name="mesh", uvs=None, crease_angle=180.0) -> Mesh:
    """Check arrays, compute missing normals, count degenerate faces; keeps vertex order.

    Without ``normals``, the computed ones are split at edges whose faces meet at more than
    ``crease_angle`` degrees (0..180, ParameterError otherwise; 180, the default here: smooth across
    every edge, so the caller's vertices stay as given and any per-vertex data of theirs (a skin, a
    pose) still lines up; :func:`load_mesh` splits at :data:`DEFAULT_CREASE_ANGLE` by default): the
    vertices on such edges get copies, after the given ones (:func:`crease_split`), which carry their
    albedo and uvs; ``stats["crease_split_vertices"]`` counts them.  Given normals are kept as they are.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> m = finish_mesh("t.ply", np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> m.normals.tolist(), m.albedo
    ([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], None)
    """
    return _finish(path, positions, faces, normals, albedo, name, uvs, owned=False, crease_angle=crease_angle)


def _finish(path, positions, faces, normals, albedo, name, uvs, owned: bool, crease_angle=DEFAULT_CREASE_ANGLE) -> Mesh:
    """:func:`finish_mesh`; ``owned``: the caller hands the arrays over, so faces and normals are used and
    normalised in place.  Every step is per face or per vertex, done slice by slice: the same bits as
    whole-array numpy, with tens of MB of temporaries instead of several copies of the mesh."""
    angle = check_crease_angle(crease_angle)
    pos, f = _check(path, positions, faces)
    f = f.astype(np.int64, copy=not owned)
    scale = max(float(np.linalg.norm(pos.max(0) - pos.min(0))), 1e-300)
    degenerate = np.empty(len(f), bool)
    for a, b in _slices(len(f)):
        degenerate[a:b] = 0.5 * _cross(pos[f[a:b]])[1] <= (1e-12 * scale) ** 2
    stats: dict[str, int | float | str] = {"degenerate_faces": int(degenerate.sum())}
    source = np.zeros(0, np.int64)  # the vertices copied at creases (none with normals of the file's)
    if normals is not None:
        n = np.asarray(normals, dtype=float)
        if n.shape != pos.shape or not all(np.all(np.isfinite(n[a:b])) for a, b in _slices(len(n))):
            raise InputError(path, "vertex normals have the wrong shape or contain NaN/Inf")
        out = n if owned else np.empty_like(n)
        bad = np.zeros(len(n), bool)
        for a, b in _slices(len(n)):
            # Scale each row to a largest component of 1 first: a normal of 1e308s would overflow the norm.
            c = n[a:b] / np.maximum(np.abs(n[a:b]).max(axis=1, initial=0.0), 1e-300)[:, None]
            length = np.linalg.norm(c, axis=1)
            bad[a:b] = length < 1e-12
            if np.any(bad[a:b]):
                out[a:b] = c  # divided below, once its zero normals are replaced
            else:
                np.divide(c, length[:, None], out=out[a:b])
        if np.any(bad):
            # A zero normal in the file: fall back to the geometric normal for those vertices only.
            out[bad] = _angle_weighted(pos, f, degenerate)[bad]
            for a, b in _slices(len(n)):
                if np.any(bad[a:b]):
                    out[a:b] = out[a:b] / np.linalg.norm(out[a:b], axis=1)[:, None]
            stats["zero_normals_replaced"] = int(bad.sum())
        n = out
        stats["normals"] = "from file"
    else:
        n = _angle_weighted(pos, f, degenerate)
        stats["normals"] = "computed (angle-weighted)"
        stats["crease_angle"] = float(angle)  # recorded in the bake's meta: how its normals were made
        source = split_creases(pos, f, degenerate, n, angle)
    if albedo is not None:
        albedo = np.asarray(albedo, dtype=float)
        if albedo.ndim != 2 or albedo.shape[1] < 3 or len(albedo) != len(pos):
            raise InputError(path, "vertex colours do not match the vertex count")
        if not np.all(np.isfinite(albedo[:, :3])):
            raise InputError(path, "vertex colours contain NaN or Inf")
        albedo = np.clip(albedo[:, :3], 0.0, 1.0)
    if uvs is not None:
        uvs = np.asarray(uvs, dtype=float)
        if uvs.shape != (len(pos), 2) or not np.all(np.isfinite(uvs)):
            raise InputError(path, "texture coordinates do not match the vertex count or contain NaN/Inf")
    if len(source):
        # Hard edges: the copies of the vertices on them, after the file's; normals again, per group (a
        # vertex that was not split sums the same faces in the same order: the same bits as before).
        pos = np.concatenate([pos, pos[source]])
        albedo = None if albedo is None else np.concatenate([albedo, albedo[source]])
        uvs = None if uvs is None else np.concatenate([uvs, uvs[source]])
        n = _angle_weighted(pos, f, degenerate)
        stats["normals"] = f"computed (angle-weighted, split at creases over {angle:g} degrees)"
        stats["crease_split_vertices"] = len(source)
    return Mesh(pos, f, n, albedo, name=name, stats=stats, uvs=uvs)


# ---------------------------------------------------------------------------
# loading


def load_mesh(path, crease_angle=DEFAULT_CREASE_ANGLE) -> Mesh:
    """Load a mesh file (OBJ, PLY, STL, OFF, glTF, GLB) keeping its vertex order.

    A mesh whose file has no normals gets angle-weighted normals split at edges whose faces meet at
    more than ``crease_angle`` degrees (0..180; 180: smooth across every edge): the vertices on such
    edges get copies after the file's (:func:`finish_mesh`).  A file with normals keeps its vertices:
    a glTF's NORMAL is used; a PLY's nx/ny/nz and an OBJ's vn are not read (trimesh drops them), its
    normals are computed, never split.

    Raises :class:`prtkit.errors.InputError` (one line, naming the file) for a
    missing or unreadable file, an unknown format, an empty mesh, NaN/Inf
    positions or face indices out of range; ParameterError for a crease angle out of range.

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.mesh import load_mesh
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.obj").write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    ...     m = load_mesh(pathlib.Path(d, "t.obj"))
    >>> m.positions.shape, m.faces.tolist(), m.normals[0].tolist()
    ((3, 3), [[0, 1, 2]], [0.0, 0.0, 1.0])
    """
    angle = check_crease_angle(crease_angle)
    p = Path(path)
    if not p.is_file():
        raise InputError(p, "no such file")
    suffix = p.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(p, f"unknown mesh format {suffix!r} (expected one of {', '.join(MESH_SUFFIXES)})")
    if suffix in (".glb", ".gltf"):
        return _load_gltf(p, angle)
    return _load_trimesh(p, angle)


def _load_trimesh(p: Path, crease_angle: float = DEFAULT_CREASE_ANGLE) -> Mesh:
    if declares_normals(p):  # normals in the file, though not read: its vertices stay the file's
        crease_angle = CREASE_ANGLE_RANGE[1]
    if (fast := read_fast(p)) is not None:  # the common PLY/OBJ/STL/OFF layouts, without importing trimesh
        pos, faces, normals, rgb, uv = fast
        albedo = None if rgb is None else srgb_to_linear(rgb / 255.0)
        uvs = None if uv is None else np.asarray(uv, float) * (1, -1) + (0, 1)  # v down, as below
        return _finish(p, pos, faces, normals, albedo, p.stem, uvs, owned=True, crease_angle=crease_angle)
    return load_with_trimesh(p, crease_angle)


def load_with_trimesh(p: Path, crease_angle: float = DEFAULT_CREASE_ANGLE) -> Mesh:
    """:func:`load_mesh` of an OBJ, PLY, STL or OFF through trimesh alone: the reference of the fast readers
    (the crease angle as :func:`load_mesh` passes it, already 180 for a file that declares normals)."""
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
        elif (
            isinstance(visual, trimesh.visual.TextureVisuals)
            and visual.kind == "texture"
            and np.all(np.isfinite(np.asarray(visual.uv, float)))  # NaN UVs: refused below (no cast warnings)
        ):
            albedo = srgb_to_linear(np.asarray(visual.to_color().vertex_colors)[:, :3] / 255.0)
    except Exception:
        albedo = None  # colours are optional; geometry is what matters
    uv = getattr(loaded.visual, "uv", None)
    # trimesh's uv has v up (OBJ/PLY convention); the Mesh keeps glTF's v down.
    uvs = None if uv is None or np.shape(uv) != (len(pos), 2) else np.asarray(uv, float) * (1, -1) + (0, 1)
    return finish_mesh(p, pos, faces, normals, albedo, name=p.stem, uvs=uvs, crease_angle=crease_angle)


# --- glTF ------------------------------------------------------------------


def _load_gltf(p: Path, crease_angle: float = DEFAULT_CREASE_ANGLE) -> Mesh:
    gltf = load_gltf(p, lazy=True)
    try:
        pos, faces, normals, albedo, uvs = gltf_arrays(gltf, p)
        return _finish(p, pos, faces, normals, albedo, p.stem, uvs, owned=True, crease_angle=crease_angle)
    except (TypeError, AttributeError, KeyError):
        # A JSON field of the wrong kind (a list where an object belongs, a string for a number) that
        # the explicit checks below do not name: still one line naming the file.
        raise InputError(p, "malformed glTF (a field has the wrong type)") from None


def combine(meshes: list[Mesh]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Concatenate meshes into one (positions, faces) and the vertex offset of each.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import Mesh, combine
    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3))
    >>> pos, faces, offsets = combine([tri, tri])
    >>> pos.shape, faces.tolist(), offsets
    ((6, 3), [[0, 1, 2], [3, 4, 5]], [0, 3])
    """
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
    "crease_split",
    "check_crease_angle",
    "DEFAULT_CREASE_ANGLE",
    "CREASE_ANGLE_RANGE",
    "face_normals",
    "combine",
    "MESH_SUFFIXES",
]
