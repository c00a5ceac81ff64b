"""The .glb bake file (docs/format-bake.md): the mesh with transfer as custom VEC4 vertex attributes.

Metadata lives in ``meshes[0].extras.prtkit``; a compressed bake stores its
CPCA form (prtkit.kinds.common.cpca_blocks).  Writes are atomic and deterministic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError
from ...geometry.mesh import angle_weighted_normals, check_mesh
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import load_gltf, read_accessor
from ...io.gltf_indices import read_faces
from ...io.gltf_nodes import mesh_similarity
from ...io.vec4 import pack_vec4
from ...limits import check_limit
from ...sh import MAX_ORDER
from ..common.cpca_blocks import attribute, decompress_checked, glb_add_cpca, glb_read_cpca
from ..common.meta import FORMAT, VERSION
from .glossy_glb import glb_add_quantized, glb_read_quantized, resolve_transfer_bits
from .model import Bake, is_matrix_bake, validate


def _attr_names(set_name: str | None, count: int) -> list[str]:
    # Lowercase: three.js's GLTFLoader lowercases custom attribute names, so these are the names it exposes.
    stem = "_prt" if set_name is None else f"_prt_{set_name.lower()}_"
    return [f"{stem}{i}" for i in range(count)]


def save_glb(
    path,
    bake: Bake,
    colors: np.ndarray | None = None,
    *,
    transfer_bits: int | str = "auto",
    cpca_weights: str = "float",
) -> None:
    """Write the mesh with transfer as custom VEC4 vertex attributes (docs/format-bake.md).

    ``colors`` (V, 3) in [0, 1], linear, becomes COLOR_0 (used by relight).  ``transfer_bits``: the dense
    sets as float32 (32) or normalized 16/8-bit integers with a scale and offset per value
    (:mod:`prtkit.kinds.sh.glossy_glb`); ``"auto"`` quantises big glossy bakes to 16 bits, nothing else.
    ``cpca_weights``: a compressed bake's 8/16-bit weights as ``"float"`` (kept by Blender) or
    ``"normalized"`` integers (smaller; Blender drops them), :func:`prtkit.kinds.common.cpca_blocks.glb_add_cpca`.

    Examples
    --------
    A float32 .glb holds the transfer exactly; 8 bits hold it to half a step of the value range.

    >>> import tempfile
    >>> t = np.random.default_rng(1).random((3, 1, 4)).astype(np.float32)
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_glb(Path(d) / "exact.glb", b)
    ...     save_glb(Path(d) / "small.glb", b, transfer_bits=8)
    ...     exact, small = load_glb(Path(d) / "exact.glb"), load_glb(Path(d) / "small.glb")
    >>> bool(np.array_equal(exact.transfer, t)), bool(np.abs(small.transfer - t).max() <= 1 / 254 + 1e-6)
    (True, True)
    """
    import pygltflib as g

    validate(bake, path)
    builder = GlbBuilder()
    add = builder.add
    attrs = {
        "POSITION": add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    if colors is not None:
        attrs["COLOR_0"] = add(np.clip(colors, 0, 1).astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER)
    sets_meta = {}
    quantization = {}
    per_vertex = int(np.prod(np.shape(bake.transfer)[1:]))
    bits = resolve_transfer_bits(transfer_bits, len(bake.positions), per_vertex, is_matrix_bake(bake))
    compression = None
    if bake.compressed is not None:
        compression = glb_add_cpca(bake.compressed, add, attrs, g, cpca_weights)
    for name in ([] if compression else [bake.mode]) + [s for s in bake.sets if s != bake.mode]:
        t = bake.transfer_set(name)
        packed = pack_vec4(t.reshape(len(t), -1)).reshape(len(t), -1, 4)  # (V, attributes, 4)
        names = _attr_names(None if name == bake.mode else name, packed.shape[1])
        if bits == 32:
            for i, an in enumerate(names):
                attrs[an] = add(packed[:, i], "VEC4", g.FLOAT, g.ARRAY_BUFFER)
        else:
            quantization[name] = glb_add_quantized(t.reshape(len(t), -1), bits, names, add, attrs, g)
        sets_meta[name] = names
    indices = add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    extras = {
        "prtkit": {
            "format": FORMAT,
            "version": VERSION,
            "convention": bake.convention,
            "order": int(bake.order),
            "channels": bake.channels,
            "mode": bake.mode,
            "sets": sets_meta,
            "layout": (
                "per vertex: channel-major, then matrix row i, then column j (SH indices k=l(l+1)+m), "
                "packed 4 per VEC4 attribute, zero padded"
            )
            if is_matrix_bake(bake)
            else "per vertex: channel-major, then SH index k=l(l+1)+m, packed 4 per VEC4 attribute, zero padded",
            "meta": bake.meta,
        }
    }
    if compression:
        extras["prtkit"]["compression"] = compression
    if quantization:
        extras["prtkit"]["quantization"] = quantization
    data = builder.single_mesh(attrs, indices, extras)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def load_glb(path) -> Bake:
    """Read a .glb bake written by :func:`save_glb`; InputError naming the file otherwise.

    The file is untrusted: ``extras.prtkit`` is checked field by field (types,
    ranges, attribute names), accessors by :func:`prtkit.io.gltf.read_accessor`,
    and the decoded bake by :func:`prtkit.kinds.sh.model.validate`.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "junk.glb").write_bytes(b"not a glTF")
    ...     try:
    ...         load_glb(Path(d) / "junk.glb")
    ...     except InputError as exc:
    ...         print(type(exc).__name__, exc.path.endswith("junk.glb"))
    InputError True
    """
    p = Path(path)
    gltf = load_gltf(p)
    try:
        return _read_bake(gltf, p)
    except (TypeError, AttributeError, KeyError):
        # A JSON field of a kind the checks below do not name: still one line naming the file.
        raise InputError(p, "malformed bake glTF (a field has the wrong type)") from None


def _read_bake(gltf, p: Path) -> Bake:
    if not gltf.meshes:
        raise InputError(p, "glTF holds no mesh")
    mesh = gltf.meshes[0]
    info = (mesh.extras or {}).get("prtkit") if isinstance(mesh.extras, dict) else None
    if not info or not isinstance(info, dict):
        raise InputError(p, "not a prtkit bake (no extras.prtkit block on its mesh)")
    try:
        # pygltflib drops empty dicts on writing, so a compressed bake with no extra sets has no "sets".
        order, channels, mode = _small_int(info["order"]), _small_int(info["channels"]), info["mode"]
        sets_meta = info.get("sets") or {}
    except (KeyError, TypeError, ValueError, OverflowError):
        raise InputError(p, "extras.prtkit is incomplete (needs order, channels, mode, sets)") from None
    if not 1 <= order <= MAX_ORDER or channels not in (1, 3) or not isinstance(mode, str):
        raise InputError(
            p, f"extras.prtkit: order {order} (1..{MAX_ORDER}), channels {channels} (1 or 3), mode {mode!r}"
        )
    if not isinstance(sets_meta, dict) or not all(
        isinstance(k, str) and isinstance(v, list) and all(isinstance(a, str) for a in v) for k, v in sets_meta.items()
    ):
        raise InputError(p, "extras.prtkit.sets must map set names to lists of attribute names")
    meta = info.get("meta") or {}
    if not isinstance(meta, dict):
        raise InputError(p, f"extras.prtkit.meta must be an object, not {type(meta).__name__}")
    if not isinstance(mesh.primitives, list) or not mesh.primitives:
        raise InputError(p, "the bake's mesh has no primitives")
    prim = mesh.primitives[0]
    cache: dict = {}
    attrs = prim.attributes
    raw_attrs = {k: v for k, v in vars(attrs).items() if v is not None}
    if "POSITION" not in raw_attrs or prim.indices is None:
        raise InputError(p, "mesh primitive needs POSITION and indices")
    pos = read_accessor(gltf, p, attrs.POSITION, cache)
    nrm = read_accessor(gltf, p, attrs.NORMAL, cache) if attrs.NORMAL is not None else None
    faces = read_faces(gltf, p, prim.indices, cache)
    if pos.ndim != 2 or pos.shape[1] != 3 or (nrm is not None and nrm.shape != pos.shape):
        raise InputError(p, "POSITION and NORMAL must be VEC3 of one count")
    n2 = order * order
    meta = dict(meta)
    per = n2 * n2 if isinstance(meta.get("material"), dict) and meta["material"].get("type") == "glossy" else n2
    shape = (channels, n2, n2) if per != n2 else (channels, n2)
    sets = {}
    quantization = info.get("quantization") or {}
    if not isinstance(quantization, dict):
        raise InputError(p, "extras.prtkit.quantization must map set names to objects")
    compressed = None
    if isinstance(info.get("compression"), dict):
        compressed = glb_read_cpca(info["compression"], gltf, p, cache, raw_attrs, len(pos))
        sets[mode] = decompress_checked(compressed, p)
    for name, names in sets_meta.items():
        # The decoded set is (V, channels * per) float32: check its size before reading its columns.
        check_limit("array_bytes", len(pos) * channels * per * 8, f"transfer set {name!r}", p)
        cols = []
        for an in names:
            col = read_accessor(gltf, p, attribute(raw_attrs, an, p), cache)
            if col.ndim != 2 or len(col) != len(pos):
                raise InputError(p, f"attribute {an} must be a VEC attribute with one element per vertex")
            cols.append(col)
        flat = np.hstack(cols) if cols else np.zeros((len(pos), 0))
        if flat.shape[1] < channels * per:
            raise InputError(
                p, f"transfer set {name!r} has {flat.shape[1]} values per vertex, expected {channels * per}"
            )
        if name in quantization:
            flat = glb_read_quantized(quantization[name], name, flat, channels * per, p)
        sets[name] = flat[:, : channels * per].reshape((len(pos),) + shape).astype(np.float32)
    if mode not in sets:
        raise InputError(p, f"mode {mode!r} has no attributes")
    if nrm is None:
        check_mesh(p, pos, faces)  # indices in range and finite positions before normals are computed
        nrm = angle_weighted_normals(pos, faces)
    pos, nrm, sets = _apply_node(gltf, p, pos, nrm, sets, order, compressed is not None)
    bake = Bake(
        pos, nrm, faces, sets[mode], order, mode, sets, meta, str(info.get("convention", "unknown")), compressed
    )
    return validate(bake, p)


def _apply_node(gltf, p: Path, pos, nrm, sets: dict, order: int, compressed: bool):
    """Positions, normals and transfer sets in the file's world frame: the transform of the node holding mesh 0.

    Positions get the full affine map, normals the inverse-transpose of its linear part, renormalised.
    Transfer is a function of world light directions: a translation or a uniform scale leaves it alone;
    a rotation R turns every set by the SH rotation of R per band (vectors T' = R_sh T, matrices
    R_sh M R_sh^T); a non-uniform scale, a shear or a mirror cannot be applied to baked transfer, and a
    rotated compressed bake is refused (its cluster tables would have to be requantised): one line naming the node.
    """
    sim = mesh_similarity(gltf, p, 0)
    if sim is None:
        return pos, nrm, sets
    pos64, n = sim.apply(pos, nrm)
    pos = pos64.astype(np.float32)
    if sim.rotation is None:
        return pos, n.astype(np.float32), sets
    node = sim.node
    if compressed:
        raise InputError(
            p,
            f"node {node} ({gltf.nodes[node].name or 'unnamed'}) rotates a compressed bake: "
            "prtkit does not rotate CPCA tables; remove the rotation or compress the rotated dense bake",
        )
    from ...sh import rotation_matrix

    rsh = rotation_matrix(sim.rotation, order)
    out = {}
    for name, s in sets.items():
        if s.ndim == 4:  # glossy matrices (V, C, n2, n2), global frame on both sides
            out[name] = np.einsum("ij,vcjk,lk->vcil", rsh, s, rsh).astype(np.float32)
        else:
            out[name] = (s.astype(np.float64) @ rsh.T).astype(np.float32)
    return pos, n.astype(np.float32), out


def _small_int(value) -> int:
    """An integer field of extras.prtkit (``3`` or ``3.0``, not ``true`` or ``"3"``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ValueError(value)
    return int(value)
