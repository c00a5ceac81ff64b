"""A fast reader for OFF and COFF (numpy only): trimesh's arrays without importing trimesh.

The header ``OFF`` (or ``COFF``: its colours are not read, as trimesh reads none), the counts line,
one vertex a line (its first three numbers), one face a line (a count, then that many indices;
polygons of four or more corners triangulated as trimesh does, :func:`prtkit.geometry.polygons.grouped`).
``#`` starts a comment, to the end of its line.  Claimed counts larger than the file are refused
before anything is allocated (InputError naming the file); other layouts (binary OFF, NOFF, faces of
fewer than three corners) are left to trimesh: None.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..limits import check_limit
from .polygons import grouped

_COMMENT = re.compile(rb"#[^\n]*")


def read_off(path: Path):
    """(positions, faces, None, None, None) of an OFF it takes, else None.

    >>> import pathlib, tempfile
    >>> from prtkit.geometry.offfile import read_off
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = pathlib.Path(d, "t.off").write_text("OFF\\n3 1 0\\n0 0 0\\n1 0 0\\n0 1 0\\n3 0 1 2\\n")
    ...     pos, faces, *rest = read_off(pathlib.Path(d, "t.off"))
    >>> pos.shape, faces.tolist(), rest
    ((3, 3), [[0, 1, 2]], [None, None, None])
    """
    path = Path(path)
    text = _COMMENT.sub(b"", path.read_bytes())
    lines = [ln for ln in (x.strip() for x in text.split(b"\n")) if ln]
    if not lines or lines[0] not in (b"OFF", b"COFF") or len(lines) < 2 or b"_" in text:
        return None
    try:
        counts = [int(t) for t in lines[1].split()]
    except ValueError:
        return None
    if len(counts) not in (2, 3) or min(counts) < 0 or counts[1] == 0:
        return None
    nv, nf = counts[:2]
    if nv + nf > len(lines) - 2:
        raise InputError(path, f"claims {nv} vertices and {nf} faces but holds {len(lines) - 2} lines")
    check_limit("mesh_elements", nv, "vertices", path)
    vt = [ln.split() for ln in lines[2 : 2 + nv]]
    ft = [ln.split() for ln in lines[2 + nv : 2 + nv + nf]]
    if any(len(t) < 3 for t in vt) or any(len(t) < 4 or len(t) < 1 + int(t[0]) for t in ft if t[0].isdigit()):
        return None
    try:
        pos = np.array([t[:3] for t in vt], dtype=np.float64).reshape(nv, 3)
        sizes = np.array([int(t[0]) for t in ft], np.int64)
        if np.any(sizes < 3):
            return None
        check_limit("mesh_elements", int(sizes.sum()), "face indices", path)
        flat = np.array([i for t in ft for i in t[1 : 1 + int(t[0])]], dtype=np.int64)
    except ValueError:
        return None
    return pos, flat[grouped(sizes)], None, None, None
