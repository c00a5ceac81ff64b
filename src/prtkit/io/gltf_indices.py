"""A primitive's triangle indices, read as glTF 2.0 allows them (one reader for every bake kind and scene).

glTF 2.0 section 3.7.2.1 ("Indices"): an index accessor is a SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or
UNSIGNED_INT, never normalised.  :func:`prtkit.io.gltf.read_accessor` maps a normalised integer accessor to
[0, 1] floats, which cast back to integers become zeros, and a FLOAT accessor would be truncated: both a
wrong mesh with exit 0 if taken as indices.  Such a file is refused here, in one line naming it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .gltf import gltf_index, read_accessor

#: The component types glTF 2.0 allows for indices: UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT.
INDEX_TYPES = (5121, 5123, 5125)


def read_faces(gltf, p: Path, index: int, cache: dict, what: str = "indices") -> np.ndarray:
    """(F, 3) int64: triangle list accessor ``index`` of ``gltf`` (file ``p``), three indices a triangle.

    InputError naming ``p`` for an accessor that is not unsigned-integer SCALARs, is normalised, or whose count
    is not a multiple of 3 (and whatever :func:`~prtkit.io.gltf.read_accessor` refuses).  The range against the
    vertex count is the caller's check (it knows the count).

    Examples
    --------
    >>> import pygltflib as g
    >>> from prtkit.io.gltf_indices import read_faces
    >>> gl = g.GLTF2(accessors=[g.Accessor(componentType=5125, count=3, type="SCALAR")])
    >>> read_faces(gl, Path("m.glb"), 0, {}).tolist()  # no bufferView: zeros (glTF 2.0 section 3.6.2.4)
    [[0, 0, 0]]
    >>> gl.accessors[0].normalized = True
    >>> try:
    ...     read_faces(gl, Path("m.glb"), 0, {})
    ... except InputError as e:
    ...     print(e.problem)
    indices: accessor 0 is not unsigned integers (componentType 5125, normalized True, SCALAR)
    """
    gltf_index(p, index, gltf.accessors, "accessor")
    acc = gltf.accessors[index]
    ctype = acc.componentType
    if isinstance(ctype, bool) or ctype not in INDEX_TYPES or acc.normalized is True or acc.type != "SCALAR":
        raise InputError(
            p,
            f"{what}: accessor {index} is not unsigned integers (componentType {str(ctype)[:12]}, "
            f"normalized {str(acc.normalized)[:8]}, {str(acc.type)[:8]})",
        )
    idx = read_accessor(gltf, p, index, cache, integers_as=np.int64)
    if idx.ndim != 1 or idx.size % 3:
        raise InputError(p, f"{what}: {idx.size} indices are not 3 per triangle")
    return idx.reshape(-1, 3)


__all__ = ["INDEX_TYPES", "read_faces"]
