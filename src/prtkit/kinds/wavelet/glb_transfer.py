"""The vendor extension ``PRTKIT_wavelet_transfer`` of a wavelet bake's .glb (docs/format-bake.md).

On the bake's primitive (``meshes[0].primitives[0].extensions``)::

    "PRTKIT_wavelet_transfer": {
      "cubeSize": N, "bits": b, "channels": C, "vertices": V, "nnz": nnz,
      "vertexAttribute": "_prtkit_vertex",
      "indptr": <accessor>, "rows": <accessor>, "values": <accessor>, "step": <accessor>
    }

The four arrays of :class:`prtkit.wavelet.SparseTransfer` are accessors (no
bufferView target), each of 4-byte elements so that EXT_meshopt_compression
(which pads every element to 4 bytes) keeps them as they are:

* ``indptr`` SCALAR UNSIGNED_INT (6 N^2 + 1);
* ``rows`` SCALAR UNSIGNED_INT (nnz): row = vertex * C + channel, ascending within a coefficient;
* ``values``: the quantised q, 4 per VEC4 BYTE (6-8 bits), 2 per VEC2 SHORT (16) or SCALAR FLOAT (32),
  the last element padded with zeros;
* ``step`` SCALAR FLOAT (V C): the transfer is q * step[row].

``rows`` and ``values`` are absent when nnz is 0 (glTF has no empty accessor).
``vertices`` counts the vertices as prtkit wrote them; the vertex attribute
``_prtkit_vertex`` (VEC2 UNSIGNED_SHORT: the low and high 16 bits) holds each
vertex's number among them, so that the rows follow the vertices through a
tool that reorders (meshopt, Draco, reorder), splits or drops them, and weld
merges none (no two vertices are alike).  Integer attributes survive Draco
(lossless for integers) and quantize (it skips values outside [-1, 1]).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.glb_builder import GlbBuilder
from ...io.gltf import read_accessor
from ...limits import check_limit
from ...wavelet import SparseTransfer, value_dtype

EXTENSION = "PRTKIT_wavelet_transfer"
VERTEX_ATTRIBUTE = "_prtkit_vertex"
#: How to run glTF-Transform so that it keeps the extension (docs/engine-exports.md).
CONFIG_HINT = (
    "glTF-Transform keeps it with --config viewer/gltf-transform/gltf-transform.config.mjs, docs/engine-exports.md"
)
_BYTE, _SHORT, _UINT, _FLOAT = 5120, 5122, 5125, 5126
#: bits -> (accessor type, componentType, values per element) of the ``values`` accessor.
_VALUES = {6: ("VEC4", _BYTE, 4), 7: ("VEC4", _BYTE, 4), 8: ("VEC4", _BYTE, 4), 16: ("VEC2", _SHORT, 2),
           32: ("SCALAR", _FLOAT, 1)}  # fmt: skip


def add_transfer(builder: GlbBuilder, t: SparseTransfer) -> tuple[int, dict]:
    """Add the vertex-number attribute and the transfer's accessors to ``builder``: (the attribute's accessor,
    the extension's JSON).

    Examples
    --------
    >>> from prtkit.wavelet import sparse_from_dense
    >>> vertex, ext = add_transfer(GlbBuilder(), sparse_from_dense(np.ones((3, 1, 24)), 8))
    >>> ext["cubeSize"], ext["vertices"], ext["nnz"], ext["vertexAttribute"]
    (2, 3, 72, '_prtkit_vertex')
    """
    import pygltflib as g

    ids = np.arange(t.n_vertices, dtype=np.uint32)
    vertex = builder.add(np.stack([ids & 0xFFFF, ids >> 16], 1).astype("<u2"), "VEC2", g.UNSIGNED_SHORT, g.ARRAY_BUFFER)
    ext: dict = {
        "cubeSize": int(t.size),
        "bits": int(t.bits),
        "channels": int(t.channels),
        "vertices": int(t.n_vertices),
        "nnz": int(t.nnz),
        "vertexAttribute": VERTEX_ATTRIBUTE,
        "indptr": builder.add(t.indptr.astype("<u4").reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, None),
    }
    if t.nnz:
        kind, ctype, per = _VALUES[t.bits]
        q = np.zeros(-(-t.nnz // per) * per, value_dtype(t.bits).newbyteorder("<"))
        q[: t.nnz] = t.values
        ext["rows"] = builder.add(t.rows.astype("<u4").reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, None)
        ext["values"] = builder.add(q.reshape(-1, per), kind, ctype, None)
    ext["step"] = builder.add(t.step.astype("<f4").reshape(-1, 1), "SCALAR", g.FLOAT, None)
    return vertex, ext


def json_int(x) -> int:
    """``x`` when it is a JSON integer (not a bool), else TypeError (which the readers report as malformed).

    >>> json_int(3)
    3
    """
    if isinstance(x, bool) or not isinstance(x, int):
        raise TypeError(x)
    return x


def read_transfer(gltf, p: Path, ext: dict, n: int, bits: int, channels: int, cache: dict) -> SparseTransfer:
    """The transfer of extension ``ext`` over the vertices prtkit wrote (``ext["vertices"]``), checked.

    Examples
    --------
    The extension of a written .glb reads back as the transfer written:

    >>> import tempfile
    >>> from prtkit.io.gltf import load_gltf
    >>> from prtkit.kinds.wavelet.glb import save_wavelet_glb
    >>> from prtkit.kinds.wavelet.model import WaveletBake
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.arange(72.0).reshape(3, 1, 24), 8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_glb(Path(d) / "w.glb", WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "x"))
    ...     gltf = load_gltf(Path(d) / "w.glb")
    ...     ext = gltf.meshes[0].primitives[0].extensions[EXTENSION]
    ...     back = read_transfer(gltf, Path(d) / "w.glb", ext, 2, 8, 1, {})
    >>> bool(np.array_equal(back.to_dense(), t.to_dense()))
    True
    """
    v, nnz = json_int(ext["vertices"]), json_int(ext["nnz"])
    check_limit("mesh_elements", v, "vertices", p)
    m = 6 * n * n
    if not 0 <= nnz <= v * channels * m:
        raise InputError(p, f"{EXTENSION}.nnz {nnz:,} is not in 0..V C 6 N^2 = {v * channels * m:,}")
    kind, ctype, per = _VALUES[bits]
    want = {"indptr": (m + 1, "SCALAR", _UINT), "step": (v * channels, "SCALAR", _FLOAT)}
    if nnz:
        want |= {"rows": (nnz, "SCALAR", _UINT), "values": (-(-nnz // per), kind, ctype)}
    arrays = {}
    for name, (count, typ, comp) in want.items():
        index = json_int(ext[name])
        acc = gltf.accessors[index] if 0 <= index < len(gltf.accessors or []) else None
        if acc is None or acc.count != count or acc.type != typ or acc.componentType != comp or acc.normalized:
            got = "none" if acc is None else f"{acc.count} {acc.type} of componentType {acc.componentType}"
            raise InputError(
                p, f"{EXTENSION}.{name}: accessor {index} holds {got}, expected {count} {typ} of componentType {comp}"
            )
        arrays[name] = read_accessor(gltf, p, index, cache).reshape(-1)
    indptr = arrays["indptr"].astype(np.int64)
    if indptr[0] != 0 or np.any(np.diff(indptr) < 0) or indptr[-1] != nnz:
        raise InputError(p, f"{EXTENSION}.indptr must rise from 0 to nnz = {nnz}")
    rows = arrays.get("rows", np.zeros(0, np.uint32))
    if rows.size and int(rows.max()) >= v * channels:
        raise InputError(p, f"{EXTENSION}.rows: a row index lies outside 0..{v * channels - 1}")
    values = arrays.get("values", np.zeros(0))[:nnz]
    dt = value_dtype(bits)
    if dt.kind == "i" and np.any(values != np.rint(values)):
        raise InputError(p, f"{EXTENSION}.values must be integers for {bits} bits")
    values = values.astype(dt)
    return SparseTransfer(n, v, channels, bits, indptr, rows.astype(np.int32), values, arrays["step"].astype("f4"))


def vertex_numbers(gltf, p: Path, raw_attrs: dict, name: str, n_file: int, v: int, cache: dict) -> np.ndarray:
    """Each vertex's number among the ``v`` prtkit wrote, from attribute ``name`` (lo, hi 16 bits); one-line
    InputError naming the tool's change when it is missing or no longer holds such numbers.

    Examples
    --------
    >>> vertex_numbers(None, Path("w.glb"), {"POSITION": 0}, VERTEX_ATTRIBUTE, 3, 3, {})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: w.glb: wavelet data cannot be matched to the vertices: attribute ..._vertex is missing ...
    """
    folded = {k.lower(): a for k, a in raw_attrs.items()}
    index = raw_attrs.get(name, folded.get(name.lower()))
    if index is None:
        raise InputError(
            p,
            f"wavelet data cannot be matched to the vertices: attribute {name} is missing (a tool dropped it); "
            "re-bake or use the .npz",
        )
    a = read_accessor(gltf, p, index, cache)
    a = a.reshape(len(a), -1)
    ok = a.shape == (n_file, 2) and np.all(a == np.rint(a)) and a.min(initial=0) >= 0 and a.max(initial=0) < 65536
    ids = (a[:, 0] + 65536.0 * a[:, 1]) if ok else None
    if ids is None or ids.max(initial=0) >= v:
        used = set(gltf.extensionsUsed or [])
        lossy = [e for e in ("KHR_mesh_quantization", "KHR_draco_mesh_compression") if e in used]
        why = f" (a tool quantised it: {lossy[0]})" if lossy else ""
        raise InputError(
            p, f"attribute {name} must hold one vertex number in 0..{v - 1} per vertex (two UNSIGNED_SHORTs){why}"
        )
    return ids.astype(np.int64)


def follow_vertices(t: SparseTransfer, ids: np.ndarray, p: Path) -> SparseTransfer:
    """The transfer over the file's vertices: vertex j gets the rows of vertex ``ids[j]`` as prtkit wrote it
    (a vertex a tool duplicated gets them twice, one it dropped none).

    Examples
    --------
    Vertices reordered and one duplicated (file vertex j is written vertex ``ids[j]``) take their rows along:

    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.random.default_rng(0).random((3, 1, 24))
    >>> t = sparse_from_dense(T, 16)
    >>> ids = np.array([2, 0, 0, 1])
    >>> bool(np.array_equal(follow_vertices(t, ids, Path("w.glb")).to_dense(), t.to_dense()[ids]))
    True
    """
    c = t.channels
    if ids.size == t.n_vertices and np.array_equal(ids, np.arange(t.n_vertices)):
        return t
    order = np.argsort(ids, kind="stable")
    counts = np.bincount(ids, minlength=t.n_vertices)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rows = t.rows.astype(np.int64)
    vert, chan = rows // c, rows % c
    rep = counts[vert]
    total = int(rep.sum())
    check_limit("array_bytes", total * 16, "wavelet rows", p)
    first = np.repeat(np.cumsum(rep) - rep, rep)
    new_vertex = order[np.repeat(starts[vert], rep) + np.arange(total) - first]
    new_rows = new_vertex * c + np.repeat(chan, rep)
    coef = np.repeat(np.repeat(np.arange(t.n_coefficients), np.diff(t.indptr)), rep)
    sort = np.lexsort((new_rows, coef))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(coef, minlength=t.n_coefficients))]).astype(np.int64)
    step = t.step.reshape(-1, c)[ids].reshape(-1)
    values = np.repeat(t.values, rep)[sort]
    return SparseTransfer(t.size, ids.size, c, t.bits, indptr, new_rows[sort].astype(np.int32), values, step)


__all__ = ["EXTENSION", "VERTEX_ATTRIBUTE", "CONFIG_HINT", "add_transfer", "json_int", "read_transfer",
           "vertex_numbers", "follow_vertices"]  # fmt: skip
