"""What every bake kind shares: the format names and the SH convention (:mod:`.meta`), the mesh and
metadata members of a ``.npz`` (:mod:`.members`), CPCA blocks in ``.npz`` and ``.glb`` (:mod:`.cpca_blocks`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "meta": "BAKE_SUFFIXES BASIS_SH BASIS_WAVELET CONVENTION FORMAT VERSION",
        },
        __all__,
    )
