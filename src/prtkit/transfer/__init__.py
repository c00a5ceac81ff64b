"""The PRT baker: per-vertex transfer (diffuse vectors, glossy matrices; unshadowed, shadowed, interreflected)."""

from .diffuse import (
    MAX_BAKE_ORDER,
    MODES,
    BakeOptions,
    BakeResult,
    bake_diffuse,
    hemisphere_pattern,
    interreflect,
    unshadowed_transfer,
)
from .glossy import GLOSSY_ORDERS, GlossyMaterial, bake_glossy, parse_lobe

__all__ = [
    "MAX_BAKE_ORDER",
    "MODES",
    "BakeOptions",
    "BakeResult",
    "bake_diffuse",
    "hemisphere_pattern",
    "interreflect",
    "unshadowed_transfer",
    "GLOSSY_ORDERS",
    "GlossyMaterial",
    "bake_glossy",
    "parse_lobe",
]
