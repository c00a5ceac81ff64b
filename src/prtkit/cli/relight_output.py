"""Writing per-vertex exit radiance, shared by `prtkit relight` for every bake kind (SH, wavelet, LDPRT)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


def write_radiance(
    out: Path,
    radiance: np.ndarray,
    positions: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray,
    exposure: float,
    write_glb: Callable[[np.ndarray], None],
) -> None:
    """Write ``radiance`` (V, 3) linear by the suffix of ``out``, atomically.

    ``.npz``: ``radiance``, ``positions`` (float32) and ``faces`` (uint32), unscaled.  ``.glb`` and
    ``.ply``: the colours ``clip(radiance * 2**exposure, 0, 1)``; a ``.glb`` is written by
    ``write_glb(colours)`` (linear COLOR_0, in the layout of the bake kind), a ``.ply`` holds sRGB
    8-bit vertex colours.
    """
    import numpy as np

    from ..io.atomic import atomic_path

    suffix = out.suffix.lower()
    if suffix == ".npz":
        from ..io.npz import deterministic_npz

        arrays = {"radiance": radiance, "positions": positions.astype(np.float32), "faces": faces.astype(np.uint32)}
        with atomic_path(out) as tmp:
            tmp.write_bytes(deterministic_npz(arrays))
        return
    colours = np.clip(radiance * 2.0**exposure, 0.0, 1.0)
    if suffix == ".glb":
        write_glb(colours)
        return
    import trimesh

    from ..io.images import linear_to_srgb

    srgb = np.round(linear_to_srgb(colours) * 255).astype(np.uint8)
    rgba = np.hstack([srgb, np.full((len(srgb), 1), 255, np.uint8)])
    m = trimesh.Trimesh(positions, faces, vertex_normals=normals, vertex_colors=rgba, process=False)
    with atomic_path(out) as tmp:
        tmp.write_bytes(m.export(file_type="ply", encoding="binary"))
