"""Fast readers for the common mesh layouts (numpy only; trimesh reads everything else), and the PLY one.

``prtkit bake`` of a small mesh spends more time importing trimesh (about a
second) than tracing.  :func:`read_fast` takes the layouts scanners and
exporters write most -- PLY here (binary either endianness, or ASCII) with a
``vertex`` element (x, y, z; optionally nx, ny, nz and red, green, blue,
alpha of one unsigned or float type; other scalar properties of any type
trimesh knows ignored) and a ``face`` element of one list (triangles or
polygons, triangulated as trimesh does: :mod:`prtkit.geometry.polygons`); OBJ
(:mod:`prtkit.geometry.objfile`), STL (:mod:`prtkit.geometry.stlfile`) and OFF
(:mod:`prtkit.geometry.offfile`) -- and returns ``None`` for anything else
(texture coordinates in a PLY, extra elements, a truncated file), so that the
trimesh loader reads it exactly as before, with its own error messages.  The
arrays are those trimesh gives with ``process=False, maintain_order=True``.
"""

from __future__ import annotations

import os
import re
import struct
from pathlib import Path

import numpy as np

from ..limits import limit
from .objfile import read_obj
from .offfile import read_off
from .polygons import grouped
from .stlfile import read_stl

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "int64": "i8",
    "uint64": "u8",
    "float16": "f2",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}  # fmt: skip  (trimesh's own list)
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
    if len({t for n, t in props if n in _COLOURS}) > 1 or any(t[0] == "i" for n, t in props if n in _COLOURS):
        return None  # colours of mixed or signed types: trimesh's conversion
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

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.ply import read_ply
    >>> ply = "ply\\nformat ascii 1.0\\nelement vertex 3\\nproperty float x\\nproperty float y\\nproperty float z\\n"
    >>> ply += "element face 1\\nproperty list uchar int vertex_indices\\nend_header\\n"
    >>> ply += "0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n"
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.ply").write_text(ply)
    ...     pos, faces, normals, colours = read_ply(pathlib.Path(d, "t.ply"))
    >>> pos.shape, faces.tolist(), normals, colours
    ((3, 3), [[0, 1, 2]], None, None)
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
    if tok.size < nvv + 4 * h.n_face or _layout(names) is None:
        return None  # claims more than it holds: trimesh refuses
    table = tok[:nvv].reshape(h.n_vertex, len(names))
    cols = {n: table[:, i].astype(t) for i, (n, t) in enumerate(h.props)}  # as declared, like trimesh
    faces: np.ndarray | None
    fl = tok[nvv:].reshape(h.n_face, 4) if tok.size == nvv + 4 * h.n_face else None
    if fl is not None and np.all(fl[:, 0] == 3):
        if np.any(fl[:, 1:] != np.round(fl[:, 1:])):
            return None
        faces = fl[:, 1:].astype(np.int64)
    elif (faces := _ascii_polygons(data[start:], h, len(names))) is None:
        return None
    pos = _columns(cols, ("x", "y", "z"))
    nrm = _columns(cols, ("nx", "ny", "nz")) if normals and "nx" in cols else None
    colours = _rgb([cols[k] for k in _COLOURS if k in cols]) if {"red", "green", "blue"} <= cols.keys() else None
    return pos, faces, nrm, colours


def _ascii_polygons(body: bytes, h: _Ply, n_props: int) -> np.ndarray | None:
    """Triangles of an ASCII face element of polygons (trimesh reads one element a line), or None."""
    lines = body.splitlines()
    if any(ln.strip() for ln in lines[h.n_vertex + h.n_face :]):
        return None
    if any(len(ln.split()) != n_props for ln in lines[: h.n_vertex]):
        return None
    try:
        rows = [[int(t) for t in ln.split()] for ln in lines[h.n_vertex : h.n_vertex + h.n_face]]
    except ValueError:
        return None
    if len(rows) != h.n_face or any(len(r) < 4 or r[0] != len(r) - 1 for r in rows):
        return None  # fewer than three corners, or not one face a line: trimesh
    flat = np.array([i for r in rows for i in r[1:]], np.int64)
    return flat[grouped(np.array([r[0] for r in rows], np.int64))]


def _rgb(columns: list[np.ndarray]) -> np.ndarray:
    """RGB uint8 of the colour columns (red, green, blue[, alpha], one type), as trimesh's ``to_rgba``."""
    c = np.column_stack(columns)
    if c.dtype.kind == "f":
        c[~np.isfinite(c)] = 0.0
        c = np.clip(c * 255, 0.0, 255).round()
    elif c.dtype != np.uint8:
        c = (c.astype(np.float64) * (255 / float(np.iinfo(c.dtype).max))).round().astype(np.uint8)
    return c[:, :3].astype(np.uint8)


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
    if layout is None:
        return None
    face_bytes = size - start - vdt.itemsize * h.n_vertex
    if face_bytes != fdt.itemsize * h.n_face:
        uniform = _uniform_faces(e, h, face_bytes)
        if uniform is None:
            return _binary_polygons(fh, size, h, start, vdt, normals)
        fdt = uniform
    has_n, rgb = layout
    pos = np.empty((h.n_vertex, 3))
    nrm = np.empty((h.n_vertex, 3)) if normals and has_n else None
    colours = np.empty((h.n_vertex, 3), np.uint8) if rgb else None
    fh.seek(start)
    if _read_vertices(fh, h, vdt, pos, nrm, colours) is None:
        return None
    k = fdt["i"].shape[0]
    faces = np.empty((h.n_face, k), np.int64)
    rows = max(1, CHUNK // fdt.itemsize)
    for a in range(0, h.n_face, rows):
        b = min(a + rows, h.n_face)
        buf = fh.read((b - a) * fdt.itemsize)
        if len(buf) != (b - a) * fdt.itemsize:
            return None
        f = np.frombuffer(buf, fdt)
        if np.any(f["n"] != k):
            return _binary_polygons(fh, size, h, start, vdt, normals)  # several sizes: one by one
        faces[a:b] = f["i"]
    if k != 3:
        faces = faces.reshape(-1)[grouped(np.full(h.n_face, k, np.int64))]
    return pos, faces, nrm, colours


def _read_vertices(fh, h: _Ply, vdt: np.dtype, pos, nrm, colours):
    """Fill the vertex arrays from the file, :data:`CHUNK` bytes at a time; None if the file shrank."""
    rows = max(1, CHUNK // vdt.itemsize)
    for a in range(0, h.n_vertex, rows):
        b = min(a + rows, h.n_vertex)
        buf = fh.read((b - a) * vdt.itemsize)
        if len(buf) != (b - a) * vdt.itemsize:
            return None  # the file shrank while read
        v = np.frombuffer(buf, vdt)
        for out, cols in ((pos, "xyz"), (nrm, ("nx", "ny", "nz")), (colours, ("red", "green", "blue"))):
            if out is not None:
                if out is colours:
                    out[a:b] = _rgb([v[c] for c in _COLOURS if c in (vdt.names or ())])
                    continue
                for i, name in enumerate(("x", "y", "z") if cols == "xyz" else cols):
                    out[a:b, i] = v[name]
    return True


def _uniform_faces(e: str, h: _Ply, face_bytes: int) -> np.dtype | None:
    """The record type of a face element whose polygons all have the same corner count (3 or more), or None."""
    cs, ix = np.dtype(h.face[0]).itemsize, np.dtype(h.face[1]).itemsize
    if h.n_face == 0 or face_bytes % h.n_face or (face_bytes // h.n_face - cs) % ix:
        return None
    k = (face_bytes // h.n_face - cs) // ix
    return np.dtype([("n", e + h.face[0]), ("i", e + h.face[1], (k,))]) if k >= 3 else None


_ROWS = 1 << 16


def _binary_polygons(fh, size: int, h: _Ply, start: int, vdt: np.dtype, normals: bool):
    """A binary PLY whose faces have several corner counts: the lists read one by one (bounded by the file)."""
    cs, ix = np.dtype(h.face[0]).itemsize, np.dtype(h.face[1]).itemsize
    vbytes = vdt.itemsize * h.n_vertex
    if size - start - vbytes < h.n_face * (cs + 3 * ix):
        return None  # claims more than it holds: trimesh refuses
    fh.seek(start + vbytes)
    block = fh.read(size - start - vbytes)
    e = "<" if h.fmt == "binary_little_endian" else ">"
    code = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I", "i8": "q", "u8": "Q"}.get(h.face[0])
    if code is None:
        return None  # a float list count
    count = struct.Struct(e + code)
    sizes = np.empty(h.n_face, np.int64)
    offsets = np.empty(h.n_face, np.int64)
    p = 0
    for i in range(h.n_face):
        if p + cs > len(block):
            return None
        n = count.unpack_from(block, p)[0]
        if n < 3:
            return None  # trimesh drops them
        sizes[i], offsets[i] = n, p + cs
        p += cs + n * ix
    if p != len(block):
        return None  # truncated or trailing bytes
    data = np.frombuffer(block, np.uint8)
    ends = np.cumsum(sizes)
    raw = np.empty(int(ends[-1]) if len(ends) else 0, np.int64)
    for a in range(0, h.n_face, _ROWS):  # gathered a slice of faces at a time: bounded temporaries
        s, n = offsets[a : a + _ROWS], sizes[a : a + _ROWS]
        lo = int(ends[a] - sizes[a])
        take = np.repeat(s, n) + ix * (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        raw[lo : lo + len(take)] = data[take[:, None] + np.arange(ix)].reshape(-1).view(e + h.face[1])
    layout = _layout([n for n, _ in h.props])
    assert layout is not None  # the caller checked it
    has_n, rgb = layout
    pos = np.empty((h.n_vertex, 3))
    nrm = np.empty((h.n_vertex, 3)) if normals and has_n else None
    colours = np.empty((h.n_vertex, 3), np.uint8) if rgb else None
    fh.seek(start)
    if _read_vertices(fh, h, vdt, pos, nrm, colours) is None:
        return None
    return pos, raw[grouped(sizes)], nrm, colours


def _columns(cols: dict, names: tuple[str, str, str]) -> np.ndarray:
    """The three columns as one (V, 3) float64 array, the values of ``np.stack(...).astype(np.float64)``
    (every PLY type widens to float64 exactly) without the stacked copy."""
    out = np.empty((len(cols[names[0]]), 3))
    for i, name in enumerate(names):
        out[:, i] = cols[name]
    return out


def read_fast(path: Path):
    """(positions, faces, normals, uint8 colours, uvs) of a PLY, OBJ, STL or OFF the fast readers take, else None.

    normals is always None, as on the trimesh path (trimesh 4 does not keep a PLY's or an OBJ's normals
    through ``process=False`` loading, so prtkit has always computed them): the same file gives the
    same bake.  colours and uvs (v up, as in the file) are None when the file has none.  A malformed file
    the readers recognise is refused (InputError naming it); any other problem is left to trimesh (None).

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.ply import read_fast
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.off").write_text("OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n")
    ...     got = read_fast(pathlib.Path(d, "t.off"))
    >>> got[1].tolist(), got[2]
    ([[0, 1, 2]], None)
    """
    suffix = Path(path).suffix.lower()
    try:
        if suffix == ".ply":
            r = read_ply(path, normals=False)
            return None if r is None else (r[0], r[1], None, r[3], None)
        reader = {".obj": read_obj, ".stl": read_stl, ".off": read_off}.get(suffix)
        return None if reader is None else reader(path)
    except (ValueError, IndexError, OverflowError, UnicodeError, struct.error):
        return None  # a layout none of the readers expected: trimesh reads it, or refuses it


_PLY_NORMAL = re.compile(rb"^property\s+\S+\s+nx\s*$", re.MULTILINE)
_OBJ_NORMAL = re.compile(rb"^[ \t]*vn[ \t]", re.MULTILINE)


def declares_normals(path: Path) -> bool:
    """Does the PLY (a vertex property ``nx``) or OBJ (a ``vn`` line) file ``path`` hold normals?

    Neither reader keeps them (:func:`read_fast`; trimesh drops them too), but such a file's vertices
    are its author's, so they are not split at creases (:func:`prtkit.geometry.mesh.load_mesh`).
    An OBJ is searched through a memory map (no copy of the file); False for other suffixes.

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.ply import declares_normals
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "a.obj").write_text("v 0 0 0\\nvn 0 0 1\\n")
    ...     _ = pathlib.Path(d, "b.obj").write_text("v 0 0 0\\n")
    ...     declares_normals(pathlib.Path(d, "a.obj")), declares_normals(pathlib.Path(d, "b.obj"))
    (True, False)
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
