"""Rendering: the CPU relight path (exit radiance = T . L) and, later, offscreen GL."""

from .relight import relight, resolve_light

__all__ = ["relight", "resolve_light"]
