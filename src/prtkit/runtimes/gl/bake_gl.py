"""A bake's transfer set on the GPU: the mesh class that draws it (diffuse, glossy or compressed)."""

from __future__ import annotations

import numpy as np

from ...kinds.sh.model import Bake, material_of
from .cpca_gl import CpcaPrtMesh
from .gl import OffscreenRenderer, PrtMesh
from .glossy_gl import GlossyPrtMesh
from .gpu_mesh import GpuMesh


def upload_bake(renderer: OffscreenRenderer, bake: Bake, transfer=None) -> GpuMesh:
    """Upload ``transfer`` (default: the bake's own) of ``bake`` with the mesh class that draws it.

    Transfer matrices become a :class:`GlossyPrtMesh` shaded toward each frame's
    camera eye (docs/glossy.md); the bake's own transfer of a CPCA-compressed bake
    a :class:`CpcaPrtMesh`, drawn from the compressed form (docs/compression.md);
    anything else a :class:`PrtMesh`.

    >>> v, f = np.eye(3), np.array([[0, 1, 2]])
    >>> t = np.zeros((3, 1, 4), np.float32)
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     print(type(upload_bake(r, Bake(v, v, f, t, 2, "shadowed", {"shadowed": t}, {}))).__name__)
    PrtMesh
    >>> m = np.zeros((3, 1, 4, 4), np.float32)  # matrices: glossy, which needs the bake's material
    >>> upload_bake(None, Bake(v, v, f, m, 2, "shadowed", {"shadowed": m}, {}))
    Traceback (most recent call last):
    ValueError: transfer matrices need a glossy material in the bake's meta['material']
    """
    t = bake.transfer if transfer is None else transfer
    if np.ndim(t) == 4:
        material = material_of(bake)
        if material is None:
            raise ValueError("transfer matrices need a glossy material in the bake's meta['material']")
        return GlossyPrtMesh(renderer, bake.positions, bake.normals, bake.faces, t, material)
    if bake.compressed is not None and t is bake.transfer:
        return CpcaPrtMesh(renderer, bake.positions, bake.faces, bake.compressed)
    return PrtMesh(renderer, bake.positions, bake.faces, t)
