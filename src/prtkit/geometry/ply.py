"""Fast readers for the common PLY and OBJ layouts (numpy only; trimesh reads everything else).

``prtkit bake`` of a small mesh spends more time importing trimesh (about
half a second) than tracing.  These readers take the layouts scanners and
exporters write most -- PLY (binary either endianness, or ASCII) with a
``vertex`` element (x, y, z; optionally nx, ny, nz and uchar red, green, blue,
alpha; other scalar properties ignored) and a triangle ``face`` element, and
OBJ with only ``v x y z``, ``f a b c`` (positive indices), ``s`` and comment lines -- and return ``None`` for
anything else (texture coordinates, polygons, extra elements, a malformed or
truncated file), so that the trimesh loader reads it exactly as before, with
its own error messages.  The arrays are those trimesh gives with
``process=False, maintain_order=True``: positions and faces in file order.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..limits import limit

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_COLOURS = ("red", "green", "blue", "alpha")


class _Ply:
    """What a PLY header says, when it is a layout the fast reader takes."""

    def __init__(self, fmt: str, n_vertex: int, props: list[tuple[str, str]], n_face: int, face: tuple[str, str]):
        self.fmt, self.n_vertex, self.props, self.n_face, self.face = fmt, n_vertex, props, n_face, face


def _header(data: bytes) -> tuple[_Ply, int] | None:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    stop = data.find(b"\n", end)
    if stop < 0:
        return None
    lines = data[:end].decode("ascii", "replace").splitlines()[1:]
    fmt: str | None = None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for line in lines:
        w = line.split()
        if not w or w[0] in ("comment", "obj_info"):
            continue
        if w[0] == "format" and len(w) == 3:
            fmt = w[1]
        elif w[0] == "element" and len(w) == 3 and w[2].isdigit():
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and elements:
            elements[-1][2].append(w[1:])
        else:
            return None
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian") or [e[0] for e in elements] != [
        "vertex",
        "face",
    ]:
        return None
    (_, nv, vprops), (_, nf, fprops) = elements
    props = []
    for p in vprops:
        if len(p) != 2 or p[0] not in _PLY_TYPES:
            return None
        props.append((p[1], _PLY_TYPES[p[0]]))
    names = [n for n, _ in props]
    if names[:3] != ["x", "y", "z"] or len(set(names)) != len(names):
        return None
    if any(n in names for n in ("s", "t", "u", "v", "texture_u", "texture_v", "texture_s", "texture_t")):
        return None  # texture coordinates: trimesh's conventions apply
    if any(n in names for n in _COLOURS) and any(dict(props).get(c, "u1") != "u1" for c in _COLOURS):
        return None
    if len(fprops) != 1 or len(fprops[0]) != 4 or fprops[0][0] != "list":
        return None
    count_t, index_t, fname = fprops[0][1:]
    if fname not in ("vertex_indices", "vertex_index") or count_t not in _PLY_TYPES or index_t not in _PLY_TYPES:
        return None
    if nv + nf > limit("mesh_elements"):
        return None  # the trimesh path refuses it as before
    return _Ply(fmt, nv, props, nf, (_PLY_TYPES[count_t], _PLY_TYPES[index_t])), stop + 1


#: Bytes of a binary PLY read at a time: the arrays are filled slice by slice, the file is never held whole.
CHUNK = 8 << 20
_HEAD = 1 << 16
_MAX_HEAD = 1 << 24  # a header longer than this is not one the fast reader takes


def read_ply(path: Path, normals: bool = True):
    """(positions (V, 3), faces (F, 3), normals (V, 3) or None, colours (V, 3) uint8 or None), or None.

    normals : False skips the file's normals (None comes back), for callers that recompute them.
    A binary file is read :data:`CHUNK` bytes at a time into the final float64/int64 arrays, so the
    peak is those arrays, not the file as well (a 10M-vertex scan is a 410 MB file).
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        data = fh.read(_HEAD)
        while not _head_complete(data) and len(data) < min(size, _MAX_HEAD):  # a header of many comments
            more = fh.read(_HEAD)
            if not more:
                break
            data += more
        head = _header(data)
        if head is None:
            return None
        h, start = head
        if h.fmt != "ascii":
            return _read_binary(fh, size, h, start, normals)
        data += fh.read()  # ASCII: the whole file
    names = [n for n, _ in h.props]
    try:
        tok = np.array(data[start:].split(), dtype=float)
    except ValueError:
        return None
    nvv = h.n_vertex * len(names)
    if tok.size != nvv + 4 * h.n_face:
        return None  # polygons or trailing data
    table = tok[:nvv].reshape(h.n_vertex, len(names))
    cols = {n: table[:, i].astype(t) for i, (n, t) in enumerate(h.props)}  # as declared, like trimesh
    fl = tok[nvv:].reshape(h.n_face, 4)
    if np.any(fl[:, 0] != 3) or np.any(fl[:, 1:] != np.round(fl[:, 1:])):
        return None
    if _layout(names) is None:
        return None
    pos = _columns(cols, ("x", "y", "z"))
    nrm = _columns(cols, ("nx", "ny", "nz")) if normals and "nx" in cols else None
    colours = None
    if {"red", "green", "blue"} <= cols.keys():
        colours = np.stack([cols[k] for k in ("red", "green", "blue")], 1).astype(np.uint8)
    return pos, fl[:, 1:].astype(np.int64), nrm, colours


def _head_complete(data: bytes) -> bool:
    """Does ``data`` hold the whole header, up to the newline after ``end_header``?"""
    end = data.find(b"end_header")
    return end >= 0 and data.find(b"\n", end) >= 0


def _layout(names: list[str]) -> tuple[bool, bool] | None:
    """(has normals, has RGB colours) of the vertex properties, or None for a layout left to trimesh."""
    if "nx" in names and not {"ny", "nz"} <= set(names):
        return None
    rgb = {"red", "green", "blue"} <= set(names)
    if not rgb and any(c in names for c in _COLOURS):
        return None
    return "nx" in names, rgb


def _read_binary(fh, size: int, h: _Ply, start: int, normals: bool):
    e = "<" if h.fmt == "binary_little_endian" else ">"
    vdt = np.dtype([(n, e + t) for n, t in h.props])
    fdt = np.dtype([("n", e + h.face[0]), ("i", e + h.face[1], (3,))])
    names = [n for n, _ in h.props]
    layout = _layout(names)
    if size != start + vdt.itemsize * h.n_vertex + fdt.itemsize * h.n_face or layout is None:
        return None  # truncated, trailing bytes, or a layout trimesh reads
    has_n, rgb = layout
    pos = np.empty((h.n_vertex, 3))
    nrm = np.empty((h.n_vertex, 3)) if normals and has_n else None
    colours = np.empty((h.n_vertex, 3), np.uint8) if rgb else None
    fh.seek(start)
    rows = max(1, CHUNK // vdt.itemsize)
    for a in range(0, h.n_vertex, rows):
        b = min(a + rows, h.n_vertex)
        buf = fh.read((b - a) * vdt.itemsize)
        if len(buf) != (b - a) * vdt.itemsize:
            return None  # the file shrank while read
        v = np.frombuffer(buf, vdt)
        for out, cols in ((pos, "xyz"), (nrm, ("nx", "ny", "nz")), (colours, ("red", "green", "blue"))):
            if out is not None:
                for i, name in enumerate(("x", "y", "z") if cols == "xyz" else cols):
                    out[a:b, i] = v[name]
    faces = np.empty((h.n_face, 3), np.int64)
    rows = max(1, CHUNK // fdt.itemsize)
    for a in range(0, h.n_face, rows):
        b = min(a + rows, h.n_face)
        buf = fh.read((b - a) * fdt.itemsize)
        if len(buf) != (b - a) * fdt.itemsize:
            return None
        f = np.frombuffer(buf, fdt)
        if np.any(f["n"] != 3):
            return None  # polygons: trimesh triangulates
        faces[a:b] = f["i"]
    return pos, faces, nrm, colours


def _columns(cols: dict, names: tuple[str, str, str]) -> np.ndarray:
    """The three columns as one (V, 3) float64 array, the values of ``np.stack(...).astype(np.float64)``
    (every PLY type widens to float64 exactly) without the stacked copy."""
    out = np.empty((len(cols[names[0]]), 3))
    for i, name in enumerate(names):
        out[:, i] = cols[name]
    return out


_OBJ_LINE = re.compile(rb"^(?:v |f |#|s )")


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(positions (V, 3), faces (F, 3)) of an OBJ of only ``v x y z`` and ``f a b c`` lines, or None."""
    data = Path(path).read_bytes()
    lines = data.splitlines()
    v_lines = [ln[2:] for ln in lines if ln.startswith(b"v ")]
    f_lines = [ln[2:] for ln in lines if ln.startswith(b"f ")]
    if not v_lines or not f_lines or len(v_lines) + len(f_lines) > limit("mesh_elements"):
        return None
    if any(not _OBJ_LINE.match(ln) for ln in lines if ln.strip()):
        return None  # vt, vn, l, p, curves...: trimesh
    try:
        pos = np.array(b" ".join(v_lines).split(), dtype=float)
        idx = np.array(b" ".join(f_lines).split(), dtype=np.int64)
    except ValueError:
        return None  # "f 1/2/3 ..." corner attributes, or junk
    if pos.size != 3 * len(v_lines) or idx.size != 3 * len(f_lines):
        return None  # colours after the position, or polygons
    faces = idx.reshape(-1, 3)
    if np.any(faces < 1) or np.any(faces > len(v_lines)):
        return None  # relative (negative) indices, or out of range: trimesh decides
    return pos.reshape(-1, 3), faces - 1


def read_fast(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None] | None:
    """(positions, faces, normals or None, uint8 colours or None) of a PLY or OBJ the fast readers take, else None.

    The normals are None, as on the trimesh path (trimesh 4 does not keep a PLY's normals through
    ``process=False`` loading, so prtkit has always computed them): the same file gives the same bake.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".ply":
        r = read_ply(path, normals=False)
        return None if r is None else (r[0], r[1], None, r[3])
    if suffix == ".obj":
        o = read_obj(path)
        return None if o is None else (o[0], o[1], None, None)
    return None


_PLY_NORMAL = re.compile(rb"^property\s+\S+\s+nx\s*$", re.MULTILINE)
_OBJ_NORMAL = re.compile(rb"^[ \t]*vn[ \t]", re.MULTILINE)


def declares_normals(path: Path) -> bool:
    """Does the PLY (a vertex property ``nx``) or OBJ (a ``vn`` line) file ``path`` hold normals?

    Neither reader keeps them (:func:`read_fast`; trimesh drops them too), but such a file's vertices
    are its author's, so they are not split at creases (:func:`prtkit.geometry.mesh.load_mesh`).
    An OBJ is searched through a memory map (no copy of the file); False for other suffixes.
    """
    import mmap

    suffix = Path(path).suffix.lower()
    if suffix not in (".ply", ".obj"):
        return False
    with open(path, "rb") as fh:
        if suffix == ".ply":
            head = fh.read(_HEAD)
            while b"end_header" not in head and len(head) < _MAX_HEAD and (more := fh.read(_HEAD)):
                head += more
            end = head.find(b"end_header")
            return _PLY_NORMAL.search(head, 0, end if end >= 0 else len(head)) is not None
        if os.fstat(fh.fileno()).st_size == 0:
            return False
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return _OBJ_NORMAL.search(data) is not None  # type: ignore[call-overload]
