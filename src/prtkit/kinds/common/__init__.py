"""What every bake kind shares: the format names and the SH convention (:mod:`.meta`), the mesh and
metadata members of a ``.npz`` (:mod:`.members`), CPCA blocks in ``.npz`` and ``.glb`` (:mod:`.cpca_blocks`).
"""

from .meta import BAKE_SUFFIXES, BASIS_SH, BASIS_WAVELET, CONVENTION, FORMAT, VERSION

__all__ = ["BAKE_SUFFIXES", "BASIS_SH", "BASIS_WAVELET", "CONVENTION", "FORMAT", "VERSION"]
