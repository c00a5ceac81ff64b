"""Streamed bakes on Dask distributed: vertex blocks as tasks, the scene shipped once per worker.

:class:`DaskRunner` is a runner for :func:`prtkit.scale.stream.bake_streamed`
(the CLI's ``--scheduler ADDRESS``).  The mesh, blockers and options are
scattered to every worker once (``broadcast=True``); each worker process
builds the Embree scene once per bake (:func:`_job`, cached by the bake's
token) and every task traces a run of consecutive blocks with the same block
kernels as a local bake (:class:`prtkit.transfer.blockwise.DiffuseBlocks`),
so the gathered rows are bit-identical to a local bake's.  Interreflection
bounces are dependent stages: bounce b starts once bounce b - 1 of every
vertex is back, and that previous bounce is broadcast to the workers.
The client writes each task's rows into the checkpoint as they arrive, so a
distributed bake resumes like a local one (docs/scale.md).
"""

from __future__ import annotations

import hashlib
import logging
import pickle
import threading
from collections.abc import Iterator, Sequence

import numpy as np

from ..errors import ParameterError

#: Rays per task: a run of blocks big enough to hide the scheduler's per-task cost (about 1 ms).
TASK_RAYS = 1 << 21

_JOBS: dict = {}
#: Scenes this process has built (one per bake and worker; read by the tests through ``client.run``).
BUILDS = 0
_JOBS_LOCK = threading.Lock()


def parse_scheduler(address: str) -> tuple[str, object]:
    """("local", N) for ``local:N`` (N workers, 1..256), else ("address", the scheduler address).

    Examples
    --------
    >>> from prtkit.scale.distributed import parse_scheduler
    >>> parse_scheduler("local:4"), parse_scheduler(" tcp://10.0.0.1:8786 ")
    (('local', 4), ('address', 'tcp://10.0.0.1:8786'))
    >>> parse_scheduler("local:0")
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: scheduler: local:N needs N workers, an integer 1..256, got 'local:0'
    """
    text = str(address).strip()
    if text.startswith("local:"):
        n = text[len("local:") :]
        if not n.isdigit() or not 1 <= int(n) <= 256:
            raise ParameterError("scheduler", f"local:N needs N workers, an integer 1..256, got {address!r}")
        return "local", int(n)
    if not text or any(c.isspace() for c in text):
        raise ParameterError("scheduler", f"expected a scheduler address (tcp://host:8786) or local:N, got {address!r}")
    return "address", text


def _job(payload, token: str):
    """The worker's DiffuseBlocks of bake ``token``: built (scene and all) the first time, then reused."""
    from ..transfer.blockwise import DiffuseBlocks

    global BUILDS
    with _JOBS_LOCK:
        job = _JOBS.get(token)
        if job is None:
            _JOBS.clear()  # one bake at a time per worker: drop the previous bake's scene
            if callable(payload[0]):  # another job's blocks (scale/probes_stream.py): (factory, arguments)
                job = _JOBS[token] = payload[0](*payload[1])
            else:
                mesh, blockers, options, albedo, unshadowed = payload
                job = _JOBS[token] = DiffuseBlocks(mesh, options, blockers, albedo, unshadowed)
            job.scene  # noqa: B018 - built here, once, not inside the first task's timing
            BUILDS += 1
        return job


def _task(payload, token: str, kind: str, blocks: Sequence[tuple[int, int, int]], prev=None):
    """Run ``kind`` ("direct" or "bounce") over ``blocks`` on a worker: [(index, rows), ...]."""
    from threadpoolctl import threadpool_limits

    job = _job(payload, token)
    with threadpool_limits(1, user_api="blas"):
        if kind == "direct":
            return [(i, job.direct(lo, hi)) for i, lo, hi in blocks]
        return [(i, job.bounce(lo, hi, prev)) for i, lo, hi in blocks]


class DaskRunner:
    """Runs the blocks of a streamed bake on a Dask cluster (``address`` as :func:`parse_scheduler` reads).

    ``local:N`` starts a LocalCluster of N single-threaded worker processes (closed by
    :meth:`close`); an address connects to a running scheduler, whose workers must have prtkit
    installed (docs/scale.md).
    """

    def __init__(self, address: str, task_rays: int = TASK_RAYS):
        kind, value = parse_scheduler(address)
        self.address = address
        self.task_rays = task_rays
        self._cluster = None
        from ..errors import require_extra

        require_extra("distributed", "Dask bakes (a scheduler)", "dask")
        try:
            from distributed import Client, LocalCluster

            if kind == "local":
                self._cluster = LocalCluster(
                    n_workers=int(value),  # type: ignore[call-overload]
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",  # a free port: no warning when 8787 is taken
                    silence_logs=logging.ERROR,
                )
                self.client = Client(self._cluster)
            else:
                self.client = Client(str(value), timeout="10s")
        except OSError as exc:
            self.close()
            raise ParameterError(
                "scheduler", f"cannot connect to {address} ({str(exc).splitlines()[0][:120]})"
            ) from None
        except TypeError as exc:  # tls:// without TLS certificates in the Dask configuration (distributed.comm.tls)
            self.close()
            first = (str(exc).splitlines() or [""])[0][:160]
            raise ParameterError(
                "scheduler",
                f"cannot connect to {address} ({first}); tls:// needs the certificates in Dask's configuration "
                "(distributed.comm.tls), see docs/scale.md",
            ) from None
        self._payload = None
        self._shipped = None
        self._token: str | None = None

    def _ship(self, job):
        """Scatter the bake's inputs to every worker once (the scene is built there, once per worker)."""
        if self._shipped is not job:  # a new bake (a runner may serve several, one after the other)
            if self._payload is not None:
                self.client.cancel(self._payload)
            self._shipped = job
            src = job.source_arguments
            self._token = hashlib.sha256(pickle.dumps(src, protocol=5)).hexdigest()[:32]
            self._payload = self.client.scatter(src, broadcast=True, hash=False)
        return self._payload

    def run(self, job, kind: str, todo: Sequence[tuple[int, int, int]], prev=None) -> Iterator[tuple[int, object]]:
        """Yield (block index, rows) for every block of ``todo``, as tasks finish (any order)."""
        from distributed import as_completed

        if not todo:
            return
        payload = self._ship(job)
        prev_f = None
        if kind == "bounce":
            prev_f = self.client.scatter(np.ascontiguousarray(prev), broadcast=True, hash=False)
        per = max(1, self.task_rays // max(1, sum(hi - lo for _, lo, hi in todo[:1]) * job.options.rays))
        groups = [list(todo[s : s + per]) for s in range(0, len(todo), per)]
        futures = [
            self.client.submit(_task, payload, self._token, kind, g, prev_f, pure=False, retries=2) for g in groups
        ]
        try:
            for fut in as_completed(futures):
                yield from fut.result()
        finally:
            self.client.cancel(futures)
            if prev_f is not None:
                self.client.cancel(prev_f)

    def close(self) -> None:
        """Close the client (and the LocalCluster it started)."""
        for thing in (getattr(self, "client", None), self._cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # closing a cluster that failed to start may raise anything
                    pass
        self._cluster = None
