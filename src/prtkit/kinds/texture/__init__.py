"""The texture kind: transfer per texel of a UV atlas (docs/texture-space.md): :class:`TextureBake`,
:func:`bake_texture_mesh`, its ``.npz`` and ``.glb`` files (the ``.glb``'s transfer as glTF textures with the
material extension ``PRTKIT_texture_transfer``), :func:`relight_texture_bake`, :func:`lightmap` (and its
KTX 2.0 form, :mod:`prtkit.kinds.texture.ktx2`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .glb import is_texture_bake_file, load_texture_bake, load_texture_glb, save_texture_glb
    from .model import (
        TextureBake,
        bake_texture_mesh,
        lightmap,
        load_texture_npz,
        relight_texture_bake,
        save_texture_npz,
        texture_summary,
        transfer_image,
    )

__all__ = [
    "TextureBake",
    "bake_texture_mesh",
    "is_texture_bake_file",
    "lightmap",
    "load_texture_bake",
    "load_texture_glb",
    "load_texture_npz",
    "relight_texture_bake",
    "save_texture_glb",
    "save_texture_npz",
    "texture_summary",
    "transfer_image",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "glb": "is_texture_bake_file load_texture_bake load_texture_glb save_texture_glb",
            "model": (
                "TextureBake bake_texture_mesh lightmap load_texture_npz relight_texture_bake "
                "save_texture_npz texture_summary transfer_image"
            ),
        },
        __all__,
    )
