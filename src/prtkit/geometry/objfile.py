"""A fast reader for the common OBJ layouts (numpy only): trimesh's arrays without importing trimesh.

It takes ``v x y z``, ``vn``, ``vt u v [w]``, faces of three or more corners written ``a``, ``a/b``,
``a//c`` or ``a/b/c`` (one way through the file), negative (relative) indices, ``g``, ``o``, ``s``,
``usemtl`` (one material for every face), ``mtllib`` naming no file beside the OBJ, comments, blank
lines and backslash line continuations.  Anything else (points, lines, curves, vertex colours, a
material file that exists, faces of several materials, tabs or spaces before a keyword) is left to
trimesh: :func:`read_obj` returns None.

What it returns is what prtkit's trimesh path (``process=False, maintain_order=True``) gets:

* faces triangulated in trimesh's order (:mod:`prtkit.geometry.polygons`: grouped when every face has
  the same corner count, in file order otherwise);
* every ``v`` when the faces are ``a``, or ``a//c`` in a file without ``vn``; otherwise the ``v`` up to
  the largest one a face uses (trimesh keeps no vertex after it);
* a ``vt`` per vertex chosen as trimesh does (the median of the ``vt`` of the vertex's corners in the
  first three corner columns), none when a vertex up to the largest has no corner there; with them the
  uniform grey of trimesh's default material (100 / 255, sRGB) as the colour, as ``to_color`` gives;
* no normals: ``vn`` is never used (trimesh drops it), see ``load_mesh``.

Negative indices count back from the last ``v`` (``vt``, ``vn``) before the face, as the OBJ format
says; a file whose negative indices are followed by more vertex lines is left to trimesh.  A face
index 0 or past the vertices is refused (InputError naming the file).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..limits import check_limit
from .polygons import grouped, in_file_order

_SKIP = (b"g ", b"o ", b"s ", b"mtllib ", b"g\t", b"o\t", b"s\t")
_BARE = (b"g", b"o", b"s")  # a keyword with nothing after it
V, VT, VN, F, SKIP = 1, 2, 3, 4, 5
#: trimesh's default texture (``visual.material.color_image``): every vertex with UVs gets this colour.
DEFAULT_TEXTURE_RGB = 100
_SEP = np.zeros(256, bool)
_SEP[[9, 10, 32]] = True
_DECIMAL = _SEP.copy()
_DECIMAL[[ord(c) for c in "0123456789.eE+-"]] = True
_FACE_CHARS = _SEP.copy()
_FACE_CHARS[[ord(c) for c in "0123456789/-"]] = True


def _csum(x: np.ndarray) -> np.ndarray:
    """Running sum of a bool or int32 array, in int32 (numpy's default, to int64, casts slowly)."""
    dt = np.int32 if len(x) < 2**31 - 1 else np.int64
    return np.cumsum(x.astype(dt, copy=False), dtype=dt)


def _block(text: bytes, buf: np.ndarray, rows: np.ndarray, starts: np.ndarray, ends: np.ndarray, key: bytes):
    """The bytes of the given lines, their keyword ``key`` (with its space) blanked, each with its newline."""
    if rows[-1] - rows[0] == len(rows) - 1:  # one run of lines (the usual file): bytes operations
        run = (b"\n" + text[starts[rows[0]] : ends[rows[-1]] + 1]).replace(b"\n" + key, b"\n" + b" " * len(key))
        return np.frombuffer(run, np.uint8)[1:]
    s, e = starts[rows], ends[rows]
    edge = np.zeros(len(buf) + 1, np.int32)
    edge[s + len(key)] += 1  # each position once: a selected line has its keyword, at least 2 bytes
    edge[e + 1] -= 1
    return buf[_csum(edge[:-1]) > 0]


class _Tokens:
    """Whitespace-separated tokens of a block of lines: per line counts, and each token's first byte."""

    def __init__(self, b: np.ndarray):
        sep = _SEP[b]
        self.start = ~sep & np.concatenate([[True], sep[:-1]])
        nl = b == 10
        line = _csum(nl) - nl  # the line of each byte (its newline included)
        self.per_line = np.bincount(line[self.start], minlength=int(np.count_nonzero(nl)))
        self.n = int(np.count_nonzero(self.start))


def _floats(b: np.ndarray, width: tuple[int, ...]) -> np.ndarray | None:
    """(N, w) float64 of a block of N lines of ``w`` numbers each (``w`` in width; numpy's parser, as
    trimesh's), or None."""
    t = _Tokens(b)
    w = int(t.per_line[0]) if len(t.per_line) else 0
    if w not in width or np.any(t.per_line != w):
        return None
    try:
        out = np.fromstring(b.tobytes(), dtype=np.float64, sep=" ")
    except ValueError:
        return None
    return out.reshape(-1, w) if out.size == t.n else None


def _numbers(b: np.ndarray, width: int) -> bool:
    """Is a block of lines ``width`` numbers each?  (Without converting them when they are plain decimals:
    the normals are not used, only checked as trimesh's parser would.)"""
    t = _Tokens(b)
    if np.any(t.per_line != width):
        return False
    return bool(np.all(_DECIMAL[b])) or _floats(b, (width,)) is not None


def _corners(b: np.ndarray, path: Path) -> tuple[int, np.ndarray, np.ndarray] | None:
    """(fields per corner: 1 ``a``, 2 ``a/b``, -2 ``a//c``, 3 ``a/b/c``; corners per face; the indices
    (corners, |fields|)) of a block of face lines written one way throughout, or None."""
    if not np.all(_FACE_CHARS[b]):
        return None
    t = _Tokens(b)
    tok = _csum(t.start) - 1  # the token of each byte
    slash = np.flatnonzero(b == 47)
    if len(slash) and (np.any(_SEP[b[slash - 1]]) or np.any(_SEP[b[slash + 1]]) or slash[0] == 0):
        return None  # a slash at a corner's edge: "1/", "/2"
    double = slash[:-1][np.diff(slash) == 1]
    per = np.bincount(tok[slash], minlength=t.n)
    dd = np.bincount(tok[double], minlength=t.n)
    if t.n == 0 or np.any(per != per[0]) or np.any(dd != dd[0]) or per[0] > 2 or dd[0] > 1:
        return None
    minus = np.flatnonzero(b == 45)
    if len(minus) and (minus[0] == 0 or not np.all(_SEP[b[minus - 1]] | (b[minus - 1] == 47))):
        return None
    if len(minus) and not np.all((b[minus + 1] >= 48) & (b[minus + 1] <= 57)):
        return None
    kind = {(0, 0): 1, (1, 0): 2, (2, 1): -2, (2, 0): 3}[(int(per[0]), int(dd[0]))]
    check_limit("mesh_elements", t.n, "face indices", path)
    idx = np.fromstring(b.tobytes().replace(b"/", b" "), dtype=np.int64, sep=" ")
    return (kind, t.per_line, idx.reshape(t.n, abs(kind))) if idx.size == t.n * abs(kind) else None


def _resolve(idx: np.ndarray, n: int, path: Path, what: str, refuse: bool) -> np.ndarray | None:
    """1-based OBJ indices (negative: from the end) to 0-based; out of range: InputError, or None."""
    out = np.where(idx > 0, idx - 1, idx + n)
    if np.any(idx == 0) or np.any(out < 0) or np.any(out >= n):
        if not refuse:
            return None
        bad = idx[(idx == 0) | (out < 0) | (out >= n)][0]
        raise InputError(path, f"face {what} index {bad} out of range (1..{n}, or -1..-{n})")
    return out


def read_obj(path: Path):
    """(positions, faces, None, uint8 colours or None, uvs (v up) or None) of an OBJ layout it takes, else None.

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.objfile import read_obj
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.obj").write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    ...     pos, faces, normals, colours, uvs = read_obj(pathlib.Path(d, "t.obj"))
    >>> pos.tolist()[1], faces.tolist(), normals, colours, uvs
    ([1.0, 0.0, 0.0], [[0, 1, 2]], None, None, None)
    """
    path = Path(path)
    data = path.read_bytes()
    text = b"\n" + data.strip().replace(b"\r\n", b"\n").replace(b"\\\n", b"") + b"\n"
    if b"\r" in text:
        return None
    if (m := text.find(b"mtllib")) >= 0:
        name = text[m + 6 : text.find(b"\n", m)].strip()
        try:
            if not name or (path.parent / name.decode()).exists():
                return None  # trimesh reads the materials (colours, textures)
        except (UnicodeDecodeError, OSError, ValueError):
            return None
    if text.count(b"usemtl ") != text.count(b"\nusemtl "):
        return None  # trimesh splits at "usemtl " anywhere, even in a comment
    buf = np.frombuffer(text, np.uint8)
    nl = np.flatnonzero(buf == 10)
    starts, ends = nl[:-1] + 1, nl[1:]
    length = ends - starts
    pad = np.concatenate([buf, np.zeros(3, np.uint8)])
    c0, c1, c2 = pad[starts], pad[starts + 1], pad[starts + 2]
    kinds = np.zeros(len(starts), np.int8)
    is_v = (c0 == ord("v")) & (length >= 2)
    kinds[is_v & (c1 == 32)] = V
    kinds[is_v & (c1 == ord("t")) & (c2 == 32)] = VT
    kinds[is_v & (c1 == ord("n")) & (c2 == 32)] = VN
    kinds[(c0 == ord("f")) & (c1 == 32) & (length >= 2)] = F
    kinds[(c0 == ord("#")) | (length == 0)] = SKIP
    mtl_at, mtl_names = [], []
    for i in np.flatnonzero(kinds == 0).tolist():
        ln = text[starts[i] : ends[i]]
        if ln.startswith(b"usemtl "):
            mtl_at.append(i)
            mtl_names.append(ln[7:].strip())
        elif not (ln.startswith(_SKIP) or ln in _BARE or not ln.strip()):
            return None  # points, lines, curves, vp, a keyword after spaces, ...: trimesh
    lines = {k: np.flatnonzero(kinds == k) for k in (V, VT, VN, F)}
    if not len(lines[V]) or not len(lines[F]):
        return None
    groups = np.unique(np.searchsorted(np.array(mtl_at, np.int64), lines[F]))
    if len({None if g == 0 else mtl_names[g - 1] for g in groups.tolist()}) > 1:
        return None  # faces of several materials: trimesh makes one mesh of each
    check_limit("mesh_elements", len(lines[V]), "vertices", path)
    keys = {V: b"v ", VT: b"vt ", VN: b"vn ", F: b"f "}
    blocks = {k: _block(text, buf, rows, starts, ends, keys[k]) for k, rows in lines.items() if len(rows)}
    pos = _floats(blocks[V], (3,))
    tex = _floats(blocks[VT], (2, 3)) if VT in blocks else None
    if pos is None or (VT in blocks and tex is None) or (VN in blocks and not _numbers(blocks[VN], 3)):
        return None
    n_v, n_t, n_n = len(lines[V]), len(lines[VT]), len(lines[VN])
    parsed = _corners(blocks[F], path)
    if parsed is None:
        return None  # mixed corner layouts, or junk: trimesh
    kind, counts, idx = parsed
    if np.any(counts < 3):
        return None  # trimesh skips them
    vertex_lines = np.concatenate([lines[V], lines[VT], lines[VN]])
    if np.any(idx < 0) and vertex_lines.max() > lines[F][0]:
        return None  # relative indices with vertices after a face: trimesh counts from the end of the file
    fv = _resolve(idx[:, 0], n_v, path, "vertex", refuse=True)
    assert fv is not None  # refuse=True raises instead
    ft = _resolve(idx[:, 1], n_t, path, "texture", refuse=False) if kind in (2, 3) and n_t else None
    fn = _resolve(idx[:, -1], n_n, path, "normal", refuse=False) if kind in (-2, 3) and n_n else None
    if (kind in (2, 3) and n_t and ft is None) or (kind in (-2, 3) and n_n and fn is None):
        return None  # a vt or vn index out of range: trimesh drops the uvs, prtkit refuses nothing today
    uniform = bool(np.all(counts == counts[0]))
    tri = grouped(counts) if uniform else in_file_order(counts)
    faces = fv[tri]
    uv = rgb = None
    if kind == 1 or (kind == -2 and not n_n):
        return pos, faces, None, None, None  # every v
    top = int(fv.max()) + 1
    pos = pos[:top]
    if kind in (2, 3) and n_t and ft is not None:
        # trimesh's unmerge_faces(maintain_faces=True): per vertex, the median vt of its first three corner columns.
        cv = fv.reshape(-1, counts[0])[:, :3] if uniform else fv[tri]
        ct = ft.reshape(-1, counts[0])[:, :3] if uniform else ft[tri]
        masks = np.full((3, top), -1, dtype=np.int64)
        for i in range(3):
            masks[i][cv[:, i]] = ct[:, i]
        if np.all(np.any(masks != -1, axis=0)):
            pick = np.nanmedian(np.where(masks != -1, masks, np.nan), axis=0).astype(np.int64)
            uv = None if tex is None else tex[:, :2][pick]
            if uv is not None and np.all(np.isfinite(uv)) and importlib.util.find_spec("PIL") is not None:
                rgb = np.full((top, 3), DEFAULT_TEXTURE_RGB, np.uint8)
    return pos, faces, None, rgb, uv
