"""Ray casting on Embree 4 (through prtkit's compiled loops on Embree's C API, or embreex), spread over threads.

One call runs on one core but releases the GIL, so batches are split
across a thread pool.  Rays are float32 (Embree's precision).  Origins should
already be offset off the surface by the caller (see :func:`ray_epsilon`).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .mesh import face_normals


def default_threads() -> int:
    """All cores this process may use.

    >>> from prtkit.geometry.raycast import default_threads
    >>> default_threads() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


#: Faces from which :class:`RayScene` uses Embree's compact BVH by itself (4.2M): there embreex's scene
#: would take about 0.5 GB at its peak, the compact one a third of that.  The compact BVH traces surface
#: (ambient-occlusion) rays about 20 % slower (0.74-0.81x embreex at 3.6M and 14.4M triangles, side by
#: side), so smaller meshes keep embreex.
COMPACT_FACES = 1 << 22


def ray_epsilon(diagonal: float) -> float:
    """Ray origin offset: scales with the model (1e-4 of its bounding-box diagonal) so there is no acne.

    >>> from prtkit.geometry.raycast import ray_epsilon
    >>> ray_epsilon(2.0)
    0.0002
    """
    return 1e-4 * max(diagonal, 1e-30)


class RayScene:
    """An Embree scene of one triangle soup.

    positions (V, 3), faces (F, 3).  Degenerate faces may be passed; they
    are never hit.  ``face_normal`` holds unit geometric normals of the
    counter-clockwise triangles, used to tell front hits from back hits.

    A ray down the z axis hits the triangle at z = 0 from 2 above it:

    >>> import numpy as np
    >>> from prtkit.geometry.raycast import RayScene
    >>> s = RayScene(np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> prim, u, v, t = s.intersect([[0.0, 0, 2], [5, 5, 2]], [[0.0, 0, -1], [0, 0, -1]])
    >>> prim.tolist(), round(float(t[0]), 6), s.occluded([[0.0, 0, 2]], [[0.0, 0, 1]]).tolist()
    ([0, -1], 2.0, [False])
    """

    def __init__(self, positions: np.ndarray, faces: np.ndarray, compact: bool | None = None):
        """``compact``: Embree's compact BVH through its C API (:mod:`prtkit.geometry.embree_compact`, a
        third of the memory); None picks it for meshes of :data:`COMPACT_FACES` faces or more.  Otherwise
        embreex's BVH: built through the C API where prtkit's compiled loops are (``loops``, not None:
        :mod:`prtkit.geometry.embree_loops`, the same hits, bit for bit), else by embreex itself."""
        from .embree_loops import loops

        if compact is None:
            compact = len(faces) >= COMPACT_FACES
        self.compact = bool(compact)
        self.loops = None
        if self.compact or loops() is not None:
            from .embree_compact import CapiScene

            self._scene = CapiScene(positions, faces, compact=self.compact)
            self.positions, self.faces = self._scene.positions, self._scene.faces
            self.loops = self._scene.loops
        else:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            self.positions = np.ascontiguousarray(positions, dtype=np.float32)
            self.faces = np.ascontiguousarray(faces, dtype=np.int32)
            self._scene = rtcore_scene.EmbreeScene()
            TriangleMesh(self._scene, self.positions, self.faces)
        self._source = (positions, faces)
        self._face_normal: np.ndarray | None = None

    @property
    def face_normal(self) -> np.ndarray:
        """(F, 3) unit geometric normals, computed on first use (only front/back tests need them) in
        slices of faces: a shadow-only bake of a large mesh never holds them or their temporaries.

        >>> s = RayScene(np.array([[0.0, 0, 0], [0, 1, 0], [1, 0, 0]]), np.array([[0, 1, 2]]))
        >>> s.face_normal.tolist()  # counter-clockwise seen from -z
        [[0.0, 0.0, -1.0]]
        """
        if self._face_normal is None:
            pos, faces = np.asarray(self._source[0], float), np.asarray(self._source[1])
            step = 1 << 20
            parts = [face_normals(pos, faces[s : s + step])[0] for s in range(0, len(faces), step)]
            self._face_normal = np.concatenate(parts) if parts else np.zeros((0, 3))
        return self._face_normal

    @property
    def strided_rays(self) -> bool:
        """Whether :meth:`occluded` and :meth:`intersect` take writable float32 (N, 3) rays of any strides as
        they are (embreex and prtkit's loops read each ray through the strides; the compact scene's numba
        loop is built for contiguous arrays): a tracer may then hand them views of planar (3, N) buffers.

        >>> RayScene(np.array([[0.0, 0, 0], [0, 1, 0], [1, 0, 0]]), np.array([[0, 1, 2]])).strided_rays
        True
        """
        return self.loops is not None or not self.compact

    # Single-threaded primitives (the GIL is released inside embreex and the compiled loops).
    def _occluded(self, o, d, tfar):
        if self.compact or self.loops is not None:
            return self._scene.occluded(o, d, tfar)
        return self._scene.run(o, d, dists=tfar, query="OCCLUDED") >= 0

    def _intersect(self, o, d, tfar):
        if self.compact or self.loops is not None:
            return self._scene.intersect(o, d, tfar)
        r = self._scene.run(o, d, dists=tfar, query="INTERSECT", output=1)
        return r["primID"], r["u"], r["v"], r["tfar"]

    def occluded(self, origins, dirs, tfar=None, threads: int = 1) -> np.ndarray:
        """Bool (N,): does any triangle lie along each ray within ``tfar`` (default infinity)?

        >>> s = RayScene(np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
        >>> s.occluded([[0.0, 0, 1]] * 3, [[0.0, 0, -1]] * 3, tfar=[2.0, 0.5, 2.0], threads=2).tolist()
        [True, False, True]
        """
        o, d, t = _prep(origins, dirs, tfar, self.strided_rays)
        return _split(lambda s: self._occluded(o[s], d[s], t[s]), len(o), threads, np.concatenate)

    def intersect(self, origins, dirs, tfar=None, threads: int = 1):
        """Closest hits: (prim (N,) int32, -1 for a miss; u, v barycentrics; t distance).

        >>> s = RayScene(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
        >>> prim, u, v, t = s.intersect([[0.25, 0.5, 3.0]], [[0.0, 0, -1]])
        >>> prim.tolist(), [round(float(x), 5) for x in (u[0], v[0], t[0])]  # the point 0.25 e1 + 0.5 e2, 3 below
        ([0], [0.25, 0.5, 3.0])
        """
        o, d, t = _prep(origins, dirs, tfar, self.strided_rays)
        parts = _split(lambda s: self._intersect(o[s], d[s], t[s]), len(o), threads, list)
        if isinstance(parts, tuple):
            return parts
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))


def point_hits(scene, points, dirs, tfar=None):
    """Closest hits of the rays from each point (P, 3) along each of the shared directions (R, 3), point-major
    (P R rays): prim, u, v, t as :meth:`RayScene.intersect`, and back (bool): the hit lies on its triangle's
    back, n.d > 0 with the unit face normal n, in float64 summed (n0 d0 + n1 d1) + n2 d2 (the same bits on
    every CPU).  Made and cast in prtkit's compiled loop where the scene has it (no (P R, 3) ray arrays).

    >>> s = RayScene(np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))  # faces +z
    >>> prim, u, v, t, back = point_hits(s, [[0.0, 0, 1], [0, 0, -1]], [[0.0, 0, -1], [0, 0, 1]])
    >>> prim.tolist(), back.tolist()
    ([0, -1, -1, 0], [False, False, False, True])
    """
    pts, d = (np.ascontiguousarray(a, np.float32) for a in (points, dirs))
    loops = getattr(scene, "loops", None)
    if loops is not None:  # face_normal is contiguous float64 already: no copy
        return loops.point_hits(pts, d, np.ascontiguousarray(scene.face_normal, np.float64), tfar)
    o, dd = np.repeat(pts, len(d), axis=0), np.tile(d, (len(pts), 1))
    prim, u, v, t = scene.intersect(o, dd, tfar)
    idx = np.flatnonzero(prim >= 0)
    n, dh = scene.face_normal[prim[idx]], dd[idx].astype(np.float64)
    back = np.zeros(len(prim), bool)
    back[idx] = (n[:, 0] * dh[:, 0] + n[:, 1] * dh[:, 1]) + n[:, 2] * dh[:, 2] > 0
    return prim, u, v, t, back


def _prep(origins, dirs, tfar, strided=False):
    o, d = (_ray_array(a, strided) for a in (origins, dirs))
    if tfar is None:
        t = np.full(len(o), np.inf, dtype=np.float32)
    else:
        # A copy: a full-length tfar comes back from broadcast_to as a read-only view, which embreex refuses.
        t = np.array(np.broadcast_to(np.asarray(tfar, dtype=np.float32), (len(o),)))
    return o, d, t


def _ray_array(a, strided: bool) -> np.ndarray:
    # Writable strided float32 rays pass as they are (no transposing copy of planar buffers); anything
    # else is made contiguous, as embreex and the compact scene's loop always got it (read-only refused).
    a = np.asarray(a, dtype=np.float32)
    return a if strided and a.flags.writeable else np.ascontiguousarray(a)


def _split(fn, n: int, threads: int, join):
    threads = max(1, int(threads))
    if threads == 1 or n < 4096:
        return fn(slice(0, n))
    edges = np.linspace(0, n, threads + 1).astype(int)
    slices = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    with ThreadPoolExecutor(threads) as ex:
        parts = list(ex.map(fn, slices))
    return join(parts)
