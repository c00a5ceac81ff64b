"""The SH kind's ranges, numpy-free (issue 30): read by :mod:`.adaptive` and by the command line's parsers,
which build ``prtkit --help`` without importing numpy.

>>> from prtkit.kinds.sh.params import MAX_SUBDIV
>>> 4**MAX_SUBDIV
16777216
"""

from __future__ import annotations

#: Largest ``max_subdiv``: each level may quadruple the faces it touches (4**12 = 16.8 million).
MAX_SUBDIV = 12
