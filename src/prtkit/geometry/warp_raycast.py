# mypy: disable-error-code="valid-type, attr-defined, union-attr"
# (Warp kernels annotate with wp.array(...) calls and Warp's query structs are built at run time.)
"""Ray casting on NVIDIA Warp (``wp.Mesh`` + ``mesh_query_ray``): the GPU tracer, and the device choice.

:class:`WarpScene` has the interface of :class:`prtkit.geometry.raycast.RayScene`
(``occluded``, ``intersect``, ``positions``, ``faces``, ``face_normal``), so the
block tracer (:class:`prtkit.transfer.Tracer`) and every baker run on it
unchanged.  The answers are Embree's: closest hits on either side of a
triangle within ``tfar`` (in multiples of the direction's length), barycentrics
(u, v) with the hit at (1 - u - v) p0 + u p1 + v p2, ``prim`` -1 for a miss,
degenerate triangles never hit.  Rays are float32, as in Embree; the two
traversals differ only in which of two triangles a ray exactly through their
shared edge reports, and at float32-epsilon distances.

Devices (:func:`make_ray_scene`, ``BakeOptions.device``, ``prtkit bake --device``):

* ``"cpu"`` -- Embree on the CPU's cores (the default);
* ``"cuda"`` or ``"cuda:N"`` -- Warp on a CUDA GPU (traversal on the SMs; the BVH is built there);
* ``"warp-cpu"`` -- Warp's CPU backend (one core; for tests without a GPU).

Warp compiles its two kernels on first use (C++ or CUDA, then cached on disk by
Warp, ``~/.cache/warp``): the first bake of a process pays a few seconds once.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading

import numpy as np

from ..errors import ParameterError, PrtkitError
from .mesh import face_normals
from .raycast import RayScene

DEVICES = ("cpu", "cuda", "warp-cpu")

#: Rays per Warp launch (bounded device memory: 28 bytes of input and 16 of output per ray).
LAUNCH_RAYS = 1 << 22

_MODULE: dict | None = None
_MODULE_LOCK = threading.Lock()
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def check_device(device: str) -> str:
    """``device`` if it names a tracer ("cpu", "cuda", "cuda:N", "warp-cpu"), else a ValueError.

    >>> from prtkit.geometry.warp_raycast import check_device
    >>> check_device("cuda:1")
    'cuda:1'
    >>> check_device("gpu")
    Traceback (most recent call last):
    ValueError: device: expected cpu, cuda, cuda:N or warp-cpu, got 'gpu'
    """
    d = str(device)
    if d in DEVICES or (d.startswith("cuda:") and d[5:].isdigit()):
        return d
    raise ValueError(f"device: expected cpu, cuda, cuda:N or warp-cpu, got {device!r}")


def make_ray_scene(positions: np.ndarray, faces: np.ndarray, device: str = "cpu"):
    """The ray scene of one triangle soup on ``device``: a RayScene (Embree) for "cpu", else a WarpScene.

    >>> import numpy as np
    >>> from prtkit.geometry.warp_raycast import make_ray_scene
    >>> s = make_ray_scene(np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    >>> type(s).__name__, s.occluded([[0.0, 0, 1]], [[0.0, 0, -1]]).tolist()
    ('RayScene', [True])
    """
    d = check_device(device)
    if d == "cpu":
        return RayScene(positions, faces)
    return WarpScene(positions, faces, "cpu" if d == "warp-cpu" else d)


@contextlib.contextmanager
def _quiet_stderr():
    """File descriptor 2 sent to /dev/null for the duration (C-level prints included)."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no real stderr (embedded, captured): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _warp_module() -> dict:
    """Import Warp and define its two kernels (once per process; compiled by Warp on first launch)."""
    global _MODULE
    with _MODULE_LOCK:
        if _MODULE is not None:
            return _MODULE
        try:
            import warp as wp
        except ImportError as exc:
            raise PrtkitError(f"the GPU tracer needs NVIDIA Warp: pip install 'prtkit[gpu]' ({exc})") from None
        wp.config.quiet = True
        wp.config.log_level = wp.LOG_WARNING  # no banner or per-module compile lines on the CLI's stdout
        with _quiet_stderr():  # Warp's native layer prints "no CUDA driver" notices; the device check says it
            wp.init()

        @wp.kernel
        def occluded_kernel(
            mesh: wp.uint64,
            origins: wp.array(dtype=wp.vec3),
            dirs: wp.array(dtype=wp.vec3),
            tfar: wp.array(dtype=float),
            out: wp.array(dtype=wp.int8),
        ):
            i = wp.tid()
            out[i] = wp.int8(0)
            if wp.mesh_query_ray_anyhit(mesh, origins[i], dirs[i], tfar[i]):
                out[i] = wp.int8(1)

        @wp.kernel
        def intersect_kernel(
            mesh: wp.uint64,
            origins: wp.array(dtype=wp.vec3),
            dirs: wp.array(dtype=wp.vec3),
            tfar: wp.array(dtype=float),
            prim: wp.array(dtype=wp.int32),
            u: wp.array(dtype=float),
            v: wp.array(dtype=float),
            t: wp.array(dtype=float),
        ):
            i = wp.tid()
            q = wp.mesh_query_ray(mesh, origins[i], dirs[i], tfar[i])
            if q.result:
                prim[i] = q.face
                # Warp's hit is bu p0 + bv p1 + (1 - bu - bv) p2; Embree's (1 - u - v) p0 + u p1 + v p2.
                u[i] = q.v
                v[i] = 1.0 - q.u - q.v
                t[i] = q.t
            else:
                prim[i] = -1
                u[i] = 0.0
                v[i] = 0.0
                t[i] = tfar[i]

        _MODULE = {"wp": wp, "occluded": occluded_kernel, "intersect": intersect_kernel}
        return _MODULE


class WarpScene:
    """A Warp BVH of one triangle soup on a Warp device ("cpu", "cuda", "cuda:N").

    positions (V, 3), faces (F, 3), as :class:`prtkit.geometry.raycast.RayScene`; ``face_normal``
    (F, 3) unit geometric normals of the counter-clockwise triangles.  Degenerate faces are left
    out of the BVH (Embree never hits them either); ``prim`` indices are those of ``faces``.
    Calls from several threads are serialised (one Warp launch at a time); ``threads`` is
    accepted for RayScene's signature and ignored.
    """

    def __init__(self, positions: np.ndarray, faces: np.ndarray, device: str = "cuda"):
        mod = _warp_module()
        wp = mod["wp"]
        self._mod = mod
        if device.startswith("cuda") and not wp.is_cuda_available():
            raise ParameterError("device", f"{device!r}: no CUDA GPU or driver available to Warp (use device='cpu')")
        try:
            self.device = wp.get_device(device)
        except (RuntimeError, ValueError) as exc:
            raise ParameterError("device", f"{device!r} is not available to Warp ({exc})") from None
        if device.startswith("cuda") and not self.device.is_cuda:
            seen = ", ".join(str(x) for x in wp.get_devices())
            raise ParameterError("device", f"{device!r}: no CUDA device found (Warp sees: {seen})")
        self.positions = np.ascontiguousarray(positions, dtype=np.float32)
        self.faces = np.ascontiguousarray(faces, dtype=np.int32)
        self.face_normal, area = face_normals(np.asarray(positions, float), np.asarray(faces))
        keep = np.flatnonzero(area > 0).astype(np.int32)
        self._face_map = keep
        self._lock = threading.Lock()
        self._mesh = None
        if len(keep):
            self._points = wp.array(self.positions, dtype=wp.vec3, device=self.device)
            self._indices = wp.array(self.faces[keep].reshape(-1), dtype=wp.int32, device=self.device)
            self._mesh = wp.Mesh(points=self._points, indices=self._indices)

    def _launch(self, kernel: str, o, d, t, outputs):
        wp = self._mod["wp"]
        dev = self.device
        n = len(o)
        for s in range(0, n, LAUNCH_RAYS):
            e = min(n, s + LAUNCH_RAYS)
            bufs = [wp.empty(e - s, dtype=dt, device=dev) for _, dt in outputs]
            wp.launch(
                self._mod[kernel],
                dim=e - s,
                inputs=[
                    self._mesh.id,
                    wp.array(o[s:e], dtype=wp.vec3, device=dev),
                    wp.array(d[s:e], dtype=wp.vec3, device=dev),
                    wp.array(t[s:e], dtype=float, device=dev),
                ],
                outputs=bufs,
                device=dev,
            )
            for (host, _), buf in zip(outputs, bufs):
                host[s:e] = buf.numpy()

    def occluded(self, origins, dirs, tfar=None, threads: int = 1) -> np.ndarray:
        """Bool (N,): does any triangle lie along each ray within ``tfar`` (default infinity)?"""
        o, d, t = _prep(origins, dirs, tfar)
        hit = np.zeros(len(o), np.int8)
        if self._mesh is not None and len(o):
            with self._lock:
                self._launch("occluded", o, d, t, [(hit, self._mod["wp"].int8)])
        return hit.astype(bool)

    def occluded_on_device(self, origins, dirs, tfar):
        """Occlusion of rays already on the scene's device: Warp arrays origins, dirs (N,) vec3 and tfar (N,)
        float in; a Warp int8 array (N,) out (1: occluded), left on the device (no host copies).
        For pipelines that make their rays on the GPU, and for timing the traversal alone."""
        wp = self._mod["wp"]
        out = wp.zeros(len(origins), dtype=wp.int8, device=self.device)
        if self._mesh is not None and len(origins):
            with self._lock:
                wp.launch(
                    self._mod["occluded"],
                    dim=len(origins),
                    inputs=[self._mesh.id, origins, dirs, tfar],
                    outputs=[out],
                    device=self.device,
                )
        return out

    def intersect(self, origins, dirs, tfar=None, threads: int = 1):
        """Closest hits: (prim (N,) int32, -1 for a miss; u, v barycentrics; t distance)."""
        o, d, t = _prep(origins, dirs, tfar)
        n = len(o)
        prim = np.full(n, -1, np.int32)
        u = np.zeros(n, np.float32)
        v = np.zeros(n, np.float32)
        dist = t.copy()
        if self._mesh is not None and n:
            wp = self._mod["wp"]
            with self._lock:
                self._launch(
                    "intersect", o, d, t, [(prim, wp.int32), (u, wp.float32), (v, wp.float32), (dist, wp.float32)]
                )
            hit = prim >= 0
            prim[hit] = self._face_map[prim[hit]]
        return prim, u, v, dist


def _prep(origins, dirs, tfar):
    o = np.ascontiguousarray(origins, dtype=np.float32).reshape(-1, 3)
    d = np.ascontiguousarray(dirs, dtype=np.float32).reshape(-1, 3)
    if tfar is None:
        t = np.full(len(o), _FLOAT32_MAX, dtype=np.float32)
    else:
        t = np.ascontiguousarray(np.broadcast_to(np.asarray(tfar, dtype=np.float32), (len(o),)))
        t = np.minimum(t, np.float32(_FLOAT32_MAX))  # inf -> the largest float (Warp compares t < max_t)
    return o, d, t
