"""The dynamic kind's defaults, numpy-free (issue 30): read by :mod:`.scene` and by the command line's
parsers, which build ``prtkit --help`` without importing numpy.

>>> from prtkit.kinds.dynamic.params import DEFAULT_SPHERES
>>> DEFAULT_SPHERES
4
"""

from __future__ import annotations

#: Blocker spheres per closed object when none are given (:func:`.scene.prepare_scene`, ``prtkit animate --spheres``).
DEFAULT_SPHERES = 4
