"""Basis fitting: least squares, orthogonal projection, and lossy coefficient compression.

Seed chapter 2 ("基底変換とデータ圧縮"): represent sampled data g_k as a linear
combination Σ_t c_t f_t(x_k) of basis functions, find the c_t by least squares
(normal equations, QR or SVD: :mod:`.lstsq`) or, for an orthogonal family, by
projection with no inverse (:mod:`.orthogonal`), then compress the
coefficients by truncation or quantisation (:mod:`.quantize`).  The user guide
is docs/fitting.md.
"""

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
