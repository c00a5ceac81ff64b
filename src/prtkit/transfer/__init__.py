"""The PRT baker: per-vertex transfer (diffuse: unshadowed, shadowed, interreflected)."""

from .diffuse import (MAX_BAKE_ORDER, MODES, BakeOptions, BakeResult, bake_diffuse, hemisphere_pattern, interreflect,
                      unshadowed_transfer)

__all__ = ["MAX_BAKE_ORDER", "MODES", "BakeOptions", "BakeResult", "bake_diffuse", "hemisphere_pattern", "interreflect",
           "unshadowed_transfer"]
