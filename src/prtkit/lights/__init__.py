"""Lighting in SH: environment maps and analytic lights, as radiance coefficients (order**2, 3).

* :mod:`.envmap` -- layouts (equirect, cube faces, crosses), direction <-> pixel
  mappings, exact texel solid angles, :func:`load_environment`.
* :mod:`.projection` -- :func:`project_environment` (orders 1..16).
* :mod:`.analytic` -- closed-form :func:`directional`, :func:`cone`,
  :func:`sphere_light`, :func:`hemisphere`, :func:`constant`.
* :mod:`.checks` -- :func:`check_light` (shape and order of an SH light).
* :mod:`.ops` -- rotation, windowing, exposure, irradiance.
* :mod:`.exports` -- the light as three.js ``LightProbe`` JSON, Filament cmgen ``sh.txt``, Unity
  ``SphericalHarmonicsL2`` (docs/engine-exports.md); :mod:`.engine_bases` -- those engines' SH bases.
* :mod:`.io` -- the JSON light file, :func:`save_light` / :func:`load_light`.
* :mod:`.gradient` -- local point / spot / sphere lights in SH with their spatial gradients (Annen 2004).
* :mod:`.wavelet` -- environment maps on the cube in Haar wavelets, top-K terms (Ng 2003).
* :mod:`.preview` -- a picture of map, reconstruction and diffuse response.

Conventions (frame, SH basis, units) are in docs/conventions.md; pixel
mappings in docs/environment-maps.md; the file format in docs/format-light.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .analytic import cap_zonal, cone, constant, diffuse_facing_response, directional, hemisphere, sphere_light
    from .checks import check_light, check_light_order
    from .envmap import (
        FACE_NAMES,
        Environment,
        cube_directions,
        cube_texel_solid_angles,
        direction_to_cube,
        direction_to_equirect,
        equirect_directions,
        equirect_row_solid_angles,
        load_environment,
        sample_cube,
        sample_equirect,
        to_cube,
        to_equirect,
    )
    from .gradient import basis_and_gradient, extrapolate, point_light, sphere_light_local
    from .io import CONVENTION, load_light, save_light
    from .ops import diffuse_exit_radiance, expose, irradiance, parse_window, rotate_light, rotation_from, window_light
    from .params import DEFAULT_LIGHT_ORDER, LAYOUTS, MAX_LIGHT_ORDER
    from .preview import preview_image, write_preview
    from .projection import project_cube, project_environment, project_equirect
    from .wavelet import SparseLight, WaveletLight, cube_light, environment_cube, project_wavelet

__all__ = [
    "basis_and_gradient",
    "extrapolate",
    "point_light",
    "sphere_light_local",
    "DEFAULT_LIGHT_ORDER",
    "MAX_LIGHT_ORDER",
    "check_light",
    "check_light_order",
    "cap_zonal",
    "cone",
    "constant",
    "diffuse_facing_response",
    "directional",
    "hemisphere",
    "sphere_light",
    "FACE_NAMES",
    "LAYOUTS",
    "Environment",
    "cube_directions",
    "cube_texel_solid_angles",
    "direction_to_cube",
    "direction_to_equirect",
    "equirect_directions",
    "equirect_row_solid_angles",
    "load_environment",
    "sample_cube",
    "sample_equirect",
    "to_cube",
    "to_equirect",
    "CONVENTION",
    "load_light",
    "save_light",
    "diffuse_exit_radiance",
    "expose",
    "irradiance",
    "parse_window",
    "rotate_light",
    "rotation_from",
    "window_light",
    "preview_image",
    "write_preview",
    "project_cube",
    "project_environment",
    "project_equirect",
    "SparseLight",
    "WaveletLight",
    "cube_light",
    "environment_cube",
    "project_wavelet",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "analytic": "cap_zonal cone constant diffuse_facing_response directional hemisphere sphere_light",
            "checks": "check_light check_light_order",
            "params": "DEFAULT_LIGHT_ORDER LAYOUTS MAX_LIGHT_ORDER",
            "envmap": (
                "FACE_NAMES Environment cube_directions cube_texel_solid_angles direction_to_cube "
                "direction_to_equirect equirect_directions equirect_row_solid_angles load_environment "
                "sample_cube sample_equirect to_cube to_equirect"
            ),
            "gradient": "basis_and_gradient extrapolate point_light sphere_light_local",
            "io": "CONVENTION load_light save_light",
            "ops": ("diffuse_exit_radiance expose irradiance parse_window rotate_light rotation_from window_light"),
            "preview": "preview_image write_preview",
            "projection": "project_cube project_environment project_equirect",
            "wavelet": "SparseLight WaveletLight cube_light environment_cube project_wavelet",
        },
        __all__,
    )
