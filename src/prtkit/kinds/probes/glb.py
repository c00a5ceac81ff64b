"""The probe grid's ``.glb`` (docs/probes.md, "Files"): the grid in a root vendor extension, and optionally the
scene it was baked in as a plain mesh, so that one file is all the web viewer needs.

The root's ``extensions.PRTKIT_probe_transfer`` (listed in ``extensionsUsed``, not required: any other glTF
reader sees the scene mesh, or an empty asset) holds the grid in its JSON, ``format`` ("prtkit-probe-bake"),
``version``, ``convention``, ``counts`` [NX, NY, NZ], ``bounds`` [[lo], [hi]], ``order``, ``rays``, ``mode``,
``far``, ``depthSize`` S and ``meta``, and per-probe arrays as accessors, probe row (i NY + j) NZ + k:

=================  ==========================  =============================================
key                accessor                    what
=================  ==========================  =============================================
``positions``      VEC3 float, P               where each probe was baked (moved out of solids)
``requested``      VEC3 float, P               the grid point
``valid``          SCALAR unsigned byte, P     1: used in interpolation; 0: no weight
``moved``          SCALAR unsigned byte, P     1: moved out of geometry
``backFraction``   SCALAR float, P             rays that hit a back face
``meanDistance``   SCALAR float, P             mean hit distance over all rays
``transfer``       SCALAR float, P n^4         M per probe, row-major (n^2, n^2)
``depth``          VEC2 float, P S^2           mean, mean square hit distance per octahedral texel
=================  ==========================  =============================================

Every count is checked against the grid before anything is read.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import load_gltf, read_accessor
from ...io.gltf_indices import read_faces
from ...io.gltf_nodes import mesh_similarity
from ...limits import check_limit
from ...transfer import ORDER
from ..common.meta import CONVENTION
from .model import ProbeBake, validate_probes

EXTENSION = "PRTKIT_probe_transfer"
GLB_FORMAT = "prtkit-probe-bake"
GLB_VERSION = 1
FLOAT, UBYTE, UINT = 5126, 5121, 5125
#: (key, accessor type, component type, values per probe: "1", "n4" or "s2") of the extension's arrays.
_ARRAYS = (
    ("positions", "VEC3", FLOAT, "1"),
    ("requested", "VEC3", FLOAT, "1"),
    ("valid", "SCALAR", UBYTE, "1"),
    ("moved", "SCALAR", UBYTE, "1"),
    ("backFraction", "SCALAR", FLOAT, "1"),
    ("meanDistance", "SCALAR", FLOAT, "1"),
    ("transfer", "SCALAR", FLOAT, "n4"),
    ("depth", "VEC2", FLOAT, "s2"),
)


def save_probes_glb(path, bake: ProbeBake, scene=None) -> None:
    """Write a probe grid as ``.glb`` (layout in the module docstring), atomically; the same bake gives the
    same bytes.  ``scene``: a mesh (``positions`` (V, 3), ``normals`` (V, 3) unit, ``faces`` (F, 3)), e.g.
    :func:`prtkit.geometry.load_mesh`, written as the file's one mesh for the viewer to draw.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.kinds.probes.model import ProbeBake
    >>> p = 2
    >>> b = ProbeBake(np.array([[0, 0, 0], [2, 1, 1.0]]), (2, 1, 1), 2, 16, "shadowed",
    ...               np.tile(np.eye(4, dtype=np.float32), (p, 1, 1)), np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]),
    ...               np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]), np.ones(p, bool), np.zeros(p, bool),
    ...               np.zeros(p, np.float32), np.ones(p, np.float32), np.ones((p, 4, 2), np.float32), 3.0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_probes_glb(Path(d) / "g.glb", b)
    ...     back = load_probes_glb(Path(d) / "g.glb")
    >>> back.counts, np.array_equal(back.transfer, b.transfer), is_probes_glb(Path(d) / "none.glb")
    ((2, 1, 1), True, False)
    """
    import pygltflib as g

    validate_probes(bake, path)
    p, n2 = bake.n_probes, bake.order * bake.order
    builder = GlbBuilder()
    values: dict[str, np.ndarray] = {
        "positions": bake.positions.astype(np.float32),
        "requested": bake.requested.astype(np.float32),
        "valid": bake.valid.astype(np.uint8),
        "moved": bake.moved.astype(np.uint8),
        "backFraction": bake.back_fraction.astype(np.float32),
        "meanDistance": bake.mean_distance.astype(np.float32),
        "transfer": bake.transfer.astype(np.float32).reshape(p * n2 * n2),
        "depth": bake.depth.astype(np.float32).reshape(-1, 2),
    }
    ext: dict = {
        "format": GLB_FORMAT,
        "version": GLB_VERSION,
        "convention": CONVENTION,
        "counts": [int(c) for c in bake.counts],
        "bounds": [[float(x) for x in row] for row in np.asarray(bake.bounds, np.float64)],
        "order": int(bake.order),
        "rays": int(bake.rays),
        "mode": str(bake.mode),
        "far": float(bake.far),
        "depthSize": bake.depth_size,
        "meta": json.loads(json.dumps(bake.meta, sort_keys=True)),
    }
    for key, kind, ctype, _ in _ARRAYS:
        ext[key] = builder.add(values[key], kind, ctype, None)
    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="prtkit"), extensionsUsed=[EXTENSION])
    gltf.extensions = {EXTENSION: ext}
    if scene is not None:
        pos = np.asarray(scene.positions, np.float32)
        nrm = np.asarray(scene.normals, np.float32)
        faces = np.asarray(scene.faces, np.uint32).reshape(-1)
        if pos.ndim != 2 or pos.shape[1] != 3 or nrm.shape != pos.shape or (len(faces) and faces.max() >= len(pos)):
            raise InputError(
                path, f"scene: (V, 3) positions and normals and faces indexing them expected, got {pos.shape}"
            )
        attrs = g.Attributes(
            POSITION=builder.add(pos, "VEC3", FLOAT, g.ARRAY_BUFFER, minmax=True),
            NORMAL=builder.add(nrm, "VEC3", FLOAT, g.ARRAY_BUFFER),
        )
        indices = builder.add(faces, "SCALAR", UINT, g.ELEMENT_ARRAY_BUFFER)
        gltf.meshes = [g.Mesh(name="scene", primitives=[g.Primitive(attributes=attrs, indices=indices, mode=4)])]
        gltf.nodes = [g.Node(mesh=0, name="scene")]
        gltf.scenes, gltf.scene = [g.Scene(nodes=[0])], 0
    data = builder.finish(gltf)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _extension(gltf) -> dict | None:
    ext = getattr(gltf, "extensions", None)
    got = ext.get(EXTENSION) if isinstance(ext, dict) else None
    return got if isinstance(got, dict) else None


def is_probes_glb(path) -> bool:
    """Whether ``path`` is a ``.glb`` whose root has the ``PRTKIT_probe_transfer`` extension (its JSON only is
    read); False for anything else or an unreadable file."""
    p = Path(path)
    try:
        return p.suffix.lower() == ".glb" and p.is_file() and _extension(load_gltf(p, lazy=True)) is not None
    except InputError:
        return False


def _int(x, what: str, p: Path, lo: int = 0) -> int:
    if isinstance(x, bool) or not isinstance(x, int) or x < lo:
        raise InputError(p, f"{EXTENSION}.{what}: expected an integer >= {lo}, got {x!r}")
    return x


def _accessor(gltf, p: Path, ext: dict, key: str, kind: str, ctype: int, count: int) -> np.ndarray:
    """The extension's accessor ``key``, its type and count checked before it is read."""
    index = _int(ext.get(key), key, p)
    if index >= len(gltf.accessors or []):
        raise InputError(p, f"{EXTENSION}.{key}: accessor {index} does not exist")
    acc = gltf.accessors[index]
    if acc.type != kind or acc.componentType != ctype or acc.count != count or acc.normalized:
        raise InputError(
            p, f"{EXTENSION}.{key}: expected {count} x {kind} of componentType {ctype}, got accessor {index}: "
            f"{acc.count} x {acc.type} of {acc.componentType}",
        )  # fmt: skip
    return read_accessor(gltf, p, index, {})


def load_probes_glb(path) -> ProbeBake:
    """Read a probe grid ``.glb`` of :func:`save_probes_glb`; one-line InputError naming the file otherwise
    (counts, types and sizes are checked against the grid before any array is read)."""
    p = Path(path)
    gltf = load_gltf(p)
    ext = _extension(gltf)
    if ext is None:
        raise InputError(p, f"not a prtkit probe grid (the root has no {EXTENSION} extension)")
    if ext.get("format") != GLB_FORMAT or ext.get("version") != GLB_VERSION:
        raise InputError(p, f"{EXTENSION}: format {ext.get('format')!r} version {ext.get('version')!r} is not "
                         f"{GLB_FORMAT!r} {GLB_VERSION}")  # fmt: skip
    try:
        counts = tuple(_int(c, "counts", p, 1) for c in ext["counts"])
        bounds = np.array(ext["bounds"], dtype=np.float64)
        order, rays, size = _int(ext["order"], "order", p, 1), _int(ext["rays"], "rays", p, 1), ext["depthSize"]
        size = _int(size, "depthSize", p, 1)
        mode, far, meta = ext["mode"], float(ext["far"]), ext.get("meta", {})
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(p, f"{EXTENSION}: a field is missing or has the wrong type ({exc})") from None
    if len(counts) != 3 or bounds.shape != (2, 3) or not isinstance(mode, str):
        raise InputError(p, f"{EXTENSION}: counts [NX, NY, NZ], bounds [[lo], [hi]] and a text mode expected")
    if not ORDER.lo <= order <= ORDER.hi:
        raise InputError(p, f"order {order} is outside {ORDER.lo}..{ORDER.hi}")
    n = check_limit("mesh_elements", counts[0] * counts[1] * counts[2], "probes", p)
    n2 = order * order
    check_limit("mesh_elements", n * size * size, "depth texels", p)
    if not isinstance(meta, dict):
        raise InputError(p, f"{EXTENSION}.meta must be a JSON object")
    per = {"1": n, "n4": n * n2 * n2, "s2": n * size * size}
    a = {key: _accessor(gltf, p, ext, key, kind, ctype, per[rows]) for key, kind, ctype, rows in _ARRAYS}
    for key in ("valid", "moved"):
        if a[key].size and a[key].max() > 1:
            raise InputError(p, f"{EXTENSION}.{key}: values must be 0 or 1")
    b = ProbeBake(
        bounds,
        counts,  # type: ignore[arg-type]
        order,
        rays,
        mode,
        a["transfer"].astype(np.float32).reshape(n, n2, n2),
        a["positions"].astype(np.float32).astype(np.float64),
        a["requested"].astype(np.float32).astype(np.float64),
        a["valid"].astype(bool),
        a["moved"].astype(bool),
        a["backFraction"].astype(np.float32),
        a["meanDistance"].astype(np.float32),
        a["depth"].astype(np.float32).reshape(n, size * size, 2),
        far,
        meta,
    )
    return validate_probes(b, p)


def load_probes_scene(path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The scene mesh a probe ``.glb`` carries, in world space (the frame of the grid's ``bounds``): (positions
    (V, 3) float64, unit normals (V, 3) float64, faces (F, 3) int64), or None for a file without a mesh.

    Read as glTF allows it, so that a file a glTF tool rewrote (tests/kinds/probes/test_probe_scene_tools.py)
    gives the original's scene: any accessor layout :func:`prtkit.io.gltf.read_accessor` reads (interleaved,
    normalised integers, Draco, meshopt), indices through :func:`prtkit.io.gltf_indices.read_faces`, and the
    transform of the node holding mesh 0 (:func:`prtkit.io.gltf_nodes.mesh_similarity`: quantize's translation
    and uniform scale, any rotation) applied, normals turned with it and back to unit length (quantised normals
    are not quite unit).  A non-uniform scale, shear or mirror, a missing attribute or an index past the
    vertices: one-line InputError naming the file.

    Examples
    --------
    >>> import tempfile
    >>> import pygltflib as g
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.probes.model import ProbeBake
    >>> b = ProbeBake(np.array([[0, 0, 0], [1, 1, 1.0]]), (1, 1, 1), 1, 1, "shadowed", np.ones((1, 1, 1), np.float32),
    ...               np.full((1, 3), 0.5), np.full((1, 3), 0.5), np.ones(1, bool), np.zeros(1, bool),
    ...               np.zeros(1, np.float32), np.ones(1, np.float32), np.ones((1, 1, 2), np.float32), 3.0)
    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0.0, 0.0, 1.0], (3, 1)))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_probes_glb(Path(d) / "s.glb", b, scene=tri)
    ...     gl = g.GLTF2().load(str(Path(d) / "s.glb"))
    ...     gl.nodes[0].translation, gl.nodes[0].scale = [1.0, 0.0, 0.0], [2.0, 2.0, 2.0]
    ...     _ = gl.save(str(Path(d) / "moved.glb"))
    ...     pos, nrm, faces = load_probes_scene(Path(d) / "moved.glb")
    >>> pos.tolist(), nrm[0].tolist(), faces.tolist()
    ([[3.0, 0.0, 0.0], [1.0, 2.0, 0.0], [1.0, 0.0, 2.0]], [0.0, 0.0, 1.0], [[0, 1, 2]])
    """
    p = Path(path)
    gltf = load_gltf(p)
    if not gltf.meshes:
        return None
    if not gltf.meshes[0].primitives:
        raise InputError(p, "the scene mesh has no primitives")
    prim = gltf.meshes[0].primitives[0]
    if prim.attributes.POSITION is None or prim.attributes.NORMAL is None or prim.indices is None:
        raise InputError(p, "the scene mesh needs POSITION, NORMAL and indices")
    cache: dict = {}
    pos = np.asarray(read_accessor(gltf, p, prim.attributes.POSITION, cache), dtype=np.float64)
    nrm = np.asarray(read_accessor(gltf, p, prim.attributes.NORMAL, cache), dtype=np.float64)
    faces = read_faces(gltf, p, prim.indices, cache, "the scene mesh's indices")
    if pos.ndim != 2 or pos.shape[1] != 3 or nrm.shape != pos.shape:
        raise InputError(p, f"the scene mesh: POSITION {pos.shape} and NORMAL {nrm.shape} must be (V, 3) alike")
    if faces.size and (faces.min() < 0 or faces.max() >= len(pos)):
        raise InputError(p, f"the scene mesh: {faces.size} indices, not triangles of its {len(pos)} vertices")
    sim = mesh_similarity(gltf, p, 0)
    if sim is not None:
        pos, nrm = sim.apply(pos, nrm)
    elif gltf.accessors[prim.attributes.NORMAL].normalized:
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
    return pos, nrm, faces
