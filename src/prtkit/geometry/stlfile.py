"""A fast reader for STL, binary and ASCII (numpy only): trimesh's arrays without importing trimesh.

STL shares no vertices: like trimesh with ``process=False``, every facet gets its own three
vertices, in file order, and the faces are ``0 1 2, 3 4 5, ...``; the facet normals are not used
(prtkit computes the normals).  A file is binary when its size is exactly 84 + 50 x its facet count
(trimesh's test), ASCII otherwise.  An ASCII file of one solid with one ``facet normal`` / ``outer
loop`` / three ``vertex`` / ``endloop`` / ``endfacet`` block per facet is read here; anything else
(several solids, an empty file, other lines) is left to trimesh: None.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..limits import check_limit

_FACET = np.dtype([("normals", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attributes", "<u2")])


def _binary(path: Path, n: int):
    check_limit("mesh_elements", 3 * n, "vertices", path)
    data = np.fromfile(path, dtype=_FACET, count=n, offset=84)
    if len(data) != n:
        return None  # the file shrank while read
    pos = data["vertices"].reshape(-1, 3).astype(np.float64)
    return pos, np.arange(3 * n, dtype=np.int64).reshape(-1, 3), None, None, None


def read_stl(path: Path):
    """(positions, faces, None, None, None) of an STL it takes, else None.

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.stlfile import read_stl
    >>> stl = "solid t\\nfacet normal 0 0 1\\nouter loop\\nvertex 0 0 0\\nvertex 1 0 0\\nvertex 0 1 0\\n"
    >>> stl += "endloop\\nendfacet\\nendsolid t\\n"
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.stl").write_text(stl)
    ...     got = read_stl(pathlib.Path(d, "t.stl"))
    >>> got[0].shape, got[1].tolist()
    ((3, 3), [[0, 1, 2]])
    """
    path = Path(path)
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(84)
    if len(head) == 84:
        n = int.from_bytes(head[80:84], "little")
        if size - 84 == 50 * n:
            return _binary(path, n) if n else None  # trimesh: no geometry
    text = path.read_bytes().strip().lower()
    if not text.startswith(b"solid") or text.count(b"solid") != 2 or b"_" in text:
        return None
    lines = [ln.split() for ln in text.split(b"\n") if ln.strip()]
    body = lines[1:-1]
    n = len(body) // 7
    if not n or len(body) != 7 * n or not lines[-1] or lines[-1][0] != b"endsolid":
        return None
    if text.count(b"vertex") != 3 * n or text.count(b"normal") != n:
        return None  # a name holding a keyword: trimesh's text search differs
    ok = (
        all(len(ln) == 5 and ln[0] == b"facet" and ln[1] == b"normal" for ln in body[0::7])
        and all(ln == [b"outer", b"loop"] for ln in body[1::7])
        and all(ln == [b"endloop"] for ln in body[5::7])
        and all(ln == [b"endfacet"] for ln in body[6::7])
    )
    verts = [ln for i in range(n) for ln in body[7 * i + 2 : 7 * i + 5]]
    if not ok or not all(len(ln) == 4 and ln[0] == b"vertex" for ln in verts):
        return None
    check_limit("mesh_elements", 3 * n, "vertices", path)
    try:
        pos = np.array([t for ln in verts for t in ln[1:]], dtype=np.float64).reshape(-1, 3)
    except ValueError:
        return None
    return pos, np.arange(3 * n, dtype=np.int64).reshape(-1, 3), None, None, None
