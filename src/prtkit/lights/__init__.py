"""Lighting in SH: environment maps and analytic lights, as radiance coefficients (order**2, 3)."""

from .envmap import (FACE_NAMES, LAYOUTS, Environment, cube_directions, cube_texel_solid_angles,
                     direction_to_cube, direction_to_equirect, equirect_directions,
                     equirect_row_solid_angles, load_environment, sample_cube, sample_equirect,
                     to_cube, to_equirect)
from .projection import MAX_LIGHT_ORDER, project_cube, project_environment, project_equirect

__all__ = [
    "FACE_NAMES", "LAYOUTS", "Environment", "cube_directions", "cube_texel_solid_angles",
    "direction_to_cube", "direction_to_equirect", "equirect_directions", "equirect_row_solid_angles",
    "load_environment", "sample_cube", "sample_equirect", "to_cube", "to_equirect",
    "MAX_LIGHT_ORDER", "project_cube", "project_environment", "project_equirect",
]
