"""The wavelet kind: sparse quantised Haar-wavelet transfer on the cube (Ng, Ramamoorthi & Hanrahan 2003;
docs/wavelet.md): :class:`WaveletBake`, :func:`bake_wavelet_mesh`, its files, :func:`relight_wavelet_bake`.
"""

from .build import bake_wavelet_mesh
from .files import load_wavelet_npz, save_colored_glb, save_wavelet_npz
from .glb import is_wavelet_glb, load_wavelet_glb, save_wavelet_glb
from .model import WaveletBake, validate_wavelet, wavelet_summary
from .relight import DEFAULT_TERMS, relight_wavelet_bake, resolve_wavelet_light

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
