"""The defaults and ranges of the geometry stage's parameters, numpy-free (issue 30).

Each value is owned here and read by the code that uses it (``creases``, ``atlas``, ``spheres``) and by
the command line's parsers, which build ``prtkit --help`` without importing numpy (docs/architecture.md,
rule 3).

>>> from prtkit.geometry.params import CREASE_ANGLE_RANGE, DEFAULT_CREASE_ANGLE
>>> CREASE_ANGLE_RANGE[0] <= DEFAULT_CREASE_ANGLE <= CREASE_ANGLE_RANGE[1]
True
"""

from __future__ import annotations

#: Normals computed for a mesh without its own are split where two faces meet at more than this many
#: degrees (a hard edge), as modelling tools do (Blender's auto smooth: 30, 3ds Max: 45); 180 smooths
#: across every edge.  The one default of ``load_mesh``, ``finish_mesh`` and ``prtkit bake --crease-angle``.
DEFAULT_CREASE_ANGLE = 40.0
#: The crease angles accepted, degrees (inclusive).
CREASE_ANGLE_RANGE = (0.0, 180.0)
#: Texture sizes (texels per side) a texture-space bake accepts (``prtkit bake --texture``).
MIN_TEXTURE, MAX_TEXTURE = 16, 8192
#: Largest sphere count accepted per object (``fit_spheres``, ``prtkit animate --spheres``).
MAX_SPHERES = 256
