"""Basis fitting: least squares, orthogonal projection, and lossy coefficient compression.

Seed chapter 2 ("基底変換とデータ圧縮"): represent sampled data g_k as a linear
combination Σ_t c_t f_t(x_k) of basis functions, find the c_t by least squares
(normal equations, QR or SVD: :mod:`.lstsq`) or, for an orthogonal family, by
projection with no inverse (:mod:`.orthogonal`), then compress the
coefficients by truncation or quantisation (:mod:`.quantize`).  The user guide
is docs/fitting.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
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
        },
        __all__,
        shadowed={"quantize"},  # names that are also submodules: they stay the function
        renamed={"QUANTIZE_MODES": "MODES"},
    )
