"""The wavelet bake's .glb (docs/format-bake.md, "Wavelet bakes as .glb"): mesh + sparse transfer a browser reads.

One node, one mesh, one primitive with POSITION, NORMAL and indices, and
``meshes[0].extras.prtkit`` holding ``format`` ("prtkit-wavelet-bake"),
``version``, ``basis`` ("wavelet"), ``mode``, ``meta``, ``cube_size``,
``bits``, ``channels``, ``vertices``, ``nnz`` and ``wavelet``: the four
arrays of the transfer by coefficient (:class:`prtkit.wavelet.SparseTransfer`),
each ``{"byteOffset", "count", "componentType"}`` in the GLB's BIN chunk
(buffer 0), little-endian, 4-byte aligned:

* ``indptr`` (6 N^2 + 1) uint32 -- coefficient i's entries are indptr[i] .. indptr[i+1]-1;
* ``rows`` (nnz) uint32 -- row = vertex * C + channel, ascending within a coefficient;
* ``values`` (nnz) int8 (6-8 bits) | int16 (16) | float32 (32) -- the quantised q;
* ``step`` (V C) float32 -- the transfer is q * step[row].

The arrays lie in the buffer after every bufferView and are referenced by
no bufferView or accessor: the Khronos validator then reports no issue (an
unreferenced bufferView would be UNUSED_OBJECT), a browser reads them with
one typed-array view each, and a tool that rewrites the file and drops the
bytes leaves a file this reader refuses in one line ("wavelet data missing").
A node transform other than the identity is refused: wavelets do not rotate.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import buffer_bytes, load_gltf, read_accessor
from ...io.gltf_nodes import mesh_world_transform
from ...limits import check_limit
from ...wavelet import BITS, SparseTransfer, check_cube_size, value_dtype
from ..common.meta import BASIS_WAVELET
from .model import WAVELET_FORMAT, WAVELET_VERSION, WaveletBake, validate_wavelet

_TYPES: dict[str, np.dtype] = {
    "uint32": np.dtype("<u4"),
    "int8": np.dtype("i1"),
    "int16": np.dtype("<i2"),
    "float32": np.dtype("<f4"),
}
_NAMES = {v: k for k, v in _TYPES.items()}


def save_wavelet_glb(path, bake: WaveletBake) -> None:
    """Write a wavelet bake as .glb (layout in the module docstring), atomically and deterministically."""
    import pygltflib as g

    validate_wavelet(bake, path)
    t = bake.transfer
    if t.nnz >= 2**32:
        raise InputError(path, f"{t.nnz:,} stored coefficients do not fit a .glb's uint32 indices (use .npz)")
    builder = GlbBuilder()
    add = builder.add
    attrs = {
        "POSITION": add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    indices = add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    blocks = {}
    for name, arr in (
        ("indptr", t.indptr.astype("<u4")),
        ("rows", t.rows.astype("<u4")),
        ("values", t.values.astype(value_dtype(t.bits).newbyteorder("<"))),
        ("step", t.step.astype("<f4")),
    ):
        while len(builder.blob) % 4:
            builder.blob.append(0)
        blocks[name] = {"byteOffset": len(builder.blob), "count": int(arr.size), "componentType": _NAMES[arr.dtype]}
        builder.blob.extend(arr.tobytes())
    while len(builder.blob) % 4:
        builder.blob.append(0)
    meta = {**bake.meta, "basis": BASIS_WAVELET, "cube_size": t.size, "bits": t.bits}
    extras = {
        "prtkit": {
            "format": WAVELET_FORMAT,
            "version": WAVELET_VERSION,
            "basis": BASIS_WAVELET,
            "mode": bake.mode,
            "meta": meta,
            "cube_size": t.size,
            "bits": t.bits,
            "channels": t.channels,
            "vertices": t.n_vertices,
            "nnz": t.nnz,
            "layout": "sparse by coefficient in the BIN chunk after all bufferViews: indptr (6N^2+1) uint32, "
            "rows (nnz) uint32 (vertex*C+channel), values (nnz) q, step (V*C) float32; transfer = q*step[row]",
            "wavelet": blocks,
        }
    }
    data = _glb_bytes(builder, attrs, indices, extras)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _glb_bytes(builder: GlbBuilder, attrs: dict, indices: int, extras: dict) -> bytes:
    """The GLB container written by hand: pygltflib's writer rebuilds the buffer from the bufferViews
    and would drop the wavelet arrays, which no bufferView covers."""
    import pygltflib as g

    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, name="prtkit")],
        meshes=[
            g.Mesh(
                name="prtkit",
                primitives=[g.Primitive(attributes=g.Attributes(), indices=indices, mode=4)],
                extras=extras,
            )
        ],
    )
    for key, accessor in attrs.items():
        setattr(gltf.meshes[0].primitives[0].attributes, key, accessor)
    gltf.accessors, gltf.bufferViews = builder.accessors, builder.views
    gltf.buffers = [g.Buffer(byteLength=len(builder.blob))]
    js = gltf.gltf_to_json(separators=(",", ":"), indent=None).encode("utf-8")
    js += b" " * (-len(js) % 4)
    blob = bytes(builder.blob) + b"\0" * (-len(builder.blob) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    head = struct.pack("<4sII", b"glTF", 2, total)
    return b"".join([head, struct.pack("<I4s", len(js), b"JSON"), js, struct.pack("<I4s", len(blob), b"BIN\0"), blob])


def wavelet_glb_info(gltf) -> dict | None:
    """``meshes[0].extras.prtkit`` of a parsed glTF when it declares a wavelet bake, else None."""
    mesh = (gltf.meshes or [None])[0]
    extras = getattr(mesh, "extras", None)
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    if isinstance(info, dict) and (info.get("basis") == BASIS_WAVELET or info.get("format") == WAVELET_FORMAT):
        return info
    return None


def is_wavelet_glb(path) -> bool:
    """True when the .glb declares a wavelet bake (its JSON only is read)."""
    return wavelet_glb_info(load_gltf(Path(path))) is not None


def load_wavelet_glb(path) -> WaveletBake:
    """Read a wavelet .glb of :func:`save_wavelet_glb`; one-line InputError naming the file otherwise."""
    p = Path(path)
    gltf = load_gltf(p)
    info = wavelet_glb_info(gltf)
    if info is None:
        raise InputError(p, "not a prtkit wavelet bake (meshes[0].extras.prtkit.basis is not wavelet)")
    try:
        return _read(gltf, p, info)
    except (TypeError, AttributeError, KeyError, ValueError, OverflowError):
        raise InputError(p, "malformed wavelet bake glTF (a field is missing or has the wrong type)") from None


def _int(x) -> int:
    if isinstance(x, bool) or not isinstance(x, int):
        raise TypeError(x)
    return x


def _read(gltf, p: Path, info: dict) -> WaveletBake:
    n = _int(info["cube_size"])
    bits, channels, v, nnz = _int(info["bits"]), _int(info["channels"]), _int(info["vertices"]), _int(info["nnz"])
    mode, meta, blocks = info["mode"], info.get("meta") or {}, info["wavelet"]
    try:
        n = check_cube_size(n)
    except ValueError as exc:
        raise InputError(p, f"extras.prtkit.{exc}") from None
    if bits not in BITS or channels not in (1, 3) or not isinstance(mode, str) or not isinstance(meta, dict):
        raise InputError(p, f"extras.prtkit: bits {bits} (one of {BITS}), channels {channels} (1 or 3), mode {mode!r}")
    check_limit("mesh_elements", v, "vertices", p)
    m = 6 * n * n
    if not 0 <= nnz <= v * channels * m:
        raise InputError(p, f"extras.prtkit.nnz {nnz:,} is not in 0..V C 6 N^2 = {v * channels * m:,}")
    matrix, _ = mesh_world_transform(gltf, p, 0)
    if not np.allclose(matrix, np.eye(4)):
        raise InputError(p, "the bake's node has a transform: wavelet transfer does not rotate (bake it in place)")
    prim = gltf.meshes[0].primitives[0]
    cache: dict = {}
    if prim.attributes.POSITION is None or prim.attributes.NORMAL is None or prim.indices is None:
        raise InputError(p, "the wavelet bake's mesh needs POSITION, NORMAL and indices")
    pos = read_accessor(gltf, p, prim.attributes.POSITION, cache)
    nrm = read_accessor(gltf, p, prim.attributes.NORMAL, cache)
    idx = read_accessor(gltf, p, prim.indices, cache)
    if pos.shape != (v, 3) or nrm.shape != (v, 3):
        raise InputError(p, f"POSITION and NORMAL must be {v} VEC3 (extras.prtkit.vertices)")
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer) or idx.size % 3:
        raise InputError(p, "indices must be integer SCALARs, 3 per triangle")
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
        off, got, ctype = _int(b["byteOffset"]), _int(b["count"]), b["componentType"]
        if got != count or ctype not in types:
            raise InputError(p, f"wavelet {name}: {got} of {ctype}, expected {count} of {types[0]}")
        size = count * _TYPES[ctype].itemsize
        if off < 0 or off % 4 or off + size > len(data):
            raise InputError(
                p,
                f"wavelet data missing: {name} ({off}+{size} bytes) lies outside the buffer of {len(data)} bytes"
                " (a glTF tool that rewrote the file drops it; re-bake or use the .npz)",
            )
        arrays[name] = np.frombuffer(data, _TYPES[ctype], count, off)
    indptr = arrays["indptr"].astype(np.int64)
    if indptr[0] != 0 or np.any(np.diff(indptr) < 0) or indptr[-1] != nnz:
        raise InputError(p, f"wavelet indptr must rise from 0 to nnz = {nnz}")
    rows = arrays["rows"]
    if rows.size and int(rows.max()) >= v * channels:
        raise InputError(p, f"wavelet rows: a row index lies outside 0..{v * channels - 1}")
    t = SparseTransfer(
        n,
        v,
        channels,
        bits,
        indptr,
        rows.astype(np.int32),
        arrays["values"].astype(value_dtype(bits)),
        arrays["step"].astype(np.float32),
    )
    meta = {**meta, "basis": BASIS_WAVELET, "cube_size": n, "bits": bits}
    faces = idx.astype(np.int64).reshape(-1, 3)
    bake = WaveletBake(pos.astype(np.float64), nrm.astype(np.float64), faces, t, mode, meta)
    return validate_wavelet(bake, p)


__all__ = ["save_wavelet_glb", "load_wavelet_glb", "is_wavelet_glb", "wavelet_glb_info"]
