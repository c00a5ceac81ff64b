"""Ray tracing in blocks of vertices, shared by the diffuse and glossy bakers.

A :class:`Tracer` casts the shared pattern (prtkit.transfer.sampling) from a
set of vertices; :func:`vertex_blocks` cuts the vertices into blocks of about
``block_rays`` rays (bounded memory whatever the mesh size) and
:func:`run_blocks` maps a block function over them on a thread pool (embreex
releases the GIL), in order, stopping promptly on Ctrl-C.
"""

from __future__ import annotations

import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..geometry.mesh import Mesh
from ..geometry.raycast import RayScene
from . import trace_kernels

#: Rays per work block of the diffuse baker (one Embree call).
BLOCK_RAYS = 1 << 17
#: Rays per block of the in-memory vertex and texel bakes' passes: each block's fixed costs (the thread pool's
#: hand-off, some fifty numpy calls) over twice the rays; measured on the bunny (one thread, 1024 rays), the
#: CPU beyond Embree's own fell from about 0.50 to 0.42 s (4.8 s of Embree).  Memory: about 40 bytes a ray.
SHADOW_BLOCK_RAYS = 1 << 18


def vertex_albedo(mesh: Mesh, channels: int, override=None) -> np.ndarray:
    """Per-vertex albedo (V, channels): ``override`` (1 or 3 linear values), else the mesh's colours, else 1;
    one channel is the Rec. 709 luminance.

    A uniform albedo (an override, or a mesh without colours) comes back as one row broadcast to
    (V, channels), a read-only view: no per-vertex array (259 MB for 10M vertices in RGB).

    Examples
    --------
    One channel is the Rec. 709 luminance; a uniform override is one broadcast row.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.tracing import vertex_albedo
    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)), albedo=np.eye(3))
    >>> vertex_albedo(tri, 1)[:, 0].tolist()
    [0.2126, 0.7152, 0.0722]
    >>> a = vertex_albedo(tri, 3, override=0.5)
    >>> a.shape, a.tolist()[0], a.flags.writeable
    ((3, 3), [0.5, 0.5, 0.5], False)
    >>> vertex_albedo(tri, 3, override=[-1.0])
    Traceback (most recent call last):
    ...
    ValueError: albedo: expected 1 or 3 finite values >= 0, got [-1.0]
    """
    v = mesh.n_vertices
    if override is not None:
        a = (
            np.broadcast_to(np.asarray(override, dtype=float).reshape(-1), (3,))
            if np.size(override) in (1, 3)
            else None
        )
        if a is None or np.any(a < 0) or not np.all(np.isfinite(a)):
            raise ValueError(f"albedo: expected 1 or 3 finite values >= 0, got {override!r}")
        return np.broadcast_to(_channels(np.array(a, dtype=float)[None, :], channels), (v, channels))
    if mesh.albedo is not None:
        return _channels(mesh.albedo, channels)
    return np.broadcast_to(_channels(np.ones((1, 3)), channels), (v, channels))


def _channels(a: np.ndarray, channels: int) -> np.ndarray:
    if channels == 1:
        # One channel: grey, the luminance (Rec. 709) of the colour.
        # Written out (not a BLAS product, whose FMA use varies by CPU): the same bits everywhere.
        return ((a[:, 0] * 0.2126 + a[:, 1] * 0.7152) + a[:, 2] * 0.0722)[:, None]
    return a


class Tracer:
    """Traces the shared pattern from a set of vertices; optionally keeps front hits for bounces.

    Examples
    --------
    From a floor under a roof, rays straight up are blocked and rays straight down are free.

    >>> import numpy as np
    >>> from prtkit.geometry.warp_raycast import make_ray_scene
    >>> from prtkit.transfer.tracing import Tracer
    >>> roof = np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]])
    >>> scene = make_ray_scene(roof, np.array([[0, 2, 1]]), "cpu")
    >>> up_down = np.array([[0.0, 1, 0], [0, -1, 0]])  # the pattern, in the vertex's (identity) frame
    >>> t = Tracer(scene, np.zeros((1, 3)), np.array([[0.0, 1, 0]]), np.eye(3)[None], up_down, 1e-4, None)
    >>> t.visibility(0, 1).tolist()
    [[False, True]]
    >>> vis, (owner, prim, u, v) = t.hits(0, 1)
    >>> owner.tolist(), prim.tolist()  # the roof faces down: a front hit
    ([0], [0])
    """

    def __init__(self, scene: RayScene, positions, normals, frames, pattern, eps, tfar):
        self.scene = scene
        self.origins = (positions + eps * normals).astype(np.float32)
        self.frames = frames.astype(np.float32)  # (V, 3, 3)
        self.pattern = pattern.astype(np.float32)  # (R, 3)
        self._columns = np.ascontiguousarray(self.pattern.T)  # (3, R): what the numpy ray making reads
        self.tfar = np.float32(np.inf if tfar is None else tfar)
        self.R = pattern.shape[0]
        # Compiled ray making for a large bake (loaded here, on the calling thread, not in the workers).
        self._kernels = trace_kernels.kernels(len(self.origins) * self.R, trace_kernels.MIN_TRACER_RAYS)
        # A scene that reads strided rays (embreex builds each ray from the arrays it is given) takes the
        # block's rays as (n, 3) views of planar (3, n) buffers: every pass of the numpy ray making is then
        # contiguous (writing the interleaved (n, 3) arrays component by component was a third of its time).
        self._planar = self._kernels is None and bool(getattr(scene, "strided_rays", False))
        # prtkit's compiled loops on the scene (prtkit.geometry.embree_loops): shadow rays made and cast in one
        # pass, no ray arrays at all (the same rays, so the same bits as the numpy path).
        self._loops = getattr(scene, "loops", None)
        if self._loops is not None:  # the C loops index rows: C order (a caller's arrays may be Fortran order)
            self.origins = np.ascontiguousarray(self.origins)
            self.frames = np.ascontiguousarray(self.frames)
            self.pattern = np.ascontiguousarray(self.pattern)
        self._local = threading.local()

    def rays(self, lo, hi):
        """Origins and directions (vb R, 3) float32 of vertices lo..hi: each vertex's frame applied to the pattern.

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> scene = make_ray_scene(np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0, 2, 1]]), "cpu")
        >>> turn = np.array([[[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]])  # the frame: pattern +X becomes world +Y
        >>> o, d = Tracer(scene, np.zeros((1, 3)), np.array([[0.0, 1, 0]]), turn, np.eye(3), 1e-4, None).rays(0, 1)
        >>> o.shape, d[0].tolist()
        ((3, 3), [0.0, 1.0, 0.0])
        """
        # d = frame @ pattern row, written out as three multiplies and two adds in a fixed order: each is one
        # correctly rounded float32 operation, so the directions (and the hits' barycentrics, which bounces
        # interpolate with) are the same bits on every CPU.  A BLAS product is not: its kernels fuse
        # multiply-adds (FMA) or not and sum in their own order (OPENBLAS_CORETYPE changes the bytes).
        n = (hi - lo) * self.R
        return self._fill(lo, hi, np.empty((n, 3), np.float32), np.empty((n, 3), np.float32))

    def _fill(self, lo, hi, o, d, tmp=None):
        if self._loops is not None and o.flags.c_contiguous and d.flags.c_contiguous:
            self._loops.frame_rays(self.origins, self.frames, self.pattern, lo, hi, o, d)
            return o, d
        if self._kernels is not None:
            trace_kernels.frame_rays(self._kernels, self.frames, self.pattern, self.origins, lo, hi, o, d)
            return o, d
        vb, n = hi - lo, (hi - lo) * self.R
        d3, o3 = d.reshape(vb, self.R, 3), o.reshape(vb, self.R, 3)
        if tmp is None:
            tmp = np.empty((2, n), np.float32)
        t1, t2 = (tmp[k, :n].reshape(vb, self.R) for k in range(2))
        # Only the last add of each component writes the interleaved rays.
        self._apply(lo, hi, [d3[:, :, i] for i in range(3)], [o3[:, :, i] for i in range(3)], t1, t2)
        return o, d

    def _fill_planes(self, lo, hi, planes, tmp):
        # Tracer.rays' arithmetic, each component written to its own contiguous plane: the same bits.
        vb, n = hi - lo, (hi - lo) * self.R
        o, d, t = planes[0, :, :n], planes[1, :, :n], tmp[:n].reshape(vb, self.R)
        self._apply(
            lo, hi, [d[i].reshape(vb, self.R) for i in range(3)], [o[i].reshape(vb, self.R) for i in range(3)], None, t
        )
        return o.T, d.T

    def _apply(self, lo, hi, d_out, o_out, t1, t2):
        # d_out[i] (vb, R) = (f[:, i, 0] p0 + f[:, i, 1] p1) + f[:, i, 2] p2: outer products of contiguous
        # vectors (the pattern's columns: SIMD loops), no (vb, R, 3, 3) temporaries; summed in t1, or in
        # d_out[i] itself where t1 is None (contiguous planes).  o_out[i] = each vertex's origin component.
        f, p = self.frames[lo:hi], self._columns
        for i in range(3):
            acc = d_out[i] if t1 is None else t1
            np.multiply(f[:, i, 0, None], p[0], out=acc)
            np.add(acc, np.multiply(f[:, i, 1, None], p[1], out=t2), out=acc)
            np.add(acc, np.multiply(f[:, i, 2, None], p[2], out=t2), out=d_out[i])
        org = self.origins[lo:hi]
        for i in range(3):  # one component at a time: a broadcast of whole (vb, 3) rows copies 3 floats a call
            np.copyto(o_out[i], org[:, i, None])

    def _block_rays(self, lo, hi):
        """:meth:`rays` into this thread's reused buffers (valid until its next call): fresh arrays of a
        block's size cost a page fault per 4 kB on every call, five times the compiled loop's own time.
        For a scene that takes strided rays (``scene.strided_rays``) they are views of planar buffers."""
        n = (hi - lo) * self.R
        if self._planar:
            planes = getattr(self._local, "planes", None)
            if planes is None or planes[0].shape[2] < n:
                planes = self._local.planes = (np.empty((2, 3, n), np.float32), np.empty(n, np.float32))
            return self._fill_planes(lo, hi, *planes)
        buf = getattr(self._local, "buf", None)
        if buf is None or buf[0].shape[0] < n:
            buf = self._local.buf = tuple(np.empty(s, np.float32) for s in ((n, 3), (n, 3), (2, n)))
        return self._fill(lo, hi, buf[0][:n], buf[1][:n], buf[2])

    def visibility(self, lo, hi):
        """(vb, R) bool: whether each ray of vertices lo..hi escapes (reaches ``tfar`` without a hit).

        A roof 1 above blocks the ray up, unless ``tfar`` stops the ray short of it:

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> scene = make_ray_scene(np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0, 2, 1]]), "cpu")
        >>> up = np.array([[0.0, 1, 0]])
        >>> Tracer(scene, np.zeros((1, 3)), up, np.eye(3)[None], up, 1e-4, None).visibility(0, 1).tolist()
        [[False]]
        >>> Tracer(scene, np.zeros((1, 3)), up, np.eye(3)[None], up, 1e-4, 0.5).visibility(0, 1).tolist()
        [[True]]
        """
        if self._loops is not None:
            return self._loops.frame_occluded(self.origins, self.frames, self.pattern, lo, hi, self.tfar)
        o, d = self._block_rays(lo, hi)
        occ = self.scene.occluded(o, d, self.tfar)
        return (~occ).reshape(hi - lo, self.R)

    def facing(self, lo, hi):
        """(vb, R) uint8 for the rays of vertices lo..hi: 0 escapes, 1 hits the front of a triangle, 2 a back
        (:meth:`front_facing`'s test), without keeping the hits.

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> roof, ups = np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0.0, -1, 0], [0, 1, 0]])
        >>> n = np.array([[0.0, 1, 0]])
        >>> [Tracer(make_ray_scene(roof, np.array([f]), "cpu"), np.zeros((1, 3)), n, np.eye(3)[None], ups,
        ...         1e-4, None).facing(0, 1).tolist() for f in ([0, 2, 1], [0, 1, 2])]
        [[[0, 1]], [[0, 2]]]
        """
        if self._loops is not None:  # face_normal is contiguous float64 already (no copy; computed once)
            normals = np.ascontiguousarray(self.scene.face_normal, np.float64)
            return self._loops.frame_facing(self.origins, self.frames, self.pattern, normals, lo, hi, self.tfar)
        o, d = self._block_rays(lo, hi)
        prim = self.scene.intersect(o, d, self.tfar)[0]
        code = np.zeros(len(prim), np.uint8)
        idx = np.flatnonzero(prim >= 0)
        code[idx] = np.where(self.front_facing(prim[idx], d, rows=idx), 1, 2)
        return code.reshape(hi - lo, self.R)

    def front_hit_rays(self, lo, hi):
        """Visibility (vb, R), and for the rays that hit the front of a triangle: their index in the
        block (ascending), prim, barycentrics u, v and direction.  Back hits occlude but carry nothing.

        A roof facing down is hit on its front by the ray up; turned over, it occludes but carries nothing:

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> roof, up = np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0.0, 1, 0]])
        >>> for faces in ([[0, 2, 1]], [[0, 1, 2]]):
        ...     scene = make_ray_scene(roof, np.array(faces), "cpu")
        ...     t = Tracer(scene, np.zeros((1, 3)), up, np.eye(3)[None], up, 1e-4, None)
        ...     vis, idx, prim, u, v, d = t.front_hit_rays(0, 1)
        ...     print(vis.tolist(), idx.tolist(), d.tolist())
        [[False]] [0] [[0.0, 1.0, 0.0]]
        [[False]] [] []
        """
        o, d = self._block_rays(lo, hi)
        prim, u, v, _ = self.scene.intersect(o, d, self.tfar)
        hit = prim >= 0
        vis = (~hit).reshape(hi - lo, self.R)
        idx = np.flatnonzero(hit)
        p = prim[idx]
        dirs = d.T.take(idx, axis=1)  # (3, hits): contiguous rows whether the rays are planar or not
        front = self._facing(p, dirs)
        idx, p = idx[front], p[front]
        return vis, idx, p, u[idx], v[idx], dirs.T[front]

    def front_facing(self, prim, dirs, rows=None):
        """(N,) bool: whether each ray (dirs (N, 3); with ``rows`` (N,), the rows ``rows`` of dirs) meets the
        front of its hit triangle prim (N,): n.d < 0 in float64, summed in a fixed order as :meth:`rays`
        (the bits do not depend on the CPU).

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> scene = make_ray_scene(np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0, 2, 1]]), "cpu")
        >>> t = Tracer(scene, np.zeros((1, 3)), np.array([[0.0, 1, 0]]), np.eye(3)[None], np.eye(3), 1e-4, None)
        >>> d = np.array([[0.0, 1, 0], [0, -1, 0]], np.float32)
        >>> t.front_facing(np.array([0, 0]), d).tolist(), t.front_facing(np.array([0]), d, rows=np.array([1])).tolist()
        ([True, False], [False])
        """
        d = np.asarray(dirs).T
        return self._facing(prim, d if rows is None else d.take(rows, axis=1))

    def _facing(self, prim, dirs):
        # dirs (3, N): the gathers and products on contiguous rows (a block's rays are often planar).
        cols = getattr(self, "_normal_columns", None)
        if cols is None:  # the face normals by component: three 1-D gathers instead of one of (N, 3) rows
            fn = self.scene.face_normal
            cols = self._normal_columns = tuple(np.ascontiguousarray(fn[:, k]) for k in range(3))
        return (cols[0].take(prim) * dirs[0] + cols[1].take(prim) * dirs[1]) + cols[2].take(prim) * dirs[2] < 0

    def hits(self, lo, hi):
        """Visibility (vb, R) and front hits (owner vertex, prim, u, v), owners ascending.

        The hit point's barycentrics (u, v) place it on the triangle: here at the origin's projection (0, 1, 0).

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> roof, up = np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0.0, 1, 0]])
        >>> scene = make_ray_scene(roof, np.array([[0, 2, 1]]), "cpu")
        >>> t = Tracer(scene, np.zeros((1, 3)), up, np.eye(3)[None], up, 1e-4, None)
        >>> vis, (owner, prim, u, v) = t.hits(0, 1)
        >>> (a, b, c), u, v = roof[[0, 2, 1]], u[0], v[0]  # the face's corners, in its order
        >>> np.round((1 - u - v) * a + u * b + v * c, 5).tolist()
        [0.0, 1.0, 0.0]
        """
        vis, idx, p, u, v, _ = self.front_hit_rays(lo, hi)
        return vis, ((idx // self.R).astype(np.int32) + lo, p.astype(np.int32), u, v)

    def front_hits(self, lo, hi):
        """Visibility (vb, R) and the front hits: (owner vertex, pattern index, prim, u, v, direction).

        >>> from prtkit.geometry.warp_raycast import make_ray_scene
        >>> roof, ups = np.array([[-5.0, 1, -5], [-5, 1, 5], [5, 1, 0]]), np.array([[0.0, -1, 0], [0, 1, 0]])
        >>> n = np.array([[0.0, 1, 0]])
        >>> scene = make_ray_scene(roof, np.array([[0, 2, 1]]), "cpu")
        >>> t = Tracer(scene, np.zeros((1, 3)), n, np.eye(3)[None], ups, 1e-4, None)
        >>> vis, (owner, ray, prim, u, v, d) = t.front_hits(0, 1)
        >>> vis.tolist(), owner.tolist(), ray.tolist(), d.dtype
        ([[True, False]], [0], [1], dtype('float64'))
        """
        vis, idx, p, u, v, d = self.front_hit_rays(lo, hi)
        return vis, (idx // self.R + lo, idx % self.R, p, u, v, d.astype(np.float64))


def vertex_blocks(n_vertices: int, rays: int, block_rays: int = BLOCK_RAYS) -> list[tuple[int, int]]:
    """[(lo, hi), ...] covering 0..n_vertices with about ``block_rays`` rays (``rays`` per vertex) each.

    Examples
    --------
    >>> from prtkit.transfer.tracing import vertex_blocks
    >>> vertex_blocks(10, rays=4, block_rays=16)  # 4 vertices of 4 rays per block
    [(0, 4), (4, 8), (8, 10)]
    """
    per = max(1, block_rays // rays)
    return [(lo, min(lo + per, n_vertices)) for lo in range(0, n_vertices, per)]


def map_window(fn, items, threads: int):
    """Yield ``fn(*item)`` for each item of ``items``, in order, from a thread pool; a bounded window in flight.

    At most ``2 * threads`` calls are queued or running at any moment, so an
    interruption anywhere (Ctrl-C in the consumer, a re-raised signal during the
    pool's shutdown) leaves at most that many to finish: nothing else is ever
    queued, so the interpreter's exit, which joins the pool's threads, cannot be
    kept waiting by the rest of a long bake.

    Examples
    --------
    Results come in the order of the items, whatever thread finishes first.

    >>> from prtkit.transfer.tracing import map_window
    >>> list(map_window(lambda a, b: a * b, [(1, 2), (3, 4), (5, 6)], threads=2))
    [2, 12, 30]
    """
    threads = max(1, int(threads))
    ex = ThreadPoolExecutor(threads)
    window: deque = deque()
    pending = iter(items)
    try:
        for item in pending:
            window.append(ex.submit(fn, *item))
            if len(window) >= 2 * threads:
                break
        while window:
            fut = window.popleft()
            nxt = next(pending, None)
            if nxt is not None:
                window.append(ex.submit(fn, *nxt))
            yield fut.result()
    finally:
        for fut in window:
            fut.cancel()
        ex.shutdown(wait=True, cancel_futures=True)


def run_blocks(fn, blocks, threads, bar, rays_per_vertex):
    """Map ``fn(lo, hi)`` over blocks on a thread pool, in order (:func:`map_window`); stops promptly on Ctrl-C.

    Examples
    --------
    >>> from prtkit.progress import SilentBar
    >>> from prtkit.transfer.tracing import run_blocks
    >>> bar = SilentBar()
    >>> run_blocks(lambda lo, hi: list(range(lo, hi)), [(0, 2), (2, 3)], 2, bar, rays_per_vertex=8), bar.n
    ([[0, 1], [2]], 24.0)
    """
    results = []
    done = map_window(fn, blocks, threads)
    try:
        for (lo, hi), r in zip(blocks, done):
            results.append(r)
            bar.update((hi - lo) * rays_per_vertex)
    finally:
        done.close()
    return results
