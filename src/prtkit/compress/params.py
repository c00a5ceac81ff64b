"""The defaults of compression's parameters, numpy-free (issue 30): read by :mod:`.cpca` and by the command
line's parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.compress.params import ITERATIONS
>>> ITERATIONS
20
"""

from __future__ import annotations

#: CPCA iterations by default (Sloan et al. 2003, section 3: a few tens suffice); prtkit compress reads it.
ITERATIONS = 20
