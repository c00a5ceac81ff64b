"""The mesh every per-vertex bake kind carries, checked the same way for each (SH, wavelet, LDPRT)."""

from __future__ import annotations

import numpy as np

from ...errors import InputError


def check_mesh_members(positions: np.ndarray, normals: np.ndarray, faces: np.ndarray, path="bake") -> int:
    """V after checking positions (V, 3) with V > 0, normals of the same shape, both finite, and faces (F, 3)
    indexing the vertices; one-line InputError naming ``path`` and the member otherwise.

    >>> check_mesh_members(np.zeros((3, 3)), np.ones((3, 3)), np.array([[0, 1, 2]]))
    3
    """
    v = positions.shape[0] if positions.ndim == 2 else -1
    if positions.ndim != 2 or positions.shape[1] != 3 or v == 0:
        raise InputError(path, f"positions must be (V, 3), got {positions.shape}")
    if normals.shape != positions.shape:
        raise InputError(path, f"normals {normals.shape} do not match positions {positions.shape}")
    for name, a in (("positions", positions), ("normals", normals)):
        bad = ~np.isfinite(a)
        if bad.any():
            raise InputError(path, f"{name} contain NaN or Inf (first at vertex {int(np.argwhere(bad)[0, 0])})")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(path, f"faces must be (F, 3), got {faces.shape}")
    if faces.size and (faces.min() < 0 or faces.max() >= v):
        raise InputError(path, "face index out of range")
    return v
