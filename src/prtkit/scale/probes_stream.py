"""Streamed, resumable and distributed probe bakes: blocks of probes through the surface bakes' machinery.

:func:`bake_probes_streamed` is :func:`prtkit.kinds.probes.bake_probes` followed by
:func:`prtkit.kinds.registry.save_bake`, cut into blocks of probes (about ``block_rays`` rays each) that a
runner traces (:class:`prtkit.scale.stream.LocalRunner`, or :class:`prtkit.scale.distributed.DaskRunner`
on a cluster) and that are written into the checkpoint ``OUT.partial/`` (:mod:`.checkpoint`) as they
finish.  An interreflected bake first keeps the surfaces' transfer there (one block).  A killed bake
resumes from its flagged blocks; the probes found inside geometry are moved and traced again at the end,
in memory (a few).  A probe's rows depend on its own rays only (:mod:`prtkit.transfer.probes`), so the
file's bytes equal the in-memory bake's whatever the interruption, the threads or the executor.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..geometry.mesh import Mesh
from ..geometry.warp_raycast import make_ray_scene
from ..io.atomic import after_outputs
from ..kinds.probes.bake import probe_bake_of, probe_setup
from ..kinds.probes.model import ProbeBake
from ..kinds.registry import save_bake
from ..transfer.probes import TRACE_KEYS, ProbeJob
from ..transfer.probes_bounce import SurfaceLight, surface_light
from ..transfer.tracing import BLOCK_RAYS
from .checkpoint import Checkpoint, hash_arrays
from .stream import LocalRunner
from .stream import _pass as run_pass


@dataclass
class _Options:  # what the runners read of a job
    rays: int
    quiet: bool


def probe_blocks(positions, faces, points, job_args: dict, surface, device: str) -> ProbeBlocks:
    """The :class:`ProbeBlocks` of these arrays: what a Dask worker builds, once per bake, from the payload.

    >>> pos, faces = np.array([[9.0, 0, 0], [9, 0.01, 0], [9, 0, 0.01]]), np.array([[0, 1, 2]])
    >>> b = probe_blocks(pos, faces, np.zeros((2, 3)), {"order": 2, "rays": 16}, None, "cpu")
    >>> b.direct(0, 2)["probe_transfer"].shape, b.source_arguments[0] is probe_blocks
    ((2, 4, 4), True)
    """
    return ProbeBlocks(positions, faces, points, job_args, surface, device)


class ProbeBlocks:
    """A probe bake's blocks for a runner: :meth:`direct` traces probes lo..hi; ``source_arguments`` is what a
    worker needs to build the same job (:func:`probe_blocks`); the ray scene is built here.

    :meth:`unpack` gives back exactly what the job traced:

    >>> pos, faces = np.array([[9.0, 0, 0], [9, 0.01, 0], [9, 0, 0.01]]), np.array([[0, 1, 2]])
    >>> b = ProbeBlocks(pos, faces, np.zeros((3, 3)), {"order": 2, "rays": 16}, None)
    >>> rows = b.direct(0, 3)
    >>> back, traced = b.unpack(rows["probe_transfer"], rows["probe_extra"]), b.job.trace(0, 3)
    >>> all(np.array_equal(back[k], traced[k]) for k in ("transfer", "back", "sum", "depth_sum", "step_dir"))
    True
    """

    def __init__(self, positions, faces, points, job_args: dict, surface, device: str = "cpu"):
        self.source_arguments = (probe_blocks, (positions, faces, points, job_args, surface, device))
        self.scene = make_ray_scene(positions, faces, device)
        light = None if surface is None else SurfaceLight(faces, surface)
        self.job = ProbeJob(self.scene, points, surface=light, **job_args)
        self.options = _Options(self.job.rays, bool(job_args.get("quiet", True)))

    def direct(self, lo: int, hi: int) -> dict:
        """Rows lo..hi: ``probe_transfer`` (n, n^2, n^2) float32 and ``probe_extra`` (n, K, 2): the float64 bits of the
        other results (:data:`prtkit.transfer.probes.TRACE_KEYS`) seen as float32 pairs, kept exactly.

        >>> pos, faces = np.array([[9.0, 0, 0], [9, 0.01, 0], [9, 0, 0.01]]), np.array([[0, 1, 2]])
        >>> rows = ProbeBlocks(pos, faces, np.zeros((4, 3)), {"order": 2, "rays": 16}, None).direct(1, 3)
        >>> rows["probe_transfer"].shape, rows["probe_transfer"].dtype, rows["probe_extra"].shape[::2]
        ((2, 4, 4), dtype('float32'), (2, 2))
        """
        res = self.job.trace(lo, hi)
        cols = [np.asarray(res[k], np.float64).reshape(hi - lo, -1) for k in TRACE_KEYS]
        extra = np.ascontiguousarray(np.concatenate(cols, axis=1))
        return {"probe_transfer": res["transfer"], "probe_extra": extra.view(np.float32).reshape(hi - lo, -1, 2)}

    def unpack(self, transfer, extra) -> dict:
        """The trace results of every probe from the checkpoint's arrays (the inverse of :meth:`direct`).

        >>> pos, faces = np.array([[9.0, 0, 0], [9, 0.01, 0], [9, 0, 0.01]]), np.array([[0, 1, 2]])
        >>> b = ProbeBlocks(pos, faces, np.zeros((2, 3)), {"order": 2, "rays": 16}, None)
        >>> rows = b.direct(0, 2)
        >>> back = b.unpack(rows["probe_transfer"], rows["probe_extra"])
        >>> sorted(back), back["step_dir"].shape
        (['back', 'depth_sum', 'depth_sum2', 'step_dir', 'step_t', 'sum', 'transfer'], (2, 3))
        """
        e = np.ascontiguousarray(extra, dtype=np.float32).reshape(len(extra), -1).view(np.float64)
        size = self.job.tracer.footprint.shape[1]
        widths = {"back": 1, "sum": 1, "depth_sum": size, "depth_sum2": size, "step_dir": 3, "step_t": 1}
        out: dict[str, np.ndarray] = {"transfer": np.array(transfer, dtype=np.float32)}
        at = 0
        for k in TRACE_KEYS:
            col = e[:, at : at + widths[k]]
            out[k] = col if widths[k] > 1 else col[:, 0].copy()
            at += widths[k]
        return out


def probe_fingerprint(setup, block_rays: int, suffix: str, device: str = "cpu") -> dict:
    """What a probe bake's checkpoint must match to be resumed: the scene's arrays, the grid, the options.

    >>> from prtkit.kinds.probes.bake import probe_setup
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> kw = dict(bounds=((0, 0.1, -1), (1, 1, 0)), order=2)
    >>> a, b = (probe_fingerprint(probe_setup(tri, (2, 2, 2), rays=r, **kw), 40, ".NPZ") for r in (16, 32))
    >>> a["counts"], a["format"], a["mesh_sha256"] == b["mesh_sha256"], a["options"] == b["options"]
    ([2, 2, 2], '.npz', True, False)
    """
    arrays = [a for m in setup.meshes for a in (m.positions, m.faces, m.normals, m.albedo)]
    args = {k: v for k, v in setup.job_args.items() if k not in ("threads", "quiet", "block_rays")}
    surface = None
    if setup.surface_args is not None:
        surface = {k: v for k, v in setup.surface_args.items() if k not in ("threads", "quiet", "device")}
        surface["albedo"] = None if surface["albedo"] is None else np.asarray(surface["albedo"], float).ravel().tolist()
    return {
        "kind": "probes",
        "mesh_sha256": hash_arrays(*arrays, setup.points),
        "counts": list(setup.counts),
        "options": {k: (float(v) if isinstance(v, float) else v) for k, v in args.items()},
        "surface": surface,
        "block_rays": int(block_rays),
        # Embree and Warp differ at float32 edge cases: a resume never mixes blocks of both tracers.
        "device": str(device),
        "format": suffix.lower(),
        "prtkit": __version__,
    }


def bake_probes_streamed(
    mesh: Mesh,
    out,
    counts="auto",
    *,
    resume: bool = False,
    runner=None,
    block_rays: int = BLOCK_RAYS,
    scene: Mesh | None = None,
    **kwargs,
) -> ProbeBake:
    """Bake a probe grid into file ``out`` in blocks of probes, with a checkpoint in ``OUT.partial/``.

    ``counts`` and ``kwargs``: :func:`prtkit.kinds.probes.bake_probes`'s (``device`` picks the tracer of the
    client and of every worker).  resume : continue the checkpoint of an interrupted bake of the same inputs.
    runner : :class:`~prtkit.scale.stream.LocalRunner` (default, ``threads``) or a
    :class:`~prtkit.scale.distributed.DaskRunner`.  scene : the mesh a ``.glb`` output carries for the viewer
    (as ``save_bake(out, bake, scene=...)``; a ``.npz`` ignores it).  A Ctrl-C leaves the checkpoint and no output.
    Returns the bake written; its ``stats`` count the ``blocks``, the ``passes`` and the ``resumed_blocks``.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.probes import bake_probes
    >>> from prtkit.kinds.registry import save_bake
    >>> from prtkit.scale.probes_stream import bake_probes_streamed
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> kw = dict(bounds=((0, 0.1, -1), (1, 1, 0)), order=2, rays=16)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     s = bake_probes_streamed(tri, os.path.join(d, "s.npz"), (2, 2, 2), block_rays=40, **kw)
    ...     save_bake(os.path.join(d, "m.npz"), bake_probes(tri, (2, 2, 2), **kw))
    ...     same = open(os.path.join(d, "s.npz"), "rb").read() == open(os.path.join(d, "m.npz"), "rb").read()
    ...     print(s.stats["blocks"], same, sorted(os.listdir(d)))
    4 True ['m.npz', 's.npz']
    """
    out = Path(out)
    device = kwargs.get("device", "cpu")
    setup = probe_setup(mesh, counts, **kwargs)
    job_args = {**setup.job_args, "block_rays": int(block_rays)}
    ck = Checkpoint.open(out, probe_fingerprint(setup, block_rays, out.suffix, device), resume)
    runner = runner or LocalRunner(kwargs.get("threads"))
    resumed, passes = 0, 1
    try:
        surface = None
        if setup.surface_args is not None:
            n2 = int(setup.surface_args["order"]) ** 2
            sp = ck.add_pass("probe_surface", 1, {"probe_surface": (len(setup.positions), 1, n2)})
            if sp.done()[0]:
                resumed += 1
            else:
                light = surface_light(setup.meshes, **setup.surface_args)
                sp.write(0, 0, {"probe_surface": light.transfer[:, None, :].astype(np.float32)})
            surface = np.array(sp.array("probe_surface")[:, 0, :], dtype=np.float64)
            passes += 1
        job = ProbeBlocks(setup.positions, setup.faces, setup.points, job_args, surface, device)
        n2 = job.job.order**2
        blocks = [(i, lo, hi) for i, (lo, hi) in enumerate(job.job.blocks())]
        width = 2 * job.job.tracer.footprint.shape[1] + 6  # back, sum, two depth maps, step_dir, step_t
        p = ck.add_pass("probes", len(blocks), {"probe_transfer": (len(setup.points), n2, n2),
                                                "probe_extra": (len(setup.points), width, 2)})  # fmt: skip
        # _pass reads a job's options.rays and options.quiet and calls its direct(lo, hi), as ProbeBlocks has.
        resumed += run_pass(runner, job, p, blocks, "direct", None, "probe rays")  # type: ignore[arg-type]
        res = job.job.finish(job.unpack(p.array("probe_transfer"), p.array("probe_extra")))
        bake = probe_bake_of(setup, res)
        del job
        save_bake(out, bake, scene=scene)
    except BaseException:
        ck.close()  # the checkpoint stays, to resume
        raise
    after_outputs(ck.remove)
    bake.stats = {"probes": len(setup.points), "blocks": len(blocks), "passes": passes, "resumed_blocks": resumed,
                  "moved": int(res.moved.sum()), "invalid": int((~res.valid).sum())}  # fmt: skip
    return bake
