"""The wavelet kind's defaults, numpy-free (issue 30): read by :mod:`.relight` and by the command line's
parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.kinds.wavelet.params import DEFAULT_TERMS
>>> DEFAULT_TERMS
200
"""

from __future__ import annotations

#: Light terms kept when relighting a wavelet bake from an environment map (at most 6 N^2).
DEFAULT_TERMS = 200
