"""Relighting on the CPU: exit radiance from transfer and an SH light (no files, no GPU).

* :func:`relight` -- diffuse transfer vectors: B = T . L (Sloan, Kautz & Snyder 2002, eq. 2).
* :func:`relight_glossy` -- glossy transfer matrices: B(v) from M L, the clamped
  cosine at n and the lobe at the reflected view direction (Sloan 2002, section 6).
* :func:`shade_shadowed`, :class:`LocalLight` -- dynamic scenes: T . (V * L) by the Gaunt tensor, local lights
  by SH gradients (:mod:`.dynamic`, docs/dynamic.md).
* :func:`relight_wavelet` -- sparse Haar-wavelet transfer times a K-term light (Ng 2003).

Bakes (with their compressed forms) are relit by :func:`prtkit.kinds.sh.relight_bake`;
the GPU twins are in :mod:`prtkit.runtimes.gl`.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .diffuse import relight
    from .dynamic import LocalLight, shade_shadowed
    from .glossy import check_matrices, incident_radiance, reflect, relight_glossy, shade, view_directions
    from .ldprt import ldprt_transfer, relight_ldprt, sh_rotation_relight, world_axes
    from .wavelet import relight_wavelet

__all__ = [
    "LocalLight",
    "shade_shadowed",
    "relight",
    "check_matrices",
    "incident_radiance",
    "reflect",
    "relight_glossy",
    "shade",
    "view_directions",
    "relight_wavelet",
    "ldprt_transfer",
    "relight_ldprt",
    "sh_rotation_relight",
    "world_axes",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "diffuse": "relight",
        "dynamic": "LocalLight shade_shadowed",
        "glossy": "check_matrices incident_radiance reflect relight_glossy shade view_directions",
        "ldprt": "ldprt_transfer relight_ldprt sh_rotation_relight world_axes",
        "wavelet": "relight_wavelet",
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
