"""The defaults of the SH stage's parameters, numpy-free (issue 30): read by :mod:`.zonal_fit` and by the
command line's parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.sh.params import FIT_ITERATIONS
>>> FIT_ITERATIONS
30
"""

from __future__ import annotations

#: L-BFGS iterations per added lobe by default (fit_zonal, fit_ldprt, prtkit ldprt).
FIT_ITERATIONS = 30
