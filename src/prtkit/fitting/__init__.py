"""Basis fitting: least squares, orthogonal projection, and lossy coefficient compression.

Seed chapter 2 ("基底変換とデータ圧縮"): represent sampled data g_k as a linear
combination Σ_t c_t f_t(x_k) of basis functions, find the c_t by least squares
(normal equations, QR or SVD: :mod:`.lstsq`) or, for an orthogonal family, by
projection with no inverse (:mod:`.orthogonal`), then compress the
coefficients by truncation or quantisation (:mod:`.quantize`).  The user guide
is docs/fitting.md.
"""

from __future__ import annotations

import sys
import types
from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .bases import CosPower, Monomial, cos_power_basis, design_matrix, evaluate, polynomial_basis
    from .lstsq import (
        COND_WARN_THRESHOLD,
        METHODS,
        FitResult,
        IllConditionedWarning,
        fit,
        fit_line_seed,
        line_normal_matrix,
        normal_equations,
    )
    from .orthogonal import (
        FAMILIES,
        MAX_FUNCTIONS,
        MAX_NODES,
        ORTHO_TOL,
        NotOrthogonalWarning,
        OrthogonalFamily,
        get_family,
        gram,
        project,
        project_function,
        reconstruct,
    )
    from .quantize import MODES as QUANTIZE_MODES
    from .quantize import CompressionResult, dequantize, quantize, truncate_first, truncate_largest

__all__ = [
    "CosPower",
    "Monomial",
    "cos_power_basis",
    "design_matrix",
    "evaluate",
    "polynomial_basis",
    "COND_WARN_THRESHOLD",
    "METHODS",
    "FitResult",
    "IllConditionedWarning",
    "fit",
    "fit_line_seed",
    "line_normal_matrix",
    "normal_equations",
    "FAMILIES",
    "MAX_FUNCTIONS",
    "MAX_NODES",
    "ORTHO_TOL",
    "NotOrthogonalWarning",
    "OrthogonalFamily",
    "get_family",
    "gram",
    "project",
    "project_function",
    "reconstruct",
    "QUANTIZE_MODES",
    "CompressionResult",
    "dequantize",
    "quantize",
    "truncate_first",
    "truncate_largest",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "bases": "CosPower Monomial cos_power_basis design_matrix evaluate polynomial_basis",
        "lstsq": (
            "COND_WARN_THRESHOLD METHODS FitResult IllConditionedWarning fit fit_line_seed "
            "line_normal_matrix normal_equations"
        ),
        "orthogonal": (
            "FAMILIES MAX_FUNCTIONS MAX_NODES ORTHO_TOL NotOrthogonalWarning OrthogonalFamily "
            "get_family gram project project_function reconstruct"
        ),
        "quantize": "QUANTIZE_MODES CompressionResult dequantize quantize truncate_first truncate_largest",
    }.items()
    for name in names.split()
}
#: public name -> its name in the submodule, where the two differ.
_RENAMED = {"QUANTIZE_MODES": "MODES"}

#: public names that are also submodules: the name stays the function, as an eager import left it,
#: not the submodule that the import system would set on the package when it loads.
_SHADOWED = frozenset({"quantize"})


class _Package(types.ModuleType):
    def __setattr__(self, name: str, value: object) -> None:
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), _RENAMED.get(name, name))
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
