"""The wavelet bake's .glb (docs/format-bake.md, "Wavelet bakes as .glb"): mesh + sparse transfer a browser reads.

One node, one mesh, one primitive with POSITION, NORMAL, ``_prtkit_vertex``
and indices; ``meshes[0].extras.prtkit`` holds ``format``
("prtkit-wavelet-bake"), ``version``, ``basis`` ("wavelet"), ``mode``,
``meta`` and ``transfer`` (the extension's name); the transfer by coefficient
(:class:`prtkit.wavelet.SparseTransfer`) is the primitive's vendor extension
``PRTKIT_wavelet_transfer`` (listed in ``extensionsUsed``, not required: the
file is a plain mesh to any other reader), whose arrays are accessors it
references (:mod:`prtkit.kinds.wavelet.glb_transfer`).  glTF tools keep it
when they know it: glTF-Transform with prtkit's extension
(viewer/gltf-transform/, docs/engine-exports.md); a tool that drops it leaves
a file this reader refuses in one line ("wavelet data missing").  The rows
follow the vertices through tools that reorder, split or compress them
(``_prtkit_vertex``); quantize's node translation and uniform scale are
applied, a rotation is refused: wavelets do not rotate.

Files of prtkit before the extension (the old layout) still load: the four
arrays in the BIN chunk after every bufferView, referenced by no bufferView
or accessor, each ``{"byteOffset", "count", "componentType"}`` in
``extras.prtkit.wavelet``, with ``cube_size``, ``bits``, ``channels``,
``vertices`` and ``nnz`` beside it in ``extras.prtkit``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import buffer_bytes, load_gltf, read_accessor
from ...io.gltf_indices import read_faces
from ...io.gltf_nodes import mesh_similarity
from ...limits import check_limit
from ...wavelet import BITS, SparseTransfer, check_cube_size, value_dtype
from ..common.meta import BASIS_WAVELET
from .glb_transfer import (
    CONFIG_HINT,
    EXTENSION,
    VERTEX_ATTRIBUTE,
    add_transfer,
    follow_vertices,
    json_int,
    read_transfer,
    vertex_numbers,
)
from .model import WAVELET_FORMAT, WAVELET_VERSION, WaveletBake, validate_wavelet

_TYPES: dict[str, np.dtype] = {
    "uint32": np.dtype("<u4"),
    "int8": np.dtype("i1"),
    "int16": np.dtype("<i2"),
    "float32": np.dtype("<f4"),
}
_NAMES = {v: k for k, v in _TYPES.items()}


def save_wavelet_glb(path, bake: WaveletBake) -> None:
    """Write a wavelet bake as .glb (layout in the module docstring), atomically and deterministically.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_glb(Path(d) / "w.glb", b)
    ...     is_wavelet_glb(Path(d) / "w.glb")
    True
    """

    validate_wavelet(bake, path)
    t = bake.transfer
    builder, attrs, indices = start_bake_glb(path, bake, t)
    attrs[VERTEX_ATTRIBUTE], ext = add_transfer(builder, t)
    meta = {**bake.meta, "basis": BASIS_WAVELET, "cube_size": t.size, "bits": t.bits}
    extras = {
        "prtkit": {
            "format": WAVELET_FORMAT,
            "version": WAVELET_VERSION,
            "basis": BASIS_WAVELET,
            "mode": bake.mode,
            "meta": meta,
            "transfer": EXTENSION,
        }
    }
    write_bake_glb(path, builder, attrs, indices, {EXTENSION: ext}, extras["prtkit"])


def start_bake_glb(path, bake, t: SparseTransfer) -> tuple[GlbBuilder, dict, int]:
    """A builder holding ``bake``'s POSITION and NORMAL (float32 VEC3) and indices (uint32), first in the buffer.

    Returns ``(builder, attrs, indices)`` (attribute name to accessor, the index accessor) for
    :func:`write_bake_glb`; a transfer ``t`` whose counts overflow a .glb's uint32 indices is refused (InputError
    naming ``path``).  The wavelet kinds' writers share it.
    """
    import pygltflib as g

    if t.nnz >= 2**32 or t.n_vertices >= 2**32:
        raise InputError(path, f"{t.nnz:,} stored coefficients do not fit a .glb's uint32 indices (use .npz)")
    builder = GlbBuilder()
    add = builder.add
    attrs = {
        "POSITION": add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    indices = add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    return builder, attrs, indices


def write_bake_glb(path, builder: GlbBuilder, attrs: dict, indices: int, extensions: dict, info: dict) -> None:
    """Finish a one-node, one-mesh, one-primitive bake .glb and write it to ``path`` atomically.

    ``attrs`` maps attribute names (custom ones included) to accessor indices of ``builder``, ``indices`` is the
    index accessor, ``extensions`` the primitive's vendor extensions (listed in ``extensionsUsed`` in this order,
    not required) and ``info`` goes to ``meshes[0].extras.prtkit``.  The wavelet kinds' writers share it.
    """
    import pygltflib as g

    prim = g.Primitive(attributes=g.Attributes(), indices=indices, mode=4, extensions=extensions)
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, name="prtkit")],
        meshes=[g.Mesh(name="prtkit", primitives=[prim], extras={"prtkit": info})],
        extensionsUsed=list(extensions),
    )
    for key, accessor in attrs.items():  # custom attributes are not dataclass fields of pygltflib
        setattr(gltf.meshes[0].primitives[0].attributes, key, accessor)
    data = builder.finish(gltf)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def wavelet_glb_info(gltf) -> dict | None:
    """``meshes[0].extras.prtkit`` of a parsed glTF when it declares a wavelet bake, else None.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_glb(Path(d) / "w.glb", b)
    ...     info = wavelet_glb_info(load_gltf(Path(d) / "w.glb"))
    >>> info["basis"], info["mode"]
    ('wavelet', 'unshadowed')
    """
    mesh = (gltf.meshes or [None])[0]
    extras = getattr(mesh, "extras", None)
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    if isinstance(info, dict) and (info.get("basis") == BASIS_WAVELET or info.get("format") == WAVELET_FORMAT):
        return info
    return None


def is_wavelet_glb(path) -> bool:
    """True when the .glb declares a wavelet bake (its JSON only is read).

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.kinds.registry import save_bake
    >>> from prtkit.kinds.sh.model import Bake
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(Path(d) / "sh.glb", b)
    ...     is_wavelet_glb(Path(d) / "sh.glb")
    False
    """
    return wavelet_glb_info(load_gltf(Path(path))) is not None


def load_wavelet_glb(path) -> WaveletBake:
    """Read a wavelet .glb of :func:`save_wavelet_glb`; one-line InputError naming the file otherwise.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_glb(Path(d) / "w.glb", b)
    ...     back = load_wavelet_glb(Path(d) / "w.glb")
    >>> np.array_equal(back.transfer.indptr, b.transfer.indptr), back.bits, back.faces.tolist()
    (True, 8, [[0, 2, 1], [0, 3, 2]])
    """
    return load_bake_glb(path, wavelet_glb_info, _read, "wavelet", BASIS_WAVELET)


def load_bake_glb(path, info_of, read, what: str, basis: str):
    """Parse ``path``, take its ``extras.prtkit`` by ``info_of(gltf)`` and return ``read(gltf, p, info)``.

    A file ``info_of`` does not claim is refused as not a prtkit ``what`` bake (naming ``basis``); a missing or
    mistyped field (TypeError, KeyError, ... out of ``read``) as a malformed one: one-line InputErrors naming the
    file.  The wavelet kinds' readers share it.
    """
    p = Path(path)
    gltf = load_gltf(p)
    info = info_of(gltf)
    if info is None:
        raise InputError(p, f"not a prtkit {what} bake (meshes[0].extras.prtkit.basis is not {basis})")
    try:
        return read(gltf, p, info)
    except (TypeError, AttributeError, KeyError, IndexError, ValueError, OverflowError):
        raise InputError(p, f"malformed {what} bake glTF (a field is missing or has the wrong type)") from None


def read_bake_mesh(gltf, p: Path, prim, what: str, cache: dict) -> tuple:
    """``(positions, normals, indices, similarity)`` of a bake primitive, as stored, each checked.

    ``similarity`` is the node's translation and uniform scale (:func:`prtkit.io.gltf_nodes.mesh_similarity`, or
    None): quantize (KHR_mesh_quantization) moves the mesh into [-1, 1] and puts it back with them, which leave
    directions, and so the transfer, alone; a rotation would turn them and is refused.  ``what`` names the bake in
    the error when an attribute is missing.
    """
    sim = mesh_similarity(gltf, p, 0)
    if sim is not None and sim.rotation is not None:
        raise InputError(p, "the bake's node has a rotation: wavelet transfer does not rotate (bake it in place)")
    if prim.attributes.POSITION is None or prim.attributes.NORMAL is None or prim.indices is None:
        raise InputError(p, f"the {what} bake's mesh needs POSITION, NORMAL and indices")
    pos = read_accessor(gltf, p, prim.attributes.POSITION, cache)
    nrm = read_accessor(gltf, p, prim.attributes.NORMAL, cache)
    idx = read_faces(gltf, p, prim.indices, cache).ravel()
    if pos.ndim != 2 or pos.shape[1] != 3 or nrm.shape != pos.shape:
        raise InputError(p, "POSITION and NORMAL must be VEC3, one NORMAL per POSITION")
    return pos, nrm, idx, sim


def vertex_attribute(prim, ext: dict) -> tuple[dict, str]:
    """The primitive's attributes that are set (name to accessor) and the name of the vertex-number attribute."""
    name = ext.get("vertexAttribute", VERTEX_ATTRIBUTE)
    if not isinstance(name, str):
        raise TypeError(name)
    return {k: a for k, a in vars(prim.attributes).items() if a is not None}, name


def _read(gltf, p: Path, info: dict) -> WaveletBake:
    prim = gltf.meshes[0].primitives[0]
    ext = prim.extensions.get(EXTENSION) if isinstance(prim.extensions, dict) else None
    if ext is None and "wavelet" not in info:
        raise InputError(
            p,
            f"wavelet data missing: the primitive has no {EXTENSION} extension: a glTF tool without prtkit's "
            f"extension dropped it ({CONFIG_HINT}); re-bake or use the .npz",
        )
    where = EXTENSION if ext is not None else "extras.prtkit"
    src = ext if ext is not None else info
    n, bits, channels = (
        src["cubeSize" if ext is not None else "cube_size"],
        json_int(src["bits"]),
        json_int(src["channels"]),
    )
    mode, meta = info["mode"], info.get("meta") or {}
    try:
        n = check_cube_size(json_int(n))
    except ValueError as exc:
        raise InputError(p, f"{where}.{exc}") from None
    if bits not in BITS or channels not in (1, 3) or not isinstance(mode, str) or not isinstance(meta, dict):
        raise InputError(p, f"{where}: bits {bits} (one of {BITS}), channels {channels} (1 or 3), mode {mode!r}")
    cache: dict = {}
    pos, nrm, idx, sim = read_bake_mesh(gltf, p, prim, "wavelet", cache)
    if ext is not None:
        t = read_transfer(gltf, p, ext, n, bits, channels, cache)
        raw_attrs, name = vertex_attribute(prim, ext)
        t = follow_vertices(t, vertex_numbers(gltf, p, raw_attrs, name, len(pos), t.n_vertices, cache), p)
    else:
        t = _read_old(gltf, p, info, n, bits, channels, cache)
        if len(pos) != t.n_vertices:
            raise InputError(p, f"POSITION and NORMAL must be {t.n_vertices} VEC3 (extras.prtkit.vertices)")
    pos, nrm = (pos, nrm) if sim is None else sim.apply(pos, nrm)
    meta = {**meta, "basis": BASIS_WAVELET, "cube_size": n, "bits": bits}
    faces = idx.astype(np.int64).reshape(-1, 3)
    bake = WaveletBake(pos.astype(np.float64), nrm.astype(np.float64), faces, t, mode, meta)
    return validate_wavelet(bake, p)


def _read_old(gltf, p: Path, info: dict, n: int, bits: int, channels: int, cache: dict) -> SparseTransfer:
    """The transfer of the layout before the extension: arrays in the BIN chunk named by extras.prtkit.wavelet."""
    v, nnz, blocks = json_int(info["vertices"]), json_int(info["nnz"]), info["wavelet"]
    check_limit("mesh_elements", v, "vertices", p)
    m = 6 * n * n
    if not 0 <= nnz <= v * channels * m:
        raise InputError(p, f"extras.prtkit.nnz {nnz:,} is not in 0..V C 6 N^2 = {v * channels * m:,}")
    data = buffer_bytes(gltf, p, 0, cache)
    want: dict[str, tuple[int, tuple[str, ...]]] = {
        "indptr": (m + 1, ("uint32",)),
        "rows": (nnz, ("uint32",)),
        "values": (nnz, (_NAMES[value_dtype(bits).newbyteorder("<")],)),
        "step": (v * channels, ("float32",)),
    }
    arrays = {}
    for name, (count, types) in want.items():
        b = blocks[name]
        off, got, ctype = json_int(b["byteOffset"]), json_int(b["count"]), b["componentType"]
        if got != count or ctype not in types:
            raise InputError(p, f"wavelet {name}: {got} of {ctype}, expected {count} of {types[0]}")
        size = count * _TYPES[ctype].itemsize
        if off < 0 or off % 4 or off + size > len(data):
            raise InputError(
                p,
                f"wavelet data missing: {name} ({off}+{size} bytes) lies outside the buffer of {len(data)} bytes"
                " (a glTF tool that rewrote this file of an earlier prtkit dropped it; re-bake or use the .npz)",
            )
        arrays[name] = np.frombuffer(data[off : off + size], _TYPES[ctype], count)
    indptr = arrays["indptr"].astype(np.int64)
    if indptr[0] != 0 or np.any(np.diff(indptr) < 0) or indptr[-1] != nnz:
        raise InputError(p, f"wavelet indptr must rise from 0 to nnz = {nnz}")
    rows = arrays["rows"]
    if rows.size and int(rows.max()) >= v * channels:
        raise InputError(p, f"wavelet rows: a row index lies outside 0..{v * channels - 1}")
    values, step = arrays["values"].astype(value_dtype(bits)), arrays["step"].astype(np.float32)
    return SparseTransfer(n, v, channels, bits, indptr, rows.astype(np.int32), values, step)


__all__ = [
    "save_wavelet_glb",
    "load_wavelet_glb",
    "is_wavelet_glb",
    "wavelet_glb_info",
    "start_bake_glb",
    "write_bake_glb",
    "load_bake_glb",
    "json_int",
    "read_bake_mesh",
    "vertex_attribute",
]
