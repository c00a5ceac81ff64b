"""Compression of transfer: PCA, VQ and clustered PCA (Sloan et al. 2003), rendered from the compressed form."""

from .cpca import BITS, ITERATIONS, CompressedTransfer, compress_transfer, cpca, validate_compressed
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
