"""The wavelet shadow fields' defaults, numpy-free (issue 30): read by :mod:`.wavelet_fields` and by the command
line's parsers (``prtkit animate --basis wavelet``), which build ``prtkit --help`` without importing numpy.

>>> from prtkit.kinds.dynamic.wavelet_params import BASES, DEFAULT_FIELD_TERMS, DEFAULT_LIGHT_TERMS
>>> BASES, DEFAULT_FIELD_TERMS, DEFAULT_LIGHT_TERMS
(('sh', 'wavelet'), 128, 200)
"""

from __future__ import annotations

#: The bases of ``prtkit animate --shadows fields``: SH occlusion fields or Haar wavelets on the cube.
BASES = ("sh", "wavelet")
#: Cube size N of the wavelet fields, the light and the receivers' transfer (a power of two 2..64).
DEFAULT_WAVELET_CUBE_SIZE = 16
#: Haar coefficients kept per sample point of a wavelet occlusion field (1..6 N^2).
DEFAULT_FIELD_TERMS = 128
#: Light terms kept (the K-term wavelet light, Ng 2003; at most 6 N^2), as ``prtkit relight`` of wavelet bakes.
DEFAULT_LIGHT_TERMS = 200
#: Bake modes of the receivers' own wavelet transfer (their self-shadowing); interreflection is not offered.
WAVELET_MODES = ("unshadowed", "shadowed")
#: Rays per texel side of a wavelet *source* field (at least; the occlusion fields take 2): a small lamp's power
#: is a sum over its few texels, and 2 x 2 rays leave it 5-18 % off at 5 radii (4 x 4: within 2 %; tested).
SOURCE_SUB = 4
