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
