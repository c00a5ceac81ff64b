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

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "diffuse": "relight",
            "dynamic": "LocalLight shade_shadowed",
            "glossy": "check_matrices incident_radiance reflect relight_glossy shade view_directions",
            "ldprt": "ldprt_transfer relight_ldprt sh_rotation_relight world_axes",
            "wavelet": "relight_wavelet",
        },
        __all__,
    )
