"""The texture kind: transfer per texel of a UV atlas (docs/texture-space.md): :class:`TextureBake`,
:func:`bake_texture_mesh`, its ``.npz`` and ``.glb`` files (the ``.glb``'s transfer as glTF textures with the
material extension ``PRTKIT_texture_transfer``), :func:`relight_texture_bake`, :func:`lightmap` (and its
KTX 2.0 form, :mod:`prtkit.kinds.texture.ktx2`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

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

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "glb": "is_texture_bake_file load_texture_bake load_texture_glb save_texture_glb",
        "model": (
            "TextureBake bake_texture_mesh lightmap load_texture_npz relight_texture_bake "
            "save_texture_npz texture_summary transfer_image"
        ),
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
