"""The dynamic-scene kind, derived from SH: a glTF scene whose moving blockers shadow by SH exponentiation
and whose local lights shade by SH gradients (Ren et al. 2006, Annen et al. 2004; docs/dynamic.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .scene import animate_scene, prepare_scene

__all__ = [
    "animate_scene",
    "prepare_scene",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "scene": "animate_scene prepare_scene",
        },
        __all__,
    )
