"""Transfer: how light from every direction becomes exit radiance, per vertex (the bakers).

Diffuse transfer vectors (unshadowed, shadowed, interreflected), glossy transfer
matrices, subsurface (dipole) transfer, Haar-wavelet transfer (Ng 2003); the shared ray patterns and block tracer.
Each baker returns a :class:`TransferResult` (arrays); :func:`prtkit.kinds.sh.bake_mesh`
assembles the :class:`prtkit.kinds.sh.Bake` that files hold.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .diffuse import bake_diffuse, interreflect, unshadowed_transfer
    from .glossy import GLOSSY_MODES, GLOSSY_ORDERS, bake_glossy, check_glossy_order, hemisphere_matrix
    from .material import LOBES, GlossyMaterial, parse_lobe
    from .options import (
        CHANNELS,
        GLOSSY_ORDER,
        MAX_BAKE_ORDER,
        MODES,
        ORDER,
        RESULT_FIELDS,
        BakeOptions,
        Range,
        TransferResult,
        result_fields,
    )
    from .sampling import hemisphere_pattern, uniform_hemisphere_pattern, vertex_frames
    from .subsurface import PRESETS, Dipole, bake_subsurface, scatter_transfer, vertex_thickness
    from .tracing import Tracer, run_blocks, vertex_albedo, vertex_blocks
    from .wavelet import WaveletTransferResult, bake_wavelet, transfer_cubes, unshadowed_cubes

__all__ = [
    "CHANNELS",
    "MAX_BAKE_ORDER",
    "MODES",
    "ORDER",
    "RESULT_FIELDS",
    "Range",
    "result_fields",
    "BakeOptions",
    "TransferResult",
    "bake_diffuse",
    "interreflect",
    "unshadowed_transfer",
    "GLOSSY_MODES",
    "GLOSSY_ORDER",
    "GLOSSY_ORDERS",
    "bake_glossy",
    "check_glossy_order",
    "hemisphere_matrix",
    "LOBES",
    "GlossyMaterial",
    "parse_lobe",
    "hemisphere_pattern",
    "uniform_hemisphere_pattern",
    "vertex_frames",
    "PRESETS",
    "Dipole",
    "bake_subsurface",
    "scatter_transfer",
    "vertex_thickness",
    "Tracer",
    "run_blocks",
    "vertex_albedo",
    "vertex_blocks",
    "WaveletTransferResult",
    "bake_wavelet",
    "transfer_cubes",
    "unshadowed_cubes",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "diffuse": "bake_diffuse interreflect unshadowed_transfer",
        "glossy": "GLOSSY_MODES GLOSSY_ORDERS bake_glossy check_glossy_order hemisphere_matrix",
        "material": "LOBES GlossyMaterial parse_lobe",
        "options": (
            "CHANNELS GLOSSY_ORDER MAX_BAKE_ORDER MODES ORDER RESULT_FIELDS BakeOptions Range "
            "TransferResult result_fields"
        ),
        "sampling": "hemisphere_pattern uniform_hemisphere_pattern vertex_frames",
        "subsurface": "PRESETS Dipole bake_subsurface scatter_transfer vertex_thickness",
        "tracing": "Tracer run_blocks vertex_albedo vertex_blocks",
        "wavelet": "WaveletTransferResult bake_wavelet transfer_cubes unshadowed_cubes",
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
