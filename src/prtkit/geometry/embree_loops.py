"""prtkit's compiled per-ray loops around Embree 4 (``embree_rays.c``, built by ``setup.py`` when the
package is installed), called through ctypes with the GIL released.

embreex casts one ray at a time from arrays a caller has filled: a bake writes 24 bytes of origin and
direction per ray, embreex reads them back, and the arithmetic that made them (each vertex's frame applied
to the shared pattern) costs numpy 15 passes over memory.  The loops here make each ray in registers and
hand it straight to ``rtcOccluded1`` / ``rtcIntersect1`` of the same Embree library embreex bundles, on
the same scene build (:class:`prtkit.geometry.embree_compact.CapiScene`), so the hits are Embree's, bit
for bit the ones embreex returns (``tests/geometry/test_embree_loops.py`` compares them ray by ray).
Measured on the bunny (1024 rays, one thread): the fused shadow loop takes 0.96x the CPU of embreex's own
``run`` for rays made beforehand (issue 30; ``benchmarks/bench_bake.py``).

The library is optional.  Without it (no C compiler at install, ``PRTKIT_NATIVE=0``) :func:`loops` is
None and the callers use embreex and numpy: the same bytes, more time.

Shapes: float32 rays, ``origins`` (V, 3), ``frames`` (V, 3, 3) row-major (world = frame @ local),
``pattern`` (R, 3); the ray direction of vertex w and pattern row r is ``(f[:, 0] p0 + f[:, 1] p1) + f[:, 2] p2``
in float32 (:meth:`prtkit.transfer.tracing.Tracer.rays`' formula), tnear 0, every mask bit set.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import threading
import warnings

import numpy as np

_P = ctypes.c_void_p
_I = ctypes.c_int64
_LOCK = threading.Lock()
_STATE: dict = {}
_FUNCTIONS = (
    "prtkit_occluded",
    "prtkit_intersect",
    "prtkit_frame_rays",
    "prtkit_frame_occluded",
    "prtkit_frame_facing",
    "prtkit_point_hits",
    "prtkit_glossy_strata",
)


def library_file() -> str | None:
    """Where the compiled loops are (found without importing them: they are a plain C library), or None.

    >>> from prtkit.geometry.embree_loops import library_file
    >>> library_file() is None or library_file().endswith(".so") or library_file().endswith(".pyd")
    True
    """
    spec = importlib.util.find_spec("prtkit.geometry._embree_rays")
    return spec.origin if spec is not None and spec.origin and os.path.isfile(spec.origin) else None


def loops() -> ctypes.CDLL | None:
    """The loaded loops library (argument types set), or None: not built, built from an older
    ``embree_rays.c`` (a function missing: a warning, once), or ``PRTKIT_NATIVE=0``.

    >>> from prtkit.geometry.embree_loops import loops
    >>> loops() is None or hasattr(loops(), "prtkit_frame_occluded")
    True
    """
    if os.environ.get("PRTKIT_NATIVE", "1") == "0":
        return None
    with _LOCK:
        if "lib" not in _STATE:
            path = library_file()
            lib = None
            if path is not None:
                try:
                    lib = ctypes.CDLL(path)
                except OSError:  # pragma: no cover - a build for another platform: embreex does the work
                    lib = None
            missing = [name for name in _FUNCTIONS if lib is not None and not hasattr(lib, name)]
            if missing:  # an editable install not rebuilt since the C file grew: embreex, the same bytes
                warnings.warn(f"{path}: prtkit's compiled ray loops lack {', '.join(missing)} (built from an "
                              "older embree_rays.c; rebuild with setup.py build_ext); embreex casts the rays",
                              RuntimeWarning, stacklevel=2)  # fmt: skip
                lib = None
            if lib is not None:
                strided: list = [_P, _I, _I, _P, _I, _I, _P, _I]
                lib.prtkit_occluded.argtypes = [_P, _P, *strided, _P]
                lib.prtkit_intersect.argtypes = [_P, _P, *strided, _P, _P, _P, _P]
                framed: list = [_P, _P, _P, _P, _P]
                lib.prtkit_frame_occluded.argtypes = [*framed, _I, _I, _I, ctypes.c_float, _P]
                lib.prtkit_frame_facing.argtypes = [*framed, _P, _I, _I, _I, ctypes.c_float, _P]
                lib.prtkit_frame_rays.argtypes = [_P, _P, _P, _I, _I, _I, _P, _P]
                lib.prtkit_glossy_strata.argtypes = [_P, _P, ctypes.c_uint64, _I, _I, _I, *[_P] * 3, ctypes.c_float]
                lib.prtkit_glossy_strata.argtypes += [_P] * 4
                lib.prtkit_point_hits.argtypes = [_P, _P, _P, _P, _I, _I, _I, ctypes.c_float, _P, _P, _P, _P, _P, _P]
                for name in _FUNCTIONS:
                    getattr(lib, name).restype = None
                lib.prtkit_glossy_strata.restype = _I  # how many strata were kept
            _STATE["lib"] = lib
        return _STATE["lib"]


def backend() -> str:
    """What casts the CPU's rays: ``"prtkit-loops"`` (this module's compiled loops) or ``"embreex"`` (not built,
    built from an older file, or ``PRTKIT_NATIVE=0``); ``prtkit bake --json`` reports it as ``tracer``.

    >>> backend() in ("prtkit-loops", "embreex")
    True
    """
    return "prtkit-loops" if loops() is not None else "embreex"


def _strided(a: np.ndarray) -> tuple[int, int, int]:
    # (N, 3) float32 of any strides: the data pointer and the two strides in elements.
    s = a.itemsize
    return a.ctypes.data, a.strides[0] // s, a.strides[1] // s


def _rays(o: np.ndarray, d: np.ndarray, t: np.ndarray) -> tuple:
    for a in (o, d):
        if a.dtype != np.float32 or a.ndim != 2 or a.shape[1] != 3 or any(x % 4 for x in a.strides):
            raise ValueError(f"rays: expected float32 (N, 3) arrays, got {a.dtype} {a.shape}")
    if t.dtype != np.float32 or t.shape != (len(o),) or not t.flags.c_contiguous or len(d) != len(o):
        raise ValueError("rays: tfar must be contiguous float32 (N,), as many as the origins and directions")
    return (*_strided(o), *_strided(d), t.ctypes.data, len(o))


class Loops:
    """The loops bound to one Embree scene of library ``embree`` (the ctypes CDLL whose ``rtcOccluded1`` and
    ``rtcIntersect1`` they call).  ``handle``: the object that owns the ``RTCScene`` (its ``scene``
    attribute, 0 once released) and the buffers Embree reads; the loops hold it, so the scene lives as long
    as they do (a bare handle integer would dangle once its owner is collected)."""

    def __init__(self, lib: ctypes.CDLL, embree: ctypes.CDLL, handle):
        self._lib, self._handle = lib, handle
        self._occluded1 = ctypes.cast(embree.rtcOccluded1, _P).value
        self._intersect1 = ctypes.cast(embree.rtcIntersect1, _P).value

    @property
    def _scene(self) -> int:
        scene = self._handle.scene
        if not scene:
            raise ValueError("scene: the Embree scene was closed")
        return scene

    def occluded(self, o: np.ndarray, d: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Bool (N,): something lies along each ray (o, d (N, 3) float32 of any strides, tfar t (N,))."""
        out = np.empty(len(o), np.bool_)
        self._lib.prtkit_occluded(self._occluded1, self._scene, *_rays(o, d, t), out.ctypes.data)
        return out

    def intersect(self, o: np.ndarray, d: np.ndarray, t: np.ndarray) -> tuple:
        """Closest hits: prim (N,) int32 (-1 for a miss, then u = v = 0), u, v, the ray's tfar (float32)."""
        n = len(o)
        prim, (u, v, tout) = np.empty(n, np.int32), (np.empty(n, np.float32) for _ in range(3))
        args = (*_rays(o, d, t), prim.ctypes.data, u.ctypes.data, v.ctypes.data, tout.ctypes.data)
        self._lib.prtkit_intersect(self._intersect1, self._scene, *args)
        return prim, u, v, tout

    def frame_rays(self, origins, frames, pattern, lo: int, hi: int, o_out, d_out) -> None:
        """Write the rays of vertices lo..hi into o_out, d_out (contiguous float32 ((hi - lo) R, 3)): the rays
        :meth:`frame_occluded` casts, bit for bit those of the numpy formula."""
        origins, frames, pattern = _framed(origins, frames, pattern, lo, hi)
        n = (hi - lo) * len(pattern)
        for a in (o_out, d_out):
            if a.dtype != np.float32 or a.shape != (n, 3) or not a.flags.c_contiguous:
                raise ValueError(f"rays: expected contiguous float32 ({n}, 3) outputs, got {a.dtype} {a.shape}")
        args = (origins.ctypes.data, frames.ctypes.data, pattern.ctypes.data, lo, hi, len(pattern))
        self._lib.prtkit_frame_rays(*args, o_out.ctypes.data, d_out.ctypes.data)

    def frame_occluded(self, origins, frames, pattern, lo: int, hi: int, tfar: float, out=None) -> np.ndarray:
        """(hi - lo, R) bool: whether each ray of vertices lo..hi, made from its frame and the pattern,
        escapes (reaches ``tfar``, which may be inf).  ``out``: a reused uint8 buffer of at least that size."""
        origins, frames, pattern = _framed(origins, frames, pattern, lo, hi)
        r = len(pattern)
        n = (hi - lo) * r
        if out is not None and (out.dtype not in (np.uint8, np.bool_) or not out.flags.c_contiguous):
            raise ValueError(f"out: expected a contiguous uint8 buffer, got {out.dtype}")
        buf = np.empty(n, np.uint8) if out is None or out.size < n else out.reshape(-1)[:n]
        self._lib.prtkit_frame_occluded(
            self._occluded1, self._scene, origins.ctypes.data, frames.ctypes.data, pattern.ctypes.data,
            lo, hi, r, _tfar(tfar), buf.ctypes.data,
        )  # fmt: skip
        return buf.view(np.bool_).reshape(hi - lo, r)

    def frame_facing(self, origins, frames, pattern, normals, lo: int, hi: int, tfar: float) -> np.ndarray:
        """(hi - lo, R) uint8 for the same rays: 0 escapes, 1 hits the front of its triangle (n.d < 0 in
        float64 with ``normals`` (F, 3) float64 unit face normals), 2 hits a back."""
        origins, frames, pattern = _framed(origins, frames, pattern, lo, hi)
        _check_normals(normals, self._handle)
        r = len(pattern)
        code = np.empty((hi - lo, r), np.uint8)
        self._lib.prtkit_frame_facing(
            self._intersect1, self._scene, origins.ctypes.data, frames.ctypes.data, pattern.ctypes.data,
            normals.ctypes.data, lo, hi, r, _tfar(tfar), code.ctypes.data,
        )  # fmt: skip
        return code

    def point_hits(self, points, dirs, normals, tfar) -> tuple:
        """Closest hits of the rays from each point (P, 3) along each shared direction (R, 3), float32,
        point-major: prim (P R,) int32 (-1: a miss), u, v, t (float32), back (bool: n.d > 0 in float64 with
        ``normals`` (F, 3) float64 unit face normals)."""
        for name, a in (("points", points), ("dirs", dirs)):
            if a.dtype != np.float32 or a.ndim != 2 or a.shape[1] != 3 or not a.flags.c_contiguous:
                raise ValueError(f"{name}: expected contiguous float32 (N, 3)")
        _check_normals(normals, self._handle)
        n = len(points) * len(dirs)
        prim, u, v, t = np.empty(n, np.int32), np.empty(n, np.float32), np.empty(n, np.float32), np.empty(n, np.float32)
        back = np.empty(n, np.uint8)
        self._lib.prtkit_point_hits(
            self._intersect1, self._scene, points.ctypes.data, dirs.ctypes.data, 0, len(points), len(dirs),
            _tfar(tfar), normals.ctypes.data, prim.ctypes.data, u.ctypes.data, v.ctypes.data, t.ctypes.data,
            back.ctypes.data,
        )  # fmt: skip
        return prim, u, v, t, back.view(np.bool_)

    def glossy_strata(self, s0, lo, hi, m, centres, frames, origins, tfar, bounds, loc_out, index_out, occ_out):
        """The glossy wavelet bake's strata of vertices lo..hi made and cast at once: the kept strata's local
        directions into loc_out (cap, 3) float64, their indices into index_out (cap,) int64 and whether each
        ray is occluded into occ_out (cap,) uint8, as ``wavelet_kernels._glossy_rays`` and an occlusion call
        would (the same bits); returns how many.  cap >= (hi - lo) 6 m^2; bounds: the four row/stratum bounds."""
        cap = (hi - lo) * 6 * m * m
        arrays = (("centres", centres, np.float64, (m,)), ("frames", frames, np.float64, None),
                  ("origins", origins, np.float32, None), ("bounds", bounds, np.float64, (4,)),
                  ("loc_out", loc_out, np.float64, None), ("index_out", index_out, np.int64, None),
                  ("occ_out", occ_out, np.uint8, None))  # fmt: skip
        for name, a, dtype, shape in arrays:
            if a.dtype != dtype or not a.flags.c_contiguous or (shape is not None and a.shape != shape):
                raise ValueError(f"{name}: expected contiguous {np.dtype(dtype).name}, got {a.dtype} {a.shape}")
        if (
            frames.shape[1:] != (3, 3)
            or origins.shape[1:] != (3,)
            or not 0 <= lo <= hi <= min(len(frames), len(origins))
        ):
            raise ValueError(f"frames/origins: expected (V, 3, 3) and (V, 3) covering vertices {lo}..{hi}")
        if len(loc_out) < cap or len(index_out) < cap or len(occ_out) < cap or loc_out.shape[1:] != (3,):
            raise ValueError(f"loc_out/index_out/occ_out: room for {cap} strata needed")
        return self._lib.prtkit_glossy_strata(
            self._occluded1, self._scene, int(s0), lo, hi, m, centres.ctypes.data, frames.ctypes.data,
            origins.ctypes.data, _tfar(tfar), bounds.ctypes.data, loc_out.ctypes.data, index_out.ctypes.data,
            occ_out.ctypes.data,
        )  # fmt: skip


def _tfar(tfar) -> np.float32:
    # None is no limit (Tracer's convention); np.float32(None) would be NaN, a ray Embree never answers.
    t = np.float32(np.inf if tfar is None else tfar)
    if np.isnan(t):
        raise ValueError("tfar: expected a number or inf, got NaN")
    return t


def _check_normals(normals, handle) -> None:
    # The loops index normals by Embree's prim id: one row per face of the scene, or they read past the end.
    faces = len(handle.index)
    if normals.dtype != np.float64 or normals.ndim != 2 or normals.shape[1] != 3 or not normals.flags.c_contiguous:
        raise ValueError(f"normals: expected contiguous float64 ({faces}, 3), got {normals.dtype} {normals.shape}")
    if len(normals) < faces:
        raise ValueError(f"normals: {len(normals)} rows for a scene of {faces} faces")


def _framed(origins, frames, pattern, lo, hi):
    for name, a, tail in (("origins", origins, (3,)), ("frames", frames, (3, 3)), ("pattern", pattern, (3,))):
        if a.dtype != np.float32 or a.shape[1:] != tail or not a.flags.c_contiguous:
            raise ValueError(f"{name}: expected contiguous float32 (N, {', '.join(map(str, tail))})")
    if len(origins) != len(frames) or not 0 <= lo <= hi <= len(origins):
        raise ValueError(f"origins/frames: {len(origins)} and {len(frames)} rows for vertices {lo}..{hi}")
    return origins, frames, pattern


__all__ = ["Loops", "backend", "library_file", "loops"]
