"""Rendering: the CPU relight path (exit radiance = T . L) and, later, offscreen GL."""

from .relight import relight, relight_bake, resolve_light

__all__ = ["relight", "relight_bake", "resolve_light"]
