"""Native work that cannot be interrupted, run where a signal still ends it: a forked child process.

A C++ library such as xatlas holds the main thread until it returns: Python runs its signal handlers
only then, so Ctrl-C and SIGTERM wait (the issue-31 probe saw xatlas grow by 420 MB/s for minutes,
ignoring SIGTERM).  :func:`in_child` runs the call in a forked child and waits for its answer in
Python, in short slices, so a signal raises in the parent at once; the parent then kills the child
(SIGKILL) and re-raises.  The child inherits the arrays (fork copies memory lazily) and sends the
result back pickled; an exception in the child is raised again in the parent.

A fork copies only the calling thread: the function must not need another thread's lock (BLAS thread
pools, Embree's scene).  xatlas builds its own threads and allocates its own memory.

Example
-------
>>> import math
>>> in_child(math.sqrt, 16.0)
4.0
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from collections.abc import Callable
from typing import Any


def _child(conn, fn: Callable[..., Any], args: tuple) -> None:
    code = 0
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):  # the parent decides: it kills this child when signalled
            signal.signal(sig, signal.SIG_DFL)
        try:
            conn.send((True, fn(*args)))
        except BaseException as exc:  # noqa: BLE001  (sent to the parent, which raises it)
            conn.send((False, exc))
    except BaseException:  # noqa: BLE001  (an unpicklable result or a closed pipe: the parent reports it)
        code = 1
    finally:
        os._exit(code)  # no atexit handlers, no flush of the parent's buffers copied by the fork


def _died(proc) -> RuntimeError:
    proc.join(5)
    return RuntimeError(f"the child process ended without an answer (exit status {proc.exitcode})")


def in_child(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` computed in a forked child; a signal in the parent kills the child and raises at once.

    Raises what ``fn`` raised, or RuntimeError if the child died without an answer (killed, out of memory).
    Where ``fork`` is not available the call runs here.

    >>> from prtkit.geometry.native import in_child
    >>> in_child(pow, 2, 10)
    1024
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        return fn(*args)
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, fn, args), daemon=True)
    try:
        proc.start()
        child.close()
        while not parent.poll(0.05):  # short waits in Python: a signal handler runs between them
            if not proc.is_alive() and not parent.poll(0):
                raise _died(proc)
        try:
            ok, value = parent.recv()
        except EOFError:  # the child closed the pipe as it died
            raise _died(proc) from None
    finally:
        if proc.is_alive():
            with contextlib.suppress(OSError):
                proc.kill()
        if proc.pid is not None:
            proc.join()
        parent.close()
    if not ok:
        raise value
    return value


__all__ = ["in_child"]
