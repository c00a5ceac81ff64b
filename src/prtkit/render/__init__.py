"""Rendering: the CPU relight paths (diffuse T . L; glossy, view-dependent, from M L) and offscreen GL."""

from .glossy import relight_glossy, relight_glossy_bake
from .relight import relight, relight_bake, resolve_light

__all__ = ["relight", "relight_bake", "resolve_light", "relight_glossy", "relight_glossy_bake"]
