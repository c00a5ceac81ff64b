"""Embree 4 scenes built through Embree's C API: the compact BVH for meshes whose ray scene would not fit in
memory, and embreex's own build for prtkit's compiled ray loops.

embreex (:class:`prtkit.geometry.raycast.RayScene`'s fallback) copies the mesh into Embree's own buffers and
builds Embree's default BVH; on this machine that is about 86 bytes a triangle after the build and 115 at
its peak.  :class:`CapiScene` calls the same Embree library (the one bundled with embreex) directly:

* the vertex and index buffers are *shared* (``rtcSetSharedGeometryBuffer``): the float32/uint32 arrays
  this class holds are the ones Embree reads, no second copy;
* ``compact=True``: the scene is built with ``RTC_SCENE_FLAG_COMPACT`` ("uses compact acceleration
  structures and avoids algorithms that consume much memory", Embree's ``rtcSetSceneFlags``) at
  ``RTC_BUILD_QUALITY_MEDIUM``: 34 bytes a triangle after the build, with no higher peak (14.4M triangles,
  measured).  Surface (ambient-occlusion) rays trace at 0.74-0.81x embreex's rate on 3.6M and 14.4M
  triangles (side by side), so :class:`prtkit.geometry.raycast.RayScene` picks it only for large meshes;
* ``compact=False``: embreex's build exactly (``RTC_SCENE_FLAG_ROBUST``, the default build quality), so
  every hit is the one embreex returns, bit for bit; :class:`RayScene` uses it with prtkit's compiled
  loops (:mod:`prtkit.geometry.embree_loops`), which make the rays and call Embree without arrays between.

Rays are traced one at a time by ``rtcOccluded1`` / ``rtcIntersect1``, from the compiled loops when they are
built, else (the compact scene only) from a numba loop; both release the GIL, so slices of a batch run on
threads as with embreex.  The compact BVH's results are Embree's too: the same hits as embreex up to the
last bits of precision (2 of 2M random occlusion rays differed in the test run).  Rays are float32 with
``tnear`` 0; origins are offset by the caller.

The layouts passed to Embree are those of ``embree4/rtcore_ray.h`` (Embree 4,
``RTC_MAX_INSTANCE_LEVEL_COUNT`` 1, as embreex's ``rtcore_ray.pxd`` declares):
``RTCRay`` is 12 four-byte fields (org, tnear, dir, time, tfar, mask, id,
flags; 48 bytes, 16-byte aligned) and ``RTCHit`` 9 (Ng, u, v, primID, geomID,
instID[1], instPrimID[1]: Embree 4.3+ builds with ``RTC_GEOMETRY_INSTANCE_ARRAY``),
16-byte aligned, so ``RTCRayHit`` is 96 bytes (Embree writes instPrimID at byte 80).
"""

from __future__ import annotations

import ctypes
import os
import threading
from pathlib import Path

import numpy as np

from ..errors import PrtkitError

# Enumerations of embree4/rtcore_common.h, rtcore_buffer.h, rtcore_geometry.h, rtcore_scene.h.
_FORMAT_UINT3, _FORMAT_FLOAT3 = 0x5003, 0x9003
_BUFFER_INDEX, _BUFFER_VERTEX = 0, 1
_GEOMETRY_TRIANGLE = 0
_SCENE_FLAG_COMPACT, _SCENE_FLAG_ROBUST = 1 << 1, 1 << 2
_BUILD_QUALITY_MEDIUM = 1
_ERRORS = {1: "unknown error", 2: "invalid argument", 3: "invalid operation", 4: "out of memory", 5: "unsupported CPU"}

_P = ctypes.c_size_t  # pointers and handles pass as machine words (one integer register on every ABI here)
_SIGNATURES = {
    "rtcNewDevice": ([ctypes.c_char_p], _P),
    "rtcGetDeviceError": ([_P], ctypes.c_int),
    "rtcNewScene": ([_P], _P),
    "rtcSetSceneFlags": ([_P, ctypes.c_int], None),
    "rtcSetSceneBuildQuality": ([_P, ctypes.c_int], None),
    "rtcNewGeometry": ([_P, ctypes.c_int], _P),
    "rtcSetGeometryBuildQuality": ([_P, ctypes.c_int], None),
    "rtcSetSharedGeometryBuffer": ([_P, ctypes.c_int, ctypes.c_uint, ctypes.c_int, _P, _P, _P, _P], None),
    "rtcCommitGeometry": ([_P], None),
    "rtcAttachGeometry": ([_P, _P], ctypes.c_uint),
    "rtcReleaseGeometry": ([_P], None),
    "rtcCommitScene": ([_P], None),
    "rtcReleaseScene": ([_P], None),
    "rtcOccluded1": ([_P, _P, _P], None),
    "rtcIntersect1": ([_P, _P, _P], None),
}

_STATE: dict = {}
_LOCK = threading.Lock()


def library_path() -> Path:
    """The Embree 4 shared library that the installed embreex wheel bundles (or links).

    >>> library_path().name.startswith(("libembree4", "embree4"))
    True
    """
    import embreex

    here = Path(embreex.__file__).resolve().parent
    for folder in (here.parent / "embreex.libs", here, here / ".dylibs", here.parent / "embreex.dylibs"):
        found = sorted(folder.glob("libembree4*")) + sorted(folder.glob("embree4*.dll"))
        if found:
            return found[0]
    raise PrtkitError("the compact ray scene needs Embree 4's library, which was not found beside embreex")


def _embree_library() -> ctypes.CDLL:
    """Embree 4 as embreex loads it: the bundled file, else (POSIX) through embreex's own extension, whose
    handle resolves Embree's symbols from the library it links (conda's or a system Embree)."""
    try:
        return ctypes.CDLL(str(library_path()))
    except PrtkitError:
        if os.name == "nt":
            raise
        from embreex import rtcore_scene

        return ctypes.CDLL(rtcore_scene.__file__)


def _state() -> dict:
    """The library (argument types set) and one device per process; made once (numba's loops: :func:`_numba`).

    A forked child (a Dask worker) makes its own device: the parent's build threads are not in it.
    """
    with _LOCK:
        if _STATE.get("pid") != os.getpid():
            _STATE.clear()
            lib = _embree_library()
            for name, (args, res) in _SIGNATURES.items():
                fn = getattr(lib, name)
                fn.argtypes, fn.restype = args, res
            device = lib.rtcNewDevice(None)
            if not device:
                raise PrtkitError("Embree could not create a device")
            _STATE.update(lib=lib, device=device, pid=os.getpid())
        return _STATE


def _numba() -> tuple:
    """numba's tracing loops (compiled on first use: only a compact scene without prtkit's loops needs them)."""
    st = _state()
    with _LOCK:
        if "kernels" not in st:
            st["kernels"] = _compile(st["lib"])
        return st["kernels"]


def _compile(lib):
    """The two tracing loops, compiled by numba with the GIL released (numba imported only here)."""
    import numba

    occluded1, intersect1 = lib.rtcOccluded1, lib.rtcIntersect1

    @numba.njit(nogil=True)
    def aligned(floats):  # pragma: no cover - compiled
        """A zeroed 16-byte aligned float32 buffer of ``floats`` (Embree's RTCRay / RTCRayHit alignment)."""
        buf = np.zeros(floats + 4, np.float32)
        off = ((16 - buf.ctypes.data % 16) % 16) // 4
        return buf[off : off + floats]

    @numba.njit(nogil=True)
    def set_ray(r, ru, o, d, t, i):  # pragma: no cover - compiled
        r[0], r[1], r[2], r[3] = o[i, 0], o[i, 1], o[i, 2], 0.0  # org, tnear
        r[4], r[5], r[6], r[7] = d[i, 0], d[i, 1], d[i, 2], 0.0  # dir, time
        r[8] = t[i]
        ru[9], ru[10], ru[11] = 0xFFFFFFFF, 0, 0  # mask: every geometry; id; flags

    @numba.njit(nogil=True)
    def occluded(scene, o, d, t, out):  # pragma: no cover - compiled
        r = aligned(12)
        ru = r.view(np.uint32)
        for i in range(o.shape[0]):
            set_ray(r, ru, o, d, t, i)
            occluded1(scene, r.ctypes.data, 0)
            out[i] = r[8] < 0.0  # Embree sets tfar to -inf for an occluded ray

    @numba.njit(nogil=True)
    def intersect(scene, o, d, t, prim, u, v, tout):  # pragma: no cover - compiled
        r = aligned(24)  # RTCRayHit: 96 bytes in Embree 4.4 (instPrimID after instID), written in full
        ru = r.view(np.uint32)
        for i in range(o.shape[0]):
            set_ray(r, ru, o, d, t, i)
            ru[17], ru[18], ru[19] = 0xFFFFFFFF, 0xFFFFFFFF, 0xFFFFFFFF  # primID, geomID, instID: invalid
            intersect1(scene, r.ctypes.data, 0)
            if ru[18] == 0xFFFFFFFF:
                prim[i], u[i], v[i] = -1, 0.0, 0.0
            else:
                prim[i], u[i], v[i] = ru[17], r[15], r[16]
            tout[i] = r[8]

    return occluded, intersect


class CapiScene:
    """An Embree BVH over one triangle soup, sharing the float32/uint32 buffers it holds: compact (a third
    of the memory, slower) or embreex's own build (``compact=False``: embreex's hits, bit for bit).

    positions (V, 3) and faces (F, 3) with indices in [0, V); copied once into
    ``positions`` (float32, a view of the padded vertex buffer Embree reads) and
    ``faces`` (int32, a view of the uint32 index buffer).  Single-threaded
    primitives :meth:`occluded` and :meth:`intersect` release the GIL; ``loops`` is prtkit's compiled
    loops on this scene (:class:`prtkit.geometry.embree_loops.Loops`), None where they are not built.

    >>> import numpy as np
    >>> from prtkit.geometry.embree_compact import CapiScene
    >>> s = CapiScene(np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]), np.array([[0, 1, 2]]), compact=False)
    >>> o, d = np.array([[0.0, 0, 2], [5, 5, 2]], np.float32), np.array([[0.0, 0, -1]] * 2, np.float32)
    >>> s.occluded(o, d, np.full(2, np.inf, np.float32)).tolist()
    [True, False]
    """

    def __init__(self, positions: np.ndarray, faces: np.ndarray, compact: bool = True):
        from .embree_loops import Loops, loops

        st = _state()
        lib, n_v, n_f = st["lib"], len(positions), len(faces)
        lib.rtcGetDeviceError(st["device"])  # clears this thread's last code: the check below is this build's
        # Embree reads vertices with 16-byte loads: one float of padding after the last one.
        self._vertex = np.zeros(3 * n_v + 1, dtype=np.float32)
        self._vertex[: 3 * n_v] = np.asarray(positions, dtype=np.float32).reshape(-1)
        self._index = np.empty((n_f, 3), dtype=np.uint32)
        self._index[:] = faces  # in place: no int64 -> uint32 temporary of the whole array
        self.positions = self._vertex[: 3 * n_v].reshape(n_v, 3)
        self.faces = self._index.view(np.int32)
        self._lib = lib
        self.compact = bool(compact)
        # The scene and the buffers it reads go together, when the last of this object and its loops goes.
        self._handle = _Handle(lib, self._vertex, self._index)
        self._handle.scene = lib.rtcNewScene(st["device"])
        geom = lib.rtcNewGeometry(st["device"], _GEOMETRY_TRIANGLE)
        if self.compact:
            lib.rtcSetSceneFlags(self._scene, _SCENE_FLAG_COMPACT)
            lib.rtcSetSceneBuildQuality(self._scene, _BUILD_QUALITY_MEDIUM)
            lib.rtcSetGeometryBuildQuality(geom, _BUILD_QUALITY_MEDIUM)
        else:  # embreex's EmbreeScene(robust=True) with a TriangleMesh: the same BVH, so the same hits
            lib.rtcSetSceneFlags(self._scene, _SCENE_FLAG_ROBUST)
        lib.rtcSetSharedGeometryBuffer(geom, _BUFFER_VERTEX, 0, _FORMAT_FLOAT3, self._vertex.ctypes.data, 0, 12, n_v)
        lib.rtcSetSharedGeometryBuffer(geom, _BUFFER_INDEX, 0, _FORMAT_UINT3, self._index.ctypes.data, 0, 12, n_f)
        lib.rtcCommitGeometry(geom)
        lib.rtcAttachGeometry(self._scene, geom)
        lib.rtcReleaseGeometry(geom)
        lib.rtcCommitScene(self._scene)
        err = lib.rtcGetDeviceError(st["device"])
        if err:
            self.close()
            raise PrtkitError(f"Embree could not build the ray scene: {_ERRORS.get(err, f'error {err}')}")
        native = loops()
        self.loops = Loops(native, lib, self._handle) if native is not None else None
        self._kernels: tuple = () if self.loops is not None else _numba()

    def occluded(self, o: np.ndarray, d: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Bool (N,) for float32 origins (N, 3), unit directions (N, 3) and tfar (N,)."""
        if self.loops is not None:
            return self.loops.occluded(o, d, t)
        out = np.empty(len(o), dtype=np.bool_)
        self._kernels[0](self._scene, o, d, t, out)
        return out

    def intersect(self, o: np.ndarray, d: np.ndarray, t: np.ndarray):
        """Closest hits: prim (N,) int32 (-1 for a miss), u, v barycentrics, t (the ray's tfar on a miss)."""
        if self.loops is not None:
            return self.loops.intersect(o, d, t)
        n = len(o)
        prim, (u, v, tout) = np.empty(n, np.int32), (np.empty(n, np.float32) for _ in range(3))
        self._kernels[1](self._scene, o, d, t, prim, u, v, tout)
        return prim, u, v, tout

    @property
    def _scene(self) -> int:
        return self._handle.scene

    def close(self) -> None:
        """Release Embree's scene now (its loops then refuse to trace; the buffers go with the last holder)."""
        if getattr(self, "_handle", None) is not None:
            self._handle.release()


class _Handle:
    """An ``RTCScene`` and the vertex/index buffers Embree reads, released with the last of its holders."""

    def __init__(self, lib, vertex: np.ndarray, index: np.ndarray):
        self.lib, self.vertex, self.index, self.scene = lib, vertex, index, 0

    def release(self) -> None:
        if self.scene:
            self.lib.rtcReleaseScene(self.scene)
            self.scene = 0

    def __del__(self) -> None:
        self.release()


class CompactScene(CapiScene):
    """Embree's compact BVH (:class:`CapiScene` with ``compact=True``)."""

    def __init__(self, positions: np.ndarray, faces: np.ndarray):
        super().__init__(positions, faces, compact=True)
