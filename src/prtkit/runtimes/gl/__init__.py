"""Rendering on the GPU: offscreen OpenGL (EGL) of PRT meshes with the GLSL shared with the web viewer.

* :class:`OffscreenRenderer` with :class:`PrtMesh` (diffuse T . L), :class:`GlossyPrtMesh`
  (transfer matrices, view dependent) and :class:`CpcaPrtMesh` (CPCA-compressed, drawn compressed),
  :class:`ColorMesh` (per-vertex radiance from the CPU: wavelet bakes).
* :mod:`.camera` -- :class:`Camera`, :func:`orbit_camera`, :func:`turntable_yaws`.
* :mod:`.shaders` -- :func:`shader_source`: ``#include`` and ``#version`` handling.
* :mod:`.textures` -- texel packing of transfer and light.
* :func:`upload_bake` -- a bake on the GPU with the mesh class that draws it; :func:`upload_any_bake` also
  takes a texture bake (:class:`TexturePrtMesh`, per-pixel shading from transfer textures).
* :func:`tone_map` -- the display transform (the numpy twin of shaders/tonemap.glsl).

The CPU twins (the same numbers without a GPU) are in :mod:`prtkit.relight`; docs/rendering.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .bake_gl import upload_bake
    from .camera import (
        AUTO_PITCH,
        AUTO_YAW,
        DEFAULT_FOV,
        Camera,
        bounding_sphere,
        look_at,
        orbit_camera,
        perspective,
        turntable_yaws,
    )
    from .color_gl import ColorMesh
    from .cpca_gl import CpcaPrtMesh
    from .gl import OffscreenRenderer, PrtMesh, create_context
    from .glossy_gl import GlossyPrtMesh
    from .gpu_mesh import GpuMesh
    from .kinds import UPLOADERS, upload_any_bake
    from .shaders import resolve_includes, shader_source
    from .texture_gl import TexturePrtMesh
    from .textures import TRANSFER_TEXTURE_WIDTH, pack_light, pack_transfer, transfer_texture
    from .tonemap import tone_map

__all__ = [
    "UPLOADERS",
    "upload_bake",
    "AUTO_PITCH",
    "AUTO_YAW",
    "DEFAULT_FOV",
    "Camera",
    "bounding_sphere",
    "look_at",
    "orbit_camera",
    "perspective",
    "turntable_yaws",
    "ColorMesh",
    "CpcaPrtMesh",
    "OffscreenRenderer",
    "PrtMesh",
    "create_context",
    "GlossyPrtMesh",
    "TexturePrtMesh",
    "upload_any_bake",
    "GpuMesh",
    "resolve_includes",
    "shader_source",
    "TRANSFER_TEXTURE_WIDTH",
    "pack_light",
    "pack_transfer",
    "transfer_texture",
    "tone_map",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "bake_gl": "upload_bake",
            "camera": (
                "AUTO_PITCH AUTO_YAW DEFAULT_FOV Camera bounding_sphere look_at orbit_camera perspective turntable_yaws"
            ),
            "color_gl": "ColorMesh",
            "cpca_gl": "CpcaPrtMesh",
            "gl": "OffscreenRenderer PrtMesh create_context",
            "glossy_gl": "GlossyPrtMesh",
            "gpu_mesh": "GpuMesh",
            "kinds": "UPLOADERS upload_any_bake",
            "shaders": "resolve_includes shader_source",
            "texture_gl": "TexturePrtMesh",
            "textures": "TRANSFER_TEXTURE_WIDTH pack_light pack_transfer transfer_texture",
            "tonemap": "tone_map",
        },
        __all__,
    )
