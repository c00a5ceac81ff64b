"""The LDPRT .glb (docs/format-bake.md, "LDPRT bakes"): the rest-pose mesh with the lobes as vertex attributes.

Attributes (lowercase, the names three.js exposes): POSITION, NORMAL,
TANGENT (VEC4, xyz the frame's tangent, w = -1 so that glTF's bitangent
cross(N, T) w is the frame's bitangent T x N), ``_ldprt_axis{i}`` (VEC3,
lobe i's axis in the local frame: x tangent, y normal, z bitangent),
``_ldprt_z{i}_{c}_{j}`` (VEC4, bands 4j .. 4j+3 of lobe i, channel c; zero
past the order) and ``_ldprt_neighbour`` (SCALAR float, the vertex whose
edge gave the tangent, -1 none; exact below 2**24 vertices).  A shader that
skins NORMAL and TANGENT rotates the axes with them (prt_ldprt.vert).
``meshes[0].extras.prtkit`` holds format, version, basis "ldprt", order,
lobes, channels, mode and meta.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import load_gltf, read_accessor
from ...io.gltf_indices import read_faces
from ...io.gltf_nodes import mesh_similarity
from ...limits import check_limit
from ...sh import MAX_LOBES, MAX_ORDER
from ..common.cpca_blocks import attribute
from .model import BASIS_LDPRT, LDPRT_FORMAT, LDPRT_VERSION, LdprtBake, pose_frames, validate_ldprt
from .skin_files import LdprtSkin, _skinned


def coeff_names(lobes: int, channels: int, order: int) -> list[list[list[str]]]:
    """Attribute names [lobe][channel][chunk of 4 bands].

    Examples
    --------
    Five bands of one lobe and channel take two VEC4 attributes:

    >>> coeff_names(1, 1, 5)
    [[['_ldprt_z0_0_0', '_ldprt_z0_0_1']]]
    """
    chunks = (order + 3) // 4
    return [[[f"_ldprt_z{i}_{c}_{j}" for j in range(chunks)] for c in range(channels)] for i in range(lobes)]


def save_ldprt_glb(path, b: LdprtBake, skin: LdprtSkin | None = None) -> None:
    """Write an LDPRT bake as .glb, atomically and deterministically (with ``skin``: skinned and animated).

    Examples
    --------
    >>> import tempfile
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.arange(6.0).reshape(3, 1, 1, 2)
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_glb(Path(d) / "l.glb", b)
    ...     back = load_ldprt_glb(Path(d) / "l.glb")
    >>> bool(np.array_equal(back.coeffs, z)), bool(np.allclose(back.axes, ax))
    (True, True)
    """
    validate_ldprt(b, path)
    if skin is not None:
        data = skin_glb(b, skin)
    else:
        builder, attrs, indices, extras = _glb_parts(b, path)
        data = builder.single_mesh(attrs, indices, extras)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _glb_parts(b: LdprtBake, path="bake") -> tuple[GlbBuilder, dict, int, dict]:
    """Builder, attributes, index accessor and extras of an LDPRT mesh."""
    import pygltflib as g

    if b.n_vertices >= 2**24:
        raise InputError(path, f"{b.n_vertices} vertices: the .glb stores neighbour indices as floats (< 2**24)")
    builder = GlbBuilder()
    add = builder.add
    frames = pose_frames(b)
    tangent = np.concatenate([frames[:, :, 0], -np.ones((b.n_vertices, 1))], 1)
    attrs = {
        "POSITION": add(b.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(frames[:, :, 1].astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
        "TANGENT": add(tangent.astype(np.float32), "VEC4", g.FLOAT, g.ARRAY_BUFFER),
        "_ldprt_neighbour": add(b.neighbours.astype(np.float32)[:, None], "SCALAR", g.FLOAT, g.ARRAY_BUFFER),
    }
    if b.uvs is not None:
        attrs["TEXCOORD_0"] = add(b.uvs.astype(np.float32), "VEC2", g.FLOAT, g.ARRAY_BUFFER)
    names = coeff_names(b.lobes, b.channels, b.order)
    chunks = len(names[0][0])
    padded = np.zeros((b.n_vertices, b.channels, b.lobes, 4 * chunks), np.float32)
    padded[..., : b.order] = b.coeffs
    for i in range(b.lobes):
        attrs[f"_ldprt_axis{i}"] = add(b.axes[:, i].astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER)
        for c in range(b.channels):
            for j, name in enumerate(names[i][c]):
                attrs[name] = add(padded[:, c, i, 4 * j : 4 * j + 4], "VEC4", g.FLOAT, g.ARRAY_BUFFER)
    indices = add(b.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    extras = {
        "prtkit": {
            "format": LDPRT_FORMAT,
            "version": LDPRT_VERSION,
            "basis": BASIS_LDPRT,
            "order": b.order,
            "lobes": b.lobes,
            "channels": b.channels,
            "mode": b.mode,
            "meta": b.meta,
        }
    }
    return builder, attrs, indices, extras


def ldprt_glb_info(path) -> dict | None:
    """``extras.prtkit`` of an LDPRT .glb, or None when the file is another .glb (or not one).

    Examples
    --------
    >>> import tempfile
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_glb(Path(d) / "l.glb", b)
    ...     info = ldprt_glb_info(Path(d) / "l.glb")
    >>> info["basis"], info["lobes"], info["order"], ldprt_glb_info("missing.glb")
    ('ldprt', 1, 2, None)
    """
    p = Path(path)
    if p.suffix.lower() != ".glb" or not p.is_file():
        return None
    try:
        gltf = load_gltf(p)
    except InputError:
        return None
    mesh = gltf.meshes[0] if gltf.meshes else None
    info = (mesh.extras or {}).get("prtkit") if mesh is not None and isinstance(mesh.extras, dict) else None
    return info if isinstance(info, dict) and info.get("basis") == BASIS_LDPRT else None


def load_ldprt_glb(path) -> LdprtBake:
    """Read an LDPRT .glb written by :func:`save_ldprt_glb`; InputError naming the file otherwise.

    Examples
    --------
    An SH bake's .glb is not an LDPRT one:

    >>> import tempfile
    >>> from prtkit.kinds.sh.glb import save_glb
    >>> from prtkit.kinds.sh.model import Bake
    >>> sh = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_glb(Path(d) / "sh.glb", sh)
    ...     try:
    ...         load_ldprt_glb(Path(d) / "sh.glb")
    ...     except InputError as exc:
    ...         print(exc.problem)
    not a prtkit LDPRT .glb (no extras.prtkit with basis ldprt)
    """
    p = Path(path)
    gltf = load_gltf(p)
    info = ldprt_glb_info(p)
    if info is None:
        raise InputError(p, "not a prtkit LDPRT .glb (no extras.prtkit with basis ldprt)")
    try:
        order, lobes, channels = (int(info[k]) for k in ("order", "lobes", "channels"))
        mode, meta = str(info["mode"]), info.get("meta") or {}
    except (KeyError, TypeError, ValueError):
        raise InputError(p, "extras.prtkit is incomplete (needs order, lobes, channels, mode)") from None
    bad_counts = not 1 <= order <= MAX_ORDER or not 1 <= lobes <= MAX_LOBES or channels not in (1, 3)
    if bad_counts or not isinstance(meta, dict):
        raise InputError(
            p, f"extras.prtkit: order {order} (1..{MAX_ORDER}), lobes {lobes} (1..{MAX_LOBES}), channels {channels}"
        )
    prim = gltf.meshes[0].primitives[0]
    raw_attrs = {k: v for k, v in vars(prim.attributes).items() if v is not None}
    cache: dict = {}

    def get(name: str, width: int, n: int | None) -> np.ndarray:
        a = read_accessor(gltf, p, attribute(raw_attrs, name, p), cache)
        a = a.reshape(len(a), -1)
        if a.shape[1] != width or (n is not None and len(a) != n):
            raise InputError(p, f"attribute {name} must be {width} floats per vertex, one per POSITION")
        return a.astype(np.float64)

    pos = get("POSITION", 3, None)
    v = len(pos)
    check_limit("mesh_elements", v, "positions", p)
    nrm = get("NORMAL", 3, v)
    # The node's rotation, scale and translation applied here (quantize adds them); a skinned node's is ignored.
    sim = mesh_similarity(gltf, p, 0, skinned_is_identity=True)
    if sim is not None:
        pos, nrm = sim.apply(pos, nrm)
    names = coeff_names(lobes, channels, order)
    axes = np.stack([get(f"_ldprt_axis{i}", 3, v) for i in range(lobes)], 1)
    coeffs = np.zeros((v, channels, lobes, 4 * len(names[0][0])))
    for i in range(lobes):
        for c in range(channels):
            for j, name in enumerate(names[i][c]):
                coeffs[:, c, i, 4 * j : 4 * j + 4] = get(name, 4, v)
    nb = get("_ldprt_neighbour", 1, v)[:, 0]
    if not np.all((nb == np.rint(nb)) & (nb >= -1) & (nb < v)):  # NaN fails too: checked before the int cast
        lossy = [e for e in ("KHR_draco_mesh_compression", "KHR_mesh_quantization") if e in (gltf.extensionsUsed or [])]
        why = f" (a tool quantised them: {lossy[0]})" if lossy else ""
        raise InputError(p, f"_ldprt_neighbour must hold {v} vertex indices or -1 (whole numbers in -1..{v - 1}){why}")
    uvs = get("TEXCOORD_0", 2, v) if meta.get("frame") == "uv" else None
    if prim.indices is None:
        raise InputError(p, "the LDPRT mesh has no indices")
    faces = read_faces(gltf, p, prim.indices, cache)
    b = LdprtBake(
        pos,
        nrm,
        faces,
        axes.astype(np.float32),
        coeffs[..., :order].astype(np.float32),
        np.rint(nb).astype(np.int32),
        order,
        mode,
        meta,
        uvs,
    )
    b = validate_ldprt(b, p)
    if "TANGENT" in raw_attrs:
        stored = get("TANGENT", 4, v)[:, :3]
        _check_frames(b, stored if sim is None else stored @ (sim.linear / sim.scale).T, p)
    return b


#: The largest angle between a stored TANGENT and the one its neighbour edge (or uv map) gives again: quantised
#: positions and tangents (KHR_mesh_quantization, meshopt) stay far inside; a neighbour index that points at
#: another vertex (the vertices reordered or welded) gives a tangent at a random angle.
_TANGENT_TOLERANCE_DEG = 25.0


def _check_frames(b: LdprtBake, stored: np.ndarray, p: Path) -> None:
    """InputError when the rest frames rebuilt from ``_ldprt_neighbour`` are not the TANGENTs written with them:
    the lobes are in those frames, so a tool that moved the vertices would relight them wrongly."""
    t = pose_frames(b)[:, :, 0]
    s = stored - np.sum(stored * b.normals, 1, keepdims=True) * b.normals  # onto the tangent plane, as the frames
    norm = np.linalg.norm(s, axis=1) * np.linalg.norm(t, axis=1)
    cos = np.sum(s * t, 1) / np.where(norm > 0, norm, 1.0)
    bad = int(np.count_nonzero((norm > 0) & ~(cos >= np.cos(np.radians(_TANGENT_TOLERANCE_DEG)))))
    if bad:
        raise InputError(
            p,
            f"its vertices were reordered or welded after prtkit wrote it: {bad} of {b.n_vertices} neighbour "
            "indices (_ldprt_neighbour) no longer give the stored tangents; re-run prtkit ldprt on the bake",
        )


def is_ldprt_file(path) -> bool:
    """True for an LDPRT bake file: an .npz with basis "ldprt" or a .glb whose extras.prtkit says so.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.kinds.ldprt.model import save_ldprt_npz
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_npz(Path(d) / "l.npz", b)
    ...     is_ldprt_file(Path(d) / "l.npz"), is_ldprt_file(Path(d) / "missing.glb")
    (True, False)
    """
    from .model import is_ldprt_npz

    return is_ldprt_npz(path) or ldprt_glb_info(path) is not None


def load_ldprt(path) -> LdprtBake:
    """Read an LDPRT bake from .npz or .glb (by suffix).

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.kinds.ldprt.model import save_ldprt_npz
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.arange(6.0).reshape(3, 1, 1, 2)
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_npz(Path(d) / "l.npz", b)
    ...     save_ldprt_glb(Path(d) / "l.glb", b)
    ...     a, g = load_ldprt(Path(d) / "l.npz"), load_ldprt(Path(d) / "l.glb")
    >>> bool(np.array_equal(a.coeffs, z)), bool(np.array_equal(g.coeffs, z))
    (True, True)
    """
    from .model import load_ldprt_npz

    if Path(path).suffix.lower() == ".glb":
        return load_ldprt_glb(path)
    return load_ldprt_npz(path)


def skin_glb(b: LdprtBake, skin: LdprtSkin) -> bytes:
    """The .glb bytes of an LDPRT bake with ``skin``: node 0 the skinned mesh, nodes 1..J the joints.

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.ldprt.skin_files import bending_tube
    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
    >>> m = finish_mesh("tube", p, f)
    >>> ax = np.tile([0, 1.0, 0], (30, 1, 1))
    >>> b = LdprtBake(m.positions, m.normals, m.faces, ax, np.ones((30, 1, 1, 2)), np.full(30, -1), 2, "unshadowed")
    >>> skin_glb(b, skin)[:4]
    b'glTF'
    """
    builder, attrs, indices, extras = _glb_parts(b)
    return _skinned(builder, attrs, indices, extras, skin)
