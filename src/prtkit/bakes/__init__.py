"""Bakes: the one bake model (a mesh with per-vertex transfer and metadata), its files, and relighting it.

* :class:`Bake`, :func:`validate`, :func:`is_matrix_bake`, :func:`material_of` -- the model (docs/format-bake.md).
* :func:`bake_mesh` -- bake a mesh into a Bake (diffuse, glossy or subsurface);
  :func:`compress_bake` -- its CPCA-compressed form.
* :func:`load_bake`, :func:`save_bake` -- ``.npz`` and ``.glb`` files (dense or CPCA-compressed).
* :func:`relight_bake`, :func:`relight_glossy_bake`, :func:`resolve_light` -- exit radiance of a bake
  from the dense or the compressed form, and the light a bake needs.
"""

from .build import bake_mesh
from .compressed import compress_bake
from .files import load_bake, save_bake
from .glb import load_glb, save_glb
from .model import BAKE_SUFFIXES, CONVENTION, FORMAT, VERSION, Bake, is_matrix_bake, material_of, validate
from .npz import load_npz, save_npz
from .relight import relight_bake, relight_glossy_bake, resolve_light

__all__ = [
    "BAKE_SUFFIXES",
    "CONVENTION",
    "FORMAT",
    "VERSION",
    "Bake",
    "bake_mesh",
    "compress_bake",
    "is_matrix_bake",
    "load_bake",
    "load_glb",
    "load_npz",
    "material_of",
    "relight_bake",
    "relight_glossy_bake",
    "resolve_light",
    "save_bake",
    "save_glb",
    "save_npz",
    "validate",
]
