"""The defaults, ranges and choices of the lights' parameters, numpy-free (issue 30).

Read by :mod:`.checks`, :mod:`.envmap` and :mod:`.preview` and by the command line's parsers, which
build ``prtkit --help`` without importing numpy.

>>> from prtkit.lights.params import DEFAULT_LIGHT_ORDER, MAX_LIGHT_ORDER
>>> 1 <= DEFAULT_LIGHT_ORDER <= MAX_LIGHT_ORDER
True
"""

from __future__ import annotations

#: Highest SH order a light is projected at.
MAX_LIGHT_ORDER = 16
#: The SH order of a light when none is given (the analytic lights, ``prtkit light --order``).
DEFAULT_LIGHT_ORDER = 3
#: Layouts of an environment map (``load_environment(layout=...)``, ``prtkit light --layout``).
LAYOUTS = ("auto", "equirect", "cross-h", "cross-v", "faces")
#: Largest preview panel height: the picture is built in float64 (about 0.9 GB at 1024; memory grows as
#: height**2).
MAX_PREVIEW_HEIGHT = 1024
