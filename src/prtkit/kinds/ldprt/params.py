"""The LDPRT kind's rasterised self-shadow options, numpy-free: read by :mod:`.raster_shadow` and
:mod:`.animate_raster` and by the command line's parsers, which build ``prtkit --help`` without numpy.

>>> from prtkit.kinds.ldprt.params import DEFAULT_PROXY_FACES, RASTER_PROXY
>>> RASTER_PROXY, DEFAULT_PROXY_FACES
(('none', 'mesh'), 1000)
"""

from __future__ import annotations

#: What stands in for the triangles beyond the cut-off radius: nothing (they cast no shadow), or a coarse
#: copy of the mesh made by vertex clustering of the rest pose (:mod:`prtkit.geometry.cluster`), posed with
#: the mesh (its vertices are mesh vertices) and rasterised for the triangles with no corner within R.
RASTER_PROXY = ("none", "mesh")
#: The coarse copy's triangle budget by default, and the range accepted: each vertex rasterises every far
#: triangle of the copy, so its cost grows as V x proxy_faces (docs/ldprt.md, "Cost").
DEFAULT_PROXY_FACES = 1000
PROXY_FACES_RANGE = (4, 1_000_000)
#: The cut-off radius when a proxy is asked and neither a radius nor the bake's ``max_distance`` gives one:
#: this many times the median longest edge of the proxy's triangles in the rest pose, so that the fine
#: triangles cover about one proxy triangle around each vertex (on the bent 121 x 48 tube of docs/ldprt.md,
#: proxy of 1000 triangles: a radius of 0.75 to 2.25 proxy edges gives relative errors 0.0061 to 0.0064).
PROXY_RADIUS_OF_EDGE = 1.0

__all__ = ["DEFAULT_PROXY_FACES", "PROXY_FACES_RANGE", "PROXY_RADIUS_OF_EDGE", "RASTER_PROXY"]
