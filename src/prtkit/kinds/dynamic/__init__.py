"""The dynamic-scene kind, derived from SH: a glTF scene whose moving blockers shadow by SH exponentiation
and whose local lights shade by SH gradients (Ren et al. 2006, Annen et al. 2004; docs/dynamic.md).
"""

from .scene import animate_scene, prepare_scene

__all__ = ["animate_scene", "prepare_scene"]
