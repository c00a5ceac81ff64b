"""Spherical harmonics core: evaluation, projection, rotation, convolution, products.

Conventions are in docs/conventions.md; the short version: real orthonormal
SH, index k = l(l+1)+m, no Condon-Shortley phase, glTF frame with +Y as the
polar axis, band 1 proportional to (x, y, z).
"""

from __future__ import annotations

import sys
import types
from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from ._checks import check_order, check_rotation, order_of
    from .basis import MAX_ORDER, band_of, bands, eval_basis, project, reconstruct, sh_index
    from .convolution import clamped_cosine, convolve, factors_from_zonal, funk_hecke, phong, window, zonal_from_factors
    from .exponentiation import exp_sh, log_visibility_table
    from .frames import GLTF_TO_ZUP, ZUP_TO_GLTF, axis_angle, euler_yxz, gltf_to_zup, zup_to_gltf
    from .params import FIT_ITERATIONS
    from .product import MAX_PRODUCT_ORDER, gaunt_tensor, product, product_matrix
    from .rotation import euler_yxy_matrix, rotate, rotate_about_up, rotate_euler_yxy, rotate_zonal, rotation_matrix
    from .sampling import SampleSet, fibonacci, from_weighted, gauss_legendre, stratified
    from .sphere_blockers import sphere_log_visibility, sphere_visibility, sphere_visibility_product
    from .zonal import band_scale, single_lobe_coeffs, solve_coeffs, zh_to_sh
    from .zonal_fit import MAX_LOBES, ZonalFit, fit_zonal, normal_aligned_fit

__all__ = [
    "FIT_ITERATIONS",
    "check_order",
    "check_rotation",
    "MAX_ORDER",
    "MAX_PRODUCT_ORDER",
    "band_of",
    "bands",
    "eval_basis",
    "project",
    "reconstruct",
    "order_of",
    "sh_index",
    "clamped_cosine",
    "convolve",
    "factors_from_zonal",
    "funk_hecke",
    "phong",
    "window",
    "zonal_from_factors",
    "exp_sh",
    "log_visibility_table",
    "sphere_log_visibility",
    "sphere_visibility",
    "sphere_visibility_product",
    "GLTF_TO_ZUP",
    "ZUP_TO_GLTF",
    "axis_angle",
    "euler_yxz",
    "gltf_to_zup",
    "zup_to_gltf",
    "gaunt_tensor",
    "product",
    "product_matrix",
    "rotate",
    "rotate_about_up",
    "rotate_zonal",
    "rotation_matrix",
    "rotate_euler_yxy",
    "euler_yxy_matrix",
    "SampleSet",
    "fibonacci",
    "from_weighted",
    "gauss_legendre",
    "stratified",
    "band_scale",
    "single_lobe_coeffs",
    "solve_coeffs",
    "zh_to_sh",
    "MAX_LOBES",
    "ZonalFit",
    "fit_zonal",
    "normal_aligned_fit",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "_checks": "check_order check_rotation order_of",
        "basis": "MAX_ORDER band_of bands eval_basis project reconstruct sh_index",
        "convolution": "clamped_cosine convolve factors_from_zonal funk_hecke phong window zonal_from_factors",
        "exponentiation": "exp_sh log_visibility_table",
        "frames": "GLTF_TO_ZUP ZUP_TO_GLTF axis_angle euler_yxz gltf_to_zup zup_to_gltf",
        "product": "MAX_PRODUCT_ORDER gaunt_tensor product product_matrix",
        "rotation": "euler_yxy_matrix rotate rotate_about_up rotate_euler_yxy rotate_zonal rotation_matrix",
        "sampling": "SampleSet fibonacci from_weighted gauss_legendre stratified",
        "sphere_blockers": "sphere_log_visibility sphere_visibility sphere_visibility_product",
        "zonal": "band_scale single_lobe_coeffs solve_coeffs zh_to_sh",
        "params": "FIT_ITERATIONS",
        "zonal_fit": "MAX_LOBES ZonalFit fit_zonal normal_aligned_fit",
    }.items()
    for name in names.split()
}

#: public names that are also submodules: the name stays the function, as an eager import left it,
#: not the submodule that the import system would set on the package when it loads.
_SHADOWED = frozenset({"product"})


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
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
