"""What every bake kind shares: the format names and the SH convention (:mod:`.meta`), the mesh and
metadata members of a ``.npz`` (:mod:`.members`), CPCA blocks in ``.npz`` and ``.glb`` (:mod:`.cpca_blocks`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .meta import BAKE_SUFFIXES, BASIS_SH, BASIS_WAVELET, CONVENTION, FORMAT, VERSION

__all__ = [
    "BAKE_SUFFIXES",
    "BASIS_SH",
    "BASIS_WAVELET",
    "CONVENTION",
    "FORMAT",
    "VERSION",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "meta": "BAKE_SUFFIXES BASIS_SH BASIS_WAVELET CONVENTION FORMAT VERSION",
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
