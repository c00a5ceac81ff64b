"""What every bake file records, whatever its kind: the SH convention, the format name and version, the suffixes.

Every kind's files write ``format``, ``version`` and ``convention`` (docs/format-bake.md); the basis names
are what a ``.npz``'s ``basis`` member holds.
"""

CONVENTION = "prtkit-sh-v1"
FORMAT = "prtkit-bake"
VERSION = 1
BAKE_SUFFIXES = (".npz", ".glb")
BASIS_SH = "sh"
BASIS_WAVELET = "wavelet"
