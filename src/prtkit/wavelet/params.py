"""The choices of the wavelet basis's parameters, numpy-free (issue 30): read by :mod:`.sparse` and by the
command line's parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.wavelet.params import BITS
>>> BITS
(6, 7, 8, 16, 32)
"""

from __future__ import annotations

#: Quantisation bits per coefficient a sparse transfer may have (32: float32, unquantised).
BITS = (6, 7, 8, 16, 32)
