"""Transfer: how light from every direction becomes exit radiance, per vertex (the bakers).

Diffuse transfer vectors (unshadowed, shadowed, interreflected), glossy transfer
matrices, subsurface (dipole) transfer, Haar-wavelet transfer (Ng 2003); the shared ray patterns and block tracer.
Each baker returns a :class:`TransferResult` (arrays); :func:`prtkit.kinds.sh.bake_mesh`
assembles the :class:`prtkit.kinds.sh.Bake` that files hold.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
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
        },
        __all__,
    )
