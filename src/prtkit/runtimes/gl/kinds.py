"""The GPU mesh of each bake kind: one entry per kind, keyed by the registry's kind name.

:func:`upload_any_bake` asks the registry for an in-memory bake's kind (:func:`prtkit.kinds.kind_for`) and
uploads it with that kind's mesh class: SH transfer vectors, matrices or CPCA (:func:`upload_bake`), transfer
per texel (:class:`TexturePrtMesh`, per-pixel shading), zonal lobes (:class:`LdprtGpuMesh`, skinned in the
vertex shader), and a wavelet bake as a :class:`ColorMesh` (relit on the CPU: its radiance is the "light"
given at draw time).  A new kind adds one entry to :data:`UPLOADERS`.
"""

from __future__ import annotations

from collections.abc import Callable

from ...kinds.registry import kind_for
from .bake_gl import upload_bake
from .color_gl import ColorMesh
from .gpu_mesh import GpuMesh
from .ldprt_gl import LdprtGpuMesh
from .texture_gl import TexturePrtMesh
from .wavelet_glossy_gl import WaveletGlossyMesh

#: kind name -> uploader(renderer, bake, transfer set or None) -> GpuMesh
UPLOADERS: dict[str, Callable[..., GpuMesh]] = {
    "sh": lambda r, bake, transfer: upload_bake(r, bake, transfer),
    "texture": lambda r, bake, transfer: TexturePrtMesh(r, bake),
    "ldprt": lambda r, bake, transfer: LdprtGpuMesh(r, bake),
    "wavelet": lambda r, bake, transfer: ColorMesh(r, bake.positions, bake.faces),
    # Drawn with its row radiances T_k . L as the light, shaded toward the eye each frame.
    "wavelet_glossy": lambda r, bake, transfer: WaveletGlossyMesh(r, bake),
}


def upload_any_bake(renderer, bake, transfer=None) -> GpuMesh:
    """``bake`` of any kind on ``renderer``'s GPU with its kind's mesh class (``transfer``: an SH bake's set).

    ValueError naming the kind for a kind with no GPU mesh (a dynamic scene is drawn by its frames).

    >>> import numpy as np
    >>> from prtkit.kinds.sh.model import Bake
    >>> from prtkit.runtimes.gl import OffscreenRenderer
    >>> v, f, t = np.eye(3), np.array([[0, 1, 2]]), np.zeros((3, 3, 9), np.float32)
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     print(type(upload_any_bake(r, Bake(v, v, f, t, 3, "unshadowed", {"unshadowed": t}, {}))).__name__)
    PrtMesh
    """
    name = kind_for(bake).name
    if name not in UPLOADERS:
        raise ValueError(f"bake: a {name} bake has no GPU mesh")
    return UPLOADERS[name](renderer, bake, transfer)


__all__ = ["UPLOADERS", "upload_any_bake"]
