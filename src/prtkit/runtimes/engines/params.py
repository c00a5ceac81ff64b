"""The engine exports' choices, numpy-free (issue 30): read by :mod:`.exports` and by the command line's
parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.runtimes.engines.params import EXPORT_FORMATS
>>> "three" in EXPORT_FORMATS
True
"""

from __future__ import annotations

#: The formats of :func:`prtkit.runtimes.engines.export_text` (``prtkit light --format``; ``prtkit``
#: itself is the light JSON).
EXPORT_FORMATS = ("three", "filament", "filament-radiance", "unity")
