"""Spherical harmonics core: evaluation, projection, rotation, convolution, products.

Conventions are in docs/conventions.md; the short version: real orthonormal
SH, index k = l(l+1)+m, no Condon-Shortley phase, glTF frame with +Y as the
polar axis, band 1 proportional to (x, y, z).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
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
        },
        __all__,
        shadowed={"product"},  # names that are also submodules: they stay the function
    )
