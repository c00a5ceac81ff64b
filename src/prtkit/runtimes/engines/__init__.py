"""SH lights for engines: their SH bases and orders (:mod:`.engine_bases`) and their files (:mod:`.exports`:
three.js ``LightProbe`` JSON, Filament cmgen ``sh.txt``, Unity ``SphericalHarmonicsL2``; docs/engine-exports.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .engine_bases import ENGINE_ORDER, engine_map
    from .exports import (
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
    from .params import EXPORT_FORMATS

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "engine_bases": "ENGINE_ORDER engine_map",
            "params": "EXPORT_FORMATS",
            "exports": (
                "dropped_bands export_text filament_coefficients three_coefficients to_engine_order "
                "to_filament to_three to_unity to_unity_csharp unity_coefficients"
            ),
        },
        __all__,
    )
