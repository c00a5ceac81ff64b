"""Compression of transfer: PCA, VQ and clustered PCA (Sloan et al. 2003), rendered from the compressed form."""

from __future__ import annotations

import sys
import types
from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .cpca import BITS, CompressedTransfer, compress_transfer, cpca, validate_compressed
    from .params import ITERATIONS
    from .pca import PCAResult, pca

__all__ = [
    "BITS",
    "ITERATIONS",
    "CompressedTransfer",
    "compress_transfer",
    "cpca",
    "validate_compressed",
    "PCAResult",
    "pca",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "params": "ITERATIONS",
        "cpca": "BITS CompressedTransfer compress_transfer cpca validate_compressed",
        "pca": "PCAResult pca",
    }.items()
    for name in names.split()
}

#: public names that are also submodules: the name stays the function, as an eager import left it,
#: not the submodule that the import system would set on the package when it loads.
_SHADOWED = frozenset({"cpca", "pca"})


class _Package(types.ModuleType):
    def __setattr__(self, name: str, value: object) -> None:
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
