"""The wavelet kind: sparse quantised Haar-wavelet transfer on the cube (Ng, Ramamoorthi & Hanrahan 2003;
docs/wavelet.md): :class:`WaveletBake`, :func:`bake_wavelet_mesh`, its files, :func:`relight_wavelet_bake`.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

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

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "build": "bake_wavelet_mesh",
        "files": "load_wavelet_npz save_colored_glb save_wavelet_npz",
        "glb": "is_wavelet_glb load_wavelet_glb save_wavelet_glb",
        "model": "WaveletBake validate_wavelet wavelet_summary",
        "params": "DEFAULT_TERMS",
        "relight": "relight_wavelet_bake resolve_wavelet_light",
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
