"""SH lights for engines: their SH bases and orders (:mod:`.engine_bases`) and their files (:mod:`.exports`:
three.js ``LightProbe`` JSON, Filament cmgen ``sh.txt``, Unity ``SphericalHarmonicsL2``; docs/engine-exports.md)."""

from .engine_bases import ENGINE_ORDER, engine_map
from .exports import (
    EXPORT_FORMATS,
    dropped_bands,
    export_text,
    filament_coefficients,
    three_coefficients,
    to_engine_order,
    to_filament,
    to_three,
    to_unity,
    to_unity_csharp,
    unity_coefficients,
)

__all__ = [
    "ENGINE_ORDER",
    "EXPORT_FORMATS",
    "dropped_bands",
    "engine_map",
    "export_text",
    "filament_coefficients",
    "three_coefficients",
    "to_engine_order",
    "to_filament",
    "to_three",
    "to_unity",
    "to_unity_csharp",
    "unity_coefficients",
]
