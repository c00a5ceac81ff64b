"""Streamed bakes: bounded memory, a checkpoint to resume, any executor (threads here, Dask in distributed.py).

:func:`bake_streamed` bakes a diffuse SH transfer in fixed vertex blocks
(:func:`prtkit.transfer.tracing.vertex_blocks`) with the block kernels of
:class:`prtkit.transfer.blockwise.DiffuseBlocks`, writing every finished
block into the checkpoint folder ``OUT.partial/`` (:mod:`.checkpoint`), pass
after pass: the direct transfer, each interreflection bounce (which reads the
previous bounce of every vertex from its memory-mapped pass), their sum.  The
output file is then written from the memory maps, atomically, and the
checkpoint deleted.  A bake that was killed resumes from its flagged blocks
(``resume=True``); the result does not depend on the interruption, on the
number of threads or on the executor: its bytes equal an uninterrupted bake's,
and :func:`prtkit.kinds.sh.bake_mesh`'s with :func:`save_bake` for the same options.

Memory (docs/scale.md): the mesh, the Embree scene, a window of blocks in
flight, and the pages of the memory-mapped passes that were touched
(a bounce reads the previous one at random); the ``.npz`` is written member by
member in 16 MiB slices (:func:`write_npz`) instead of being built in memory.
:func:`should_stream` says when :func:`prtkit.kinds.sh.bake_mesh`'s in-memory path
is replaced: transfer sets of :data:`STREAM_BYTES` or more.
"""

from __future__ import annotations

import gc
import io
import zipfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .. import __version__
from ..errors import ParameterError
from ..geometry.mesh import Mesh
from ..geometry.raycast import default_threads
from ..io.atomic import after_outputs, atomic_path
from ..kinds.registry import save_bake
from ..kinds.sh.build import finish_meta
from ..kinds.sh.model import Bake, validate
from ..kinds.sh.npz import Cast, npz_members
from ..progress import progress
from ..transfer import BakeOptions, result_fields
from ..transfer.blockwise import BLOCK_MODES, DiffuseBlocks
from ..transfer.tracing import BLOCK_RAYS, map_window, vertex_blocks
from .checkpoint import Checkpoint, hash_arrays

#: Transfer bytes (all stored sets, float32) from which an SH diffuse bake streams by itself:
#: 64 MiB is a million vertices at order 4, grey (the in-memory path peaks near 20x its output).
STREAM_BYTES = 64 << 20

#: The deflate level of :func:`prtkit.io.npz.deterministic_npz` (tests check the bytes are equal).
NPZ_LEVEL = 1

Block = tuple[int, int, int]  # (index, lo, hi)


def transfer_bytes(n_vertices: int, options: BakeOptions, store_all: bool = False) -> int:
    """Bytes of the transfer sets a diffuse bake of ``n_vertices`` stores (float32).

    Examples
    --------
    Float32: V x C x order^2 x 4 bytes per stored set.

    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import transfer_bytes
    >>> opt = BakeOptions(order=4, channels=1, mode="interreflected")
    >>> transfer_bytes(1000, opt), transfer_bytes(1000, opt, store_all=True)
    (64000, 192000)
    """
    sets = 1 if not store_all else {"unshadowed": 1, "shadowed": 2}.get(options.mode, 3)
    return sets * n_vertices * options.channels * options.order**2 * 4


def can_stream(options: BakeOptions, material=None) -> str | None:
    """None when a bake with these options can stream, else why not (one phrase).

    Examples
    --------
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import can_stream
    >>> can_stream(BakeOptions(mode="shadowed")) is None
    True
    >>> can_stream(BakeOptions(mode="subsurface"))
    'mode subsurface does not stream (only unshadowed, shadowed, interreflected)'
    """
    if material is not None:
        return "a glossy bake does not stream (its transfer matrices are baked in memory)"
    if options.mode not in BLOCK_MODES:
        return f"mode {options.mode} does not stream (only {', '.join(BLOCK_MODES)})"
    return None


def should_stream(mesh: Mesh, options: BakeOptions, *, material=None, store_all: bool = False) -> bool:
    """True when the bake can stream and its transfer sets would reach :data:`STREAM_BYTES`.

    Examples
    --------
    A triangle is far below the streaming threshold.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import should_stream
    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> should_stream(tri, BakeOptions())
    False
    """
    size = transfer_bytes(mesh.n_vertices, options, store_all)
    return can_stream(options, material) is None and size >= STREAM_BYTES


@dataclass
class StreamResult:
    """What :func:`bake_streamed` did.

    blocks : vertex blocks of one pass.  passes : traced passes (the direct one, then one per bounce).
    resumed_blocks : (block, pass) pairs found done in the checkpoint, over every traced pass, so at most
    ``blocks * passes``.

    Examples
    --------
    >>> from pathlib import Path
    >>> from prtkit.scale.stream import StreamResult
    >>> r = StreamResult(Path("b.npz"), vertices=10, blocks=2, resumed_blocks=1)
    >>> r.passes, r.resumed_blocks <= r.blocks * r.passes
    (1, True)
    """

    output: Path
    vertices: int
    blocks: int
    resumed_blocks: int
    stats: dict = field(default_factory=dict)
    passes: int = 1


class LocalRunner:
    """Runs block functions on a thread pool (embreex releases the GIL), a bounded window in flight.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.transfer.blockwise import DiffuseBlocks
    >>> from prtkit.scale.stream import LocalRunner
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> job = DiffuseBlocks(tri, BakeOptions(order=2, rays=16))
    >>> out = list(LocalRunner(2).run(job, "direct", [(0, 0, 2), (1, 2, 3)]))
    >>> [i for i, _ in out], [r["shadowed"].shape for _, r in out]
    ([0, 1], [(2, 1, 4), (1, 1, 4)])
    """

    def __init__(self, threads: int | None = None):
        self.threads = max(1, threads or default_threads())

    def run(self, job: DiffuseBlocks, kind: str, todo: Sequence[Block], prev=None) -> Iterator[tuple[int, object]]:
        """Yield (block index, result) for every block of ``todo``, in order.

        kind : ``"direct"`` (:meth:`DiffuseBlocks.direct`) or ``"bounce"`` (:meth:`DiffuseBlocks.bounce`
        of ``prev``).  Stops promptly on Ctrl-C: blocks in flight finish, none is yielded after.

        >>> list(LocalRunner(1).run(None, "glossy", []))
        Traceback (most recent call last):
        ...
        ValueError: kind: expected direct or bounce, got 'glossy'
        """
        fn = _kernel(job, kind, prev)
        todo = list(todo)
        results = map_window(fn, [(b[1], b[2]) for b in todo], self.threads)
        try:
            for b, r in zip(todo, results):
                yield b[0], r
        finally:
            results.close()  # the pool's shutdown now, not when the generator is collected

    def close(self) -> None:
        pass


def _kernel(job: DiffuseBlocks, kind: str, prev) -> Callable[[int, int], object]:
    if kind == "direct":
        return job.direct
    if kind == "bounce":
        return lambda lo, hi: job.bounce(lo, hi, prev)
    raise ValueError(f"kind: expected direct or bounce, got {kind!r}")


def bake_fingerprint(mesh, options, *, blockers=(), albedo=None, store_all=False, suffix=".npz", block_rays=BLOCK_RAYS):
    """The JSON-able description of a bake that a checkpoint must match to be resumed.

    Examples
    --------
    Moving a vertex changes the fingerprint; the thread count does not.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import bake_fingerprint
    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> moved = Mesh(np.eye(3) * 2, tri.faces, tri.normals)
    >>> fp = bake_fingerprint(tri, BakeOptions())
    >>> fp == bake_fingerprint(tri, BakeOptions(threads=3)), fp == bake_fingerprint(moved, BakeOptions())
    (True, False)
    """
    arrays = [a for m in (mesh, *blockers) for a in (m.positions, m.faces, m.normals, m.albedo)]
    return {
        "mesh_sha256": hash_arrays(*arrays),
        "vertices": int(mesh.n_vertices),
        "blockers": len(blockers),
        **result_fields(options),  # every option that changes the result, as the dynamic scene cache keys on them
        "albedo": None if albedo is None else np.asarray(albedo, float).reshape(-1).tolist(),
        "store_all": bool(store_all),
        "format": suffix.lower(),
        "block_rays": int(block_rays),
        "prtkit": __version__,
    }


def bake_streamed(
    mesh: Mesh,
    out,
    options: BakeOptions | None = None,
    *,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    store_all: bool = False,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
    resume: bool = False,
    runner=None,
    block_rays: int = BLOCK_RAYS,
    glb_bits: int | str = "auto",
) -> StreamResult:
    """Bake ``mesh`` (diffuse SH: unshadowed, shadowed or interreflected) into file ``out`` in blocks.

    The same arguments and result as :func:`prtkit.kinds.sh.bake_mesh` followed by
    :func:`prtkit.kinds.registry.save_bake` (the bytes are equal), with a checkpoint in ``OUT.partial/``
    while it runs.  resume : continue the checkpoint left by an interrupted bake of the same
    inputs (PrtkitError when it is of a different bake; a fresh bake when there is none).
    runner : what runs the blocks (default :class:`LocalRunner` with ``options.threads``;
    :class:`prtkit.scale.distributed.DaskRunner` spreads them over a Dask cluster).
    block_rays : rays per block (the checkpoint's granularity; the result does not depend on it).
    glb_bits : a .glb's transfer precision (:func:`prtkit.kinds.registry.save_bake`).
    A Ctrl-C or SIGTERM (KeyboardInterrupt) leaves the checkpoint and no output.

    Examples
    --------
    The streamed file has the same bytes as the in-memory bake saved, whatever the block size.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.registry import save_bake
    >>> from prtkit.kinds.sh.build import bake_mesh
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import bake_streamed
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> opt = BakeOptions(order=2, rays=16)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     r = bake_streamed(tri, os.path.join(d, "s.npz"), opt, block_rays=32)
    ...     save_bake(os.path.join(d, "m.npz"), bake_mesh(tri, opt))
    ...     same = open(os.path.join(d, "s.npz"), "rb").read() == open(os.path.join(d, "m.npz"), "rb").read()
    ...     print(r.blocks, same, sorted(os.listdir(d)))
    2 True ['m.npz', 's.npz']
    """
    opt = (options or BakeOptions()).check()
    why = can_stream(opt)
    if why is not None:
        raise ParameterError("options", why)
    out = Path(out)
    blockers = list(blockers)
    fp = bake_fingerprint(
        mesh, opt, blockers=blockers, albedo=albedo, store_all=store_all, suffix=out.suffix, block_rays=block_rays
    )
    runner = runner or LocalRunner(opt.threads)
    # The glTF reader leaves reference cycles that hold the file's bytes and temporaries until the cyclic
    # collector runs: 1.6 GB of a 10M-vertex .glb's 2.7 GB resident after loading (docs/scale.md).
    gc.collect()
    with threadpool_limits(1, user_api="blas"):
        job = DiffuseBlocks(mesh, opt, blockers, albedo, unshadowed=store_all or opt.mode == "unshadowed")
        passes = 1 + (opt.bounces if job.bouncing else 0)  # traced passes: the direct one, then each bounce
        ck = Checkpoint.open(out, fp, resume)
        try:
            sets, resumed, n_blocks = _run_passes(job, ck, runner, block_rays)
            meta = finish_meta({"seed": opt.seed}, mesh, opt, True, albedo, source, blockers, blocker_sources)
            transfer = sets[opt.mode]
            kept = dict(sets) if store_all else {opt.mode: transfer}
            bake = Bake(mesh.positions, mesh.normals, mesh.faces, transfer, opt.order, opt.mode, kept, meta)
            del job  # the scene's memory goes before the file is written
            write_bake(out, bake, glb_bits)
        except BaseException:
            ck.close()  # the checkpoint stays, to resume
            raise
        # Once the output exists (the CLI renames it at the command's end), still locked: no second bake can
        # take the folder between the output and the removal, and a signal before the output keeps it.
        after_outputs(ck.remove)
    stats = {
        "vertices": mesh.n_vertices, "faces": mesh.n_faces, "blocks": n_blocks, "passes": passes,
        "resumed_blocks": resumed,
    }  # fmt: skip
    return StreamResult(out, mesh.n_vertices, n_blocks, resumed, stats, passes)


def _run_passes(job: DiffuseBlocks, ck: Checkpoint, runner, block_rays: int):
    """Run every pass not yet done; return the memory-mapped sets, the blocks found done, the block count."""
    opt = job.options
    shape = (job.channels, job.n2)
    blocks = [(i, lo, hi) for i, (lo, hi) in enumerate(vertex_blocks(job.n_trace, opt.rays, block_rays))]
    arrays: dict[str, tuple[int, ...]] = {"unshadowed": (job.n_main, *shape)} if job.keep_unshadowed else {}
    if opt.mode != "unshadowed":
        arrays["shadowed"] = (job.n_trace, *shape)
    direct = ck.add_pass("direct", len(blocks), arrays)
    resumed = _pass(runner, job, direct, blocks, "direct", None, "shadow rays")
    sets: dict[str, np.ndarray] = {"unshadowed": direct.array("unshadowed")} if job.keep_unshadowed else {}
    if opt.mode == "unshadowed":
        return sets, resumed, len(blocks)
    sets["shadowed"] = direct.array("shadowed")[: job.n_main]
    if opt.mode == "interreflected":
        sets["interreflected"] = sets["shadowed"]
    if not job.bouncing:
        return sets, resumed, len(blocks)
    prev, bounces = direct.array("shadowed"), []
    for b in range(1, opt.bounces + 1):
        p = ck.add_pass(f"bounce{b}", len(blocks), {f"bounce{b}": (job.n_trace, *shape)})
        resumed += _pass(runner, job, p, blocks, "bounce", prev, f"bounce {b}")
        prev = p.array(f"bounce{b}")
        bounces.append(prev)
    main = [b for b in blocks if b[1] < job.n_main]
    total = ck.add_pass("sum", len(main), {"interreflected": (job.n_main, *shape)})
    done = total.done()
    for i, lo, hi in main:
        if not done[i]:
            hi = min(hi, job.n_main)
            rows = job.combine(sets["shadowed"][lo:hi], [bb[lo:hi] for bb in bounces])
            total.write(i, lo, {"interreflected": rows})
    sets["interreflected"] = total.array("interreflected")
    return sets, resumed, len(blocks)


def _pass(runner, job: DiffuseBlocks, p, blocks: list[Block], kind: str, prev, desc: str) -> int:
    """Run the blocks of pass ``p`` not flagged done; returns how many were found done."""
    done = p.done()
    todo = [b for b in blocks if not done[b[0]]]
    rays = job.options.rays
    span = {i: (lo, hi) for i, lo, hi in blocks}
    with progress(sum(hi - lo for _, lo, hi in blocks) * rays, desc, unit="ray", quiet=job.options.quiet) as bar:
        bar.update(sum(hi - lo for i, lo, hi in blocks if done[i]) * rays)
        for i, result in runner.run(job, kind, todo, prev):
            rows = result if isinstance(result, dict) else {next(iter(p.shapes)): result}
            lo, hi = span[i]
            p.write(i, lo, {k: v for k, v in rows.items() if k in p.shapes})
            bar.update((hi - lo) * rays)
    return int(done.sum())


def write_bake(out: Path, bake: Bake, glb_bits: int | str = "auto") -> None:
    """Write ``bake`` (whose sets may be memory maps) to ``out``: an .npz streamed member by member
    (:func:`write_npz`), a .glb assembled in memory (one binary chunk) by :func:`save_bake`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.registry import load_bake
    >>> from prtkit.kinds.sh.build import bake_mesh
    >>> from prtkit.transfer import BakeOptions
    >>> from prtkit.scale.stream import write_bake
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> bake = bake_mesh(tri, BakeOptions(order=2, rays=16))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_bake(Path(d) / "b.npz", bake)
    ...     back = load_bake(Path(d) / "b.npz")
    >>> bool(np.array_equal(back.transfer, bake.transfer)), back.order
    (True, 2)
    """
    if out.suffix.lower() != ".npz":
        save_bake(out, bake, glb_bits=glb_bits)
        return
    validate(bake, out)
    with atomic_path(out) as tmp:
        write_npz(tmp, npz_members(bake, lazy=True))


def write_npz(path, arrays: dict[str, np.ndarray], chunk: int = 16 << 20) -> None:
    """Write ``arrays`` as an .npz to ``path``, streamed: the same bytes as
    :func:`prtkit.io.npz.deterministic_npz` (same member order, fixed date, deflate), never more than
    ``chunk`` bytes of an array in memory at once (deflate's output does not depend on how its input
    is cut).

    Examples
    --------
    The same bytes as :func:`prtkit.io.npz.deterministic_npz`, even cut into 8-byte pieces.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.npz import deterministic_npz
    >>> from prtkit.scale.stream import write_npz
    >>> arrays = {"a": np.arange(10.0), "b": np.eye(3, dtype=np.float32)}
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_npz(os.path.join(d, "x.npz"), arrays, chunk=8)
    ...     print(open(os.path.join(d, "x.npz"), "rb").read() == deterministic_npz(arrays))
    True
    """
    with open(path, "wb") as fh, zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            a = arr if isinstance(arr, Cast) else np.asanyarray(arr)
            head = io.BytesIO()
            np.lib.format.write_array_header_1_0(head, _header(a))
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            # deterministic_npz's deflate level: writestr(compresslevel=...) stores it on the ZipInfo,
            # where ZipFile.open(info, "w") reads it (an alias of compress_level from Python 3.13).
            info._compresslevel = NPZ_LEVEL  # type: ignore[attr-defined]
            info.file_size = head.tell() + a.nbytes  # decides zip64 exactly as writestr does
            with zf.open(info, "w") as f:
                if isinstance(a, Cast) or a.flags.c_contiguous:
                    f.write(head.getvalue())
                    for piece in _slices(a, chunk):
                        f.write(piece)
                else:  # Fortran order or strided (small arrays): numpy's own writer, in memory
                    buf = io.BytesIO()
                    np.lib.format.write_array(buf, a, allow_pickle=False)
                    f.write(buf.getvalue())


def _header(a) -> dict:
    """The .npy header of ``a`` (an array, or a :class:`Cast` as its converted array would have)."""
    if isinstance(a, Cast):
        return {"descr": np.lib.format.dtype_to_descr(a.dtype), "fortran_order": False, "shape": a.shape}
    return np.lib.format.header_data_from_array_1_0(a)


def _slices(a, chunk: int) -> Iterable[bytes]:
    if a.ndim == 0 or a.nbytes <= chunk:
        yield np.ascontiguousarray(a[...] if isinstance(a, Cast) else a).tobytes("C")
        return
    row_bytes = a.nbytes // max(1, a.shape[0])
    rows = max(1, chunk // max(1, row_bytes))
    for s in range(0, a.shape[0], rows):
        yield np.ascontiguousarray(a[s : s + rows]).tobytes("C")
