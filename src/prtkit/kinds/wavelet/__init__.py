"""The wavelet kind: sparse quantised Haar-wavelet transfer on the cube (Ng, Ramamoorthi & Hanrahan 2003;
docs/wavelet.md): :class:`WaveletBake`, :func:`bake_wavelet_mesh`, its files, :func:`relight_wavelet_bake`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .build import bake_wavelet_mesh
    from .files import load_wavelet_npz, save_colored_glb, save_wavelet_npz
    from .glb import is_wavelet_glb, load_wavelet_glb, save_wavelet_glb
    from .model import WaveletBake, validate_wavelet, wavelet_summary
    from .params import DEFAULT_TERMS
    from .relight import relight_wavelet_bake, resolve_wavelet_light

__all__ = [
    "DEFAULT_TERMS",
    "WaveletBake",
    "bake_wavelet_mesh",
    "is_wavelet_glb",
    "load_wavelet_glb",
    "load_wavelet_npz",
    "relight_wavelet_bake",
    "resolve_wavelet_light",
    "save_colored_glb",
    "save_wavelet_glb",
    "save_wavelet_npz",
    "validate_wavelet",
    "wavelet_summary",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "build": "bake_wavelet_mesh",
            "files": "load_wavelet_npz save_colored_glb save_wavelet_npz",
            "glb": "is_wavelet_glb load_wavelet_glb save_wavelet_glb",
            "model": "WaveletBake validate_wavelet wavelet_summary",
            "params": "DEFAULT_TERMS",
            "relight": "relight_wavelet_bake resolve_wavelet_light",
        },
        __all__,
    )
