"""Compression of transfer: PCA, VQ and clustered PCA (Sloan et al. 2003), rendered from the compressed form."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "params": "ITERATIONS",
            "cpca": "BITS CompressedTransfer compress_transfer cpca validate_compressed",
            "pca": "PCAResult pca",
        },
        __all__,
        shadowed={"cpca", "pca"},  # names that are also submodules: they stay the function
    )
