"""The glossy wavelet kind: separable-BRDF transfer rows in the Haar-wavelet cube basis (Liu, Sloan, Shum &
Snyder 2004; Wang, Tran & Luebke 2004; docs/wavelet.md): :class:`WaveletGlossyBake`,
:func:`bake_wavelet_glossy_mesh`, its .npz and the viewer's .glb, :func:`relight_wavelet_glossy_bake` (and
the row radiances :func:`wavelet_glossy_rows` that ``prtkit render`` shades per frame), CPCA per row set
(:func:`compress_wavelet_glossy_bake`).
"""

from .bake import bake_wavelet_glossy_mesh
from .compress import compress_wavelet_glossy_bake
from .files import load_wavelet_glossy_npz, save_wavelet_glossy_npz
from .glb import load_wavelet_glossy_glb, save_wavelet_glossy_glb
from .model import WaveletGlossyBake, validate_wavelet_glossy, wavelet_glossy_summary
from .relight import relight_wavelet_glossy_bake, wavelet_glossy_rows

__all__ = [
    "WaveletGlossyBake",
    "bake_wavelet_glossy_mesh",
    "compress_wavelet_glossy_bake",
    "load_wavelet_glossy_glb",
    "load_wavelet_glossy_npz",
    "relight_wavelet_glossy_bake",
    "save_wavelet_glossy_glb",
    "save_wavelet_glossy_npz",
    "validate_wavelet_glossy",
    "wavelet_glossy_rows",
    "wavelet_glossy_summary",
]
