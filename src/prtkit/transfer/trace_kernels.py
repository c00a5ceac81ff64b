"""Compiled per-ray loops of the bakers (numba, GIL released), each the same bits as the numpy code it replaces.

Around Embree's own time a bake spends its CPU on making rays and summing what they return: numpy does that
in several passes over (rays, 3) temporaries, 30-300 % of Embree's time at the bunny's sizes (issue 30).
These loops do it in one pass per ray, with the GIL released, so the worker threads of
:func:`prtkit.transfer.tracing.run_blocks` overlap them with each other's Embree calls.

Every loop evaluates the same IEEE operations in the same order as the numpy formula it stands for (a
product of two float32 is one float32 multiply; no fastmath, so LLVM neither reassociates nor fuses a
multiply and an add into an FMA), so a bake's bytes are those of the numpy path on any CPU; the tests
compare the two.  numba is imported only for bakes of at least :data:`MIN_KERNEL_RAYS` rays
(:data:`MIN_TRACER_RAYS` for the SH bakers' cheaper rays): its import and first call cost about 0.8 s of
CPU, more than a small bake takes.  ``PRTKIT_NUMBA=0``, a missing or failing numba: numpy does the work.

* :func:`frame_rays` -- a vertex block's origins and directions, each vertex's frame applied to the shared
  pattern (:meth:`prtkit.transfer.tracing.Tracer.rays`);
* in :mod:`.wavelet_kernels`: the wavelet bakes' strata and their rays, the texel sums of what the rays
  return, and the per-row Haar transform, quantisation and non-zero extraction (diffuse and glossy).

Measured on the bunny (2-core EPYC, one thread's CPU time against Embree's for the same rays): the glossy
wavelet bake's work beside the rays fell from about 250 % to about 65 % of Embree's time.
"""

from __future__ import annotations

import os
import threading
import warnings

#: Bakes of fewer rays than this keep numpy: numba's import and first call cost about 0.8 s of CPU here,
#: which a wavelet bake's strata (numpy: ~160 ns each, compiled: ~30 ns) repay from about 5M rays.
MIN_KERNEL_RAYS = 1 << 22
#: ... for the SH baker's rays, which numpy makes at ~24 ns each (compiled: ~4 ns): from about 40M rays.
MIN_TRACER_RAYS = 1 << 26
#: Once the loops are loaded (an earlier bake in this process), bakes from this many rays use them.
MIN_LOADED_RAYS = 1 << 16

_KERNELS: dict | None = None
_LOCK = threading.Lock()
_FAILED: str | None = None


def _frame_rays(frames, pattern, origins, lo, hi, o_out, d_out):
    # d = frame @ pattern row as (f0 p0 + f1 p1) + f2 p2, float32 throughout: Tracer.rays' formula.
    r_count = pattern.shape[0]
    for v in range(lo, hi):
        base = (v - lo) * r_count
        ox, oy, oz = origins[v, 0], origins[v, 1], origins[v, 2]
        f00, f01, f02 = frames[v, 0, 0], frames[v, 0, 1], frames[v, 0, 2]
        f10, f11, f12 = frames[v, 1, 0], frames[v, 1, 1], frames[v, 1, 2]
        f20, f21, f22 = frames[v, 2, 0], frames[v, 2, 1], frames[v, 2, 2]
        for r in range(r_count):
            px, py, pz = pattern[r, 0], pattern[r, 1], pattern[r, 2]
            k = base + r
            d_out[k, 0] = (f00 * px + f01 * py) + f02 * pz
            d_out[k, 1] = (f10 * px + f11 * py) + f12 * pz
            d_out[k, 2] = (f20 * px + f21 * py) + f22 * pz
            o_out[k, 0] = ox
            o_out[k, 1] = oy
            o_out[k, 2] = oz


def _compile() -> dict:
    import numba

    from . import wavelet_kernels

    def jit(fn):
        # error_model "numpy": no zero-division checks in the integer index arithmetic (every float
        # division is guarded by the caller's own test, so the results are the same).
        try:
            return numba.njit(nogil=True, cache=True, error_model="numpy")(fn)
        except Exception:  # pragma: no cover - no writable cache location: compile in memory
            return numba.njit(nogil=True, error_model="numpy")(fn)

    out = {"frame_rays": jit(_frame_rays)}
    out.update(wavelet_kernels.compile_kernels(jit))
    return out


def kernels(rays: int, minimum: int | None = None) -> dict | None:
    """The compiled loops for a bake of ``rays`` rays, or None: numpy should do it (fewer than ``minimum``
    rays, default :data:`MIN_KERNEL_RAYS`, unless the loops are loaded already; numba off, missing or failed:
    the reason is warned once).

    >>> from prtkit.transfer.trace_kernels import kernels
    >>> kernels(10) is None  # a small bake never imports numba
    True
    """
    global _KERNELS, _FAILED
    least = MIN_LOADED_RAYS if _KERNELS is not None else MIN_KERNEL_RAYS if minimum is None else minimum
    if rays < least or os.environ.get("PRTKIT_NUMBA", "1") == "0":
        return None
    with _LOCK:  # a preload thread may be importing numba: wait for it rather than import it twice
        if _KERNELS is None and _FAILED is None:
            try:
                _KERNELS = _compile()
            except Exception as exc:  # ImportError, or a numba that does not work here
                _FAILED = f"{type(exc).__name__}: {exc}"
                warnings.warn(f"prtkit: numba unavailable ({_FAILED}); baking in numpy", RuntimeWarning, stacklevel=2)
    return _KERNELS


def preload(rays: int) -> None:
    """Start importing numba and the loops in a background thread when a bake of ``rays`` rays will use them:
    the import (~0.4 s, partly in C) then overlaps the caller's own set-up (a BRDF's SVD, the scene build).

    >>> from prtkit.transfer.trace_kernels import preload
    >>> preload(10)  # a small bake: nothing started
    """
    if _KERNELS is None and _FAILED is None and rays >= MIN_KERNEL_RAYS and os.environ.get("PRTKIT_NUMBA", "1") != "0":
        threading.Thread(target=kernels, args=(rays,), name="prtkit-numba-preload", daemon=True).start()


def frame_rays(kern: dict, frames, pattern, origins, lo: int, hi: int, o_out, d_out) -> None:
    """Fill o_out, d_out ((hi - lo) R, 3) float32 with the origins and directions of vertices lo..hi: frames
    (V, 3, 3), pattern (R, 3) and origins (V, 3), all float32 and C-contiguous; the bits of
    :meth:`prtkit.transfer.tracing.Tracer.rays`."""
    kern["frame_rays"](frames, pattern, origins, lo, hi, o_out, d_out)


__all__ = ["MIN_KERNEL_RAYS", "MIN_LOADED_RAYS", "MIN_TRACER_RAYS", "frame_rays", "kernels", "preload"]
