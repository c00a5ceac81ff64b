"""The SH kind: per-vertex transfer vectors (diffuse) or matrices (glossy) in real spherical harmonics,
dense or CPCA-compressed (Sloan, Kautz & Snyder 2002; Sloan et al. 2003).

:class:`Bake`, :func:`bake_mesh`, :func:`bake_adaptive` (docs/adaptive.md), :func:`compress_bake`, the ``.npz``
and ``.glb`` layouts (docs/format-bake.md), :func:`relight_bake`, :func:`relight_glossy_bake`, :func:`resolve_light`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .adaptive import AdaptiveLevel, bake_adaptive
    from .build import bake_mesh
    from .compressed import compress_bake
    from .glb import load_glb, save_glb
    from .model import Bake, is_matrix_bake, material_of, validate
    from .npz import load_npz, save_npz
    from .relight import check_sh_light, relight_bake, relight_glossy_bake, resolve_light

__all__ = [
    "AdaptiveLevel",
    "Bake",
    "bake_adaptive",
    "bake_mesh",
    "check_sh_light",
    "compress_bake",
    "is_matrix_bake",
    "load_glb",
    "load_npz",
    "material_of",
    "relight_bake",
    "relight_glossy_bake",
    "resolve_light",
    "save_glb",
    "save_npz",
    "validate",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "adaptive": "AdaptiveLevel bake_adaptive",
            "build": "bake_mesh",
            "compressed": "compress_bake",
            "glb": "load_glb save_glb",
            "model": "Bake is_matrix_bake material_of validate",
            "npz": "load_npz save_npz",
            "relight": "check_sh_light relight_bake relight_glossy_bake resolve_light",
        },
        __all__,
    )
