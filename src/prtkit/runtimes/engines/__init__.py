"""SH lights for engines: their SH bases and orders (:mod:`.engine_bases`) and their files (:mod:`.exports`:
three.js ``LightProbe`` JSON, Filament cmgen ``sh.txt``, Unity ``SphericalHarmonicsL2``; docs/engine-exports.md)."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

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

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "engine_bases": "ENGINE_ORDER engine_map",
        "params": "EXPORT_FORMATS",
        "exports": (
            "dropped_bands export_text filament_coefficients three_coefficients to_engine_order "
            "to_filament to_three to_unity to_unity_csharp unity_coefficients"
        ),
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
