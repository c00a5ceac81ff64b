"""Baking many meshes in one process: :func:`bake_batch`, one output file per mesh in a folder.

The imports and the blockers are paid for once; each
mesh's bake uses every core, so the meshes go one after the other.  A mesh
that cannot be read or baked is reported (:class:`BatchResult` with
``status == "failed"`` and a one-line ``error``) and the batch goes on; a
Ctrl-C or SIGTERM (``KeyboardInterrupt``) stops it at once, leaving the
outputs already written and no partial or temporary file (atomic writes).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import OutputError, PrtkitError
from ..geometry import load_mesh
from ..geometry.mesh import DEFAULT_CREASE_ANGLE, check_crease_angle
from ..io.atomic import check_outputs
from ..kinds.registry import save_bake
from ..kinds.sh.build import bake_mesh
from ..kinds.sh.model import Bake
from ..kinds.sh.pifu import check_pifu_bake, check_pifu_outputs, pifu_written, save_pifu
from ..kinds.wavelet.build import bake_wavelet_mesh
from ..kinds.wavelet.model import WaveletBake
from ..limits import check_limit
from ..progress import progress
from ..transfer import BakeOptions

#: Output formats of a batch (the suffix of every ``DIR/<stem>.<format>``; pifu: the folder ``DIR/<stem>/bounce/``).
BATCH_FORMATS = ("npz", "glb", "pifu")

#: Exceptions that fail one mesh of a batch and let the others go on (a signal is none of them).
MESH_ERRORS = (PrtkitError, ValueError, OSError, MemoryError)


@dataclass
class BatchResult:
    """What became of one mesh of a batch.

    status : ``"baked"`` (written to ``output``), ``"skipped"`` (``output`` existed and
        ``skip_existing`` was given) or ``"failed"`` (``error`` says why, in one line naming the file).
    vertices, seconds : the mesh's vertex count and the seconds its bake and write took (0 unless baked).
    stats : the baker's statistics (``Bake.stats``), for a baked mesh.

    Examples
    --------
    >>> from pathlib import Path
    >>> from prtkit.scale.batch import BatchResult
    >>> ok = BatchResult(Path("a.obj"), Path("out/a.npz"), "skipped")
    >>> bad = BatchResult(Path("b.obj"), Path("out/b.npz"), "failed", error="b.obj: cannot read")
    >>> ok.ok, bad.ok, ok.vertices
    (True, False, 0)
    """

    source: Path
    output: Path
    status: str
    vertices: int = 0
    seconds: float = 0.0
    error: str | None = None
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True unless the mesh failed (a skipped mesh is fine).

        >>> [BatchResult(Path("a.obj"), Path("a.npz"), s).ok for s in ("baked", "skipped", "failed")]
        [True, True, False]
        """
        return self.status != "failed"


def batch_outputs(paths: Sequence, out_dir, fmt: str = "npz") -> list[Path]:
    """The output of each mesh, ``out_dir/<stem>.<fmt>``; PrtkitError for two meshes of one stem.

    Raised before any work, naming both inputs (``a/x.obj`` and ``b/x.ply`` would both write ``x.npz``).
    ``out_dir`` may be missing (:func:`bake_batch` makes it); one that exists and is not a folder is refused.

    Examples
    --------
    Outputs take the inputs' stems; two inputs of one stem are refused before any work.

    >>> from prtkit.scale.batch import batch_outputs
    >>> [str(p) for p in batch_outputs(["m/a.obj", "m/b.ply"], "out", "glb")]
    ['out/a.glb', 'out/b.glb']
    >>> batch_outputs(["a/x.obj", "b/x.ply"], "out")
    Traceback (most recent call last):
    ...
    prtkit.errors.PrtkitError: a/x.obj and b/x.ply: both would be written to out/x.npz (same name stem; ...)
    """
    fmt = str(fmt).lower().lstrip(".")
    if fmt not in BATCH_FORMATS:
        raise PrtkitError(f"format {fmt!r}: a batch writes {' or '.join(BATCH_FORMATS)}")
    out_dir = Path(out_dir)
    if (out_dir.exists() or out_dir.is_symlink()) and not out_dir.is_dir():
        raise PrtkitError(f"{out_dir}: exists and is not a directory")
    outputs: list[Path] = []
    seen: dict[str, str] = {}
    for p in paths:
        out = out_dir / (Path(p).stem if fmt == "pifu" else f"{Path(p).stem}.{fmt}")
        key = os.path.normcase(out.name)
        if key in seen:
            raise PrtkitError(
                f"{seen[key]} and {p}: both would be written to {out} (same name stem; rename one or bake it apart)"
            )
        seen[key] = str(p)
        outputs.append(out)
    return outputs


def make_out_dir(out_dir) -> None:
    """Make the batch's folder ``out_dir`` (and its parents) when missing; OutputError naming it if that fails.

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.scale.batch import make_out_dir
    >>> with tempfile.TemporaryDirectory() as d:
    ...     make_out_dir(os.path.join(d, "a", "b"))
    ...     make_out_dir(os.path.join(d, "a", "b"))  # already there: nothing to do
    ...     print(os.path.isdir(os.path.join(d, "a", "b")))
    True
    """
    out_dir = Path(out_dir)
    if out_dir.is_dir():
        return
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(out_dir, f"cannot make the output directory: {exc.strerror or exc}", exc.errno) from None


def shown(path) -> str:
    """A file name for a line of a batch's report: as it is when printable, else escaped as Python writes it
    (``'a\\nb.obj'``), so that a newline or a control character in a name cannot forge a second line.

    Examples
    --------
    >>> from prtkit.scale.batch import shown
    >>> shown("a.obj"), shown("a" + chr(10) + "b.obj") == ascii("a" + chr(10) + "b.obj")
    ('a.obj', True)
    """
    name = str(path)
    return name if name.isprintable() else ascii(name)


def escaped(text: str) -> str:
    """``text`` with every non-printable character (newline, carriage return, escape, ...) escaped: one line.

    Examples
    --------
    A newline or an escape character cannot start a second line or a terminal sequence.

    >>> from prtkit.scale.batch import escaped
    >>> out = escaped("bad" + chr(10) + "name" + chr(27) + "[31m")
    >>> out.isprintable(), len(out.splitlines()), out == "bad" + chr(92) + "nname" + chr(92) + "x1b[31m"
    (True, 1, True)
    """
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


def _one_line(exc: BaseException, path: Path) -> str:
    text = str(exc)
    if str(path) in text:  # the name may hold a newline: keep it whole, escaped, not cut at the first line
        text = text.replace(str(path), shown(path))
    msg = text.splitlines()[0] if text else type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in str(exc):
        msg = f"{shown(exc.filename)}: {exc.strerror or msg}"
    if shown(path) not in msg and shown(path.name) not in msg:
        msg = f"{shown(path)}: {msg}"
    return escaped(msg)


def bake_batch(
    paths: Sequence,
    out_dir,
    options: BakeOptions | None = None,
    fmt: str = "npz",
    *,
    skip_existing: bool = False,
    on_result: Callable[[BatchResult], None] | None = None,
    basis: str = "sh",
    blockers: Sequence = (),
    crease_angle: float = DEFAULT_CREASE_ANGLE,
    **bake_args,
) -> list[BatchResult]:
    """Bake every mesh file of ``paths`` into ``out_dir/<stem>.<fmt>``; one :class:`BatchResult` per mesh.

    options : the :class:`~prtkit.transfer.BakeOptions` of every mesh (``quiet=False`` also shows a
        progress bar over the meshes on a terminal).
    fmt : ``"npz"`` or ``"glb"`` (both also for wavelet bakes: docs/format-bake.md), or ``"pifu"``: PIFu's
        ``out_dir/<stem>/bounce/bounce0.txt`` and ``face.npy`` (:mod:`prtkit.kinds.sh.pifu`; SH order 3, shadowed).
    out_dir : the folder of the outputs, made (with its parents) when missing.
    skip_existing : leave a mesh whose output exists alone (``status == "skipped"``).
    on_result : called with each result as soon as its mesh is done (e.g. to print a line).
    basis : ``"sh"`` (:func:`~prtkit.kinds.sh.bake_mesh`) or ``"wavelet"``
        (:func:`~prtkit.kinds.wavelet.bake_wavelet_mesh`).
    blockers : mesh files that shadow every mesh of the batch, read once.
    crease_angle : how every mesh (and blocker) without normals has its normals split at hard edges
        (:func:`~prtkit.geometry.load_mesh`; ParameterError out of 0..180, before any work).
    bake_args : passed to the baker of ``basis`` for every mesh (material, dipole, albedo, cube_size, ...).

    Refused before any work (PrtkitError): an unknown format or basis, two meshes of one stem
    (:func:`batch_outputs`), an output that is an input or not writable
    (:func:`~prtkit.io.atomic.check_outputs`), a blocker that cannot be read.  A mesh that fails
    later is reported in its result and the others are still baked; a ``KeyboardInterrupt``
    (Ctrl-C, the CLI's SIGTERM) ends the batch, the finished outputs staying.

    Examples
    --------
    A mesh that cannot be read fails alone; the other is baked.

    >>> import os, tempfile
    >>> from prtkit.scale.batch import bake_batch
    >>> from prtkit.transfer import BakeOptions
    >>> with tempfile.TemporaryDirectory() as d:
    ...     good, bad = os.path.join(d, "tri.obj"), os.path.join(d, "bad.obj")
    ...     _ = open(good, "w").write("v 0 0 0" + chr(10) + "v 1 0 0" + chr(10) + "v 0 1 0" + chr(10) + "f 1 2 3")
    ...     _ = open(bad, "w").write("not a mesh")
    ...     results = bake_batch([good, bad], os.path.join(d, "out"), BakeOptions(order=2, rays=16))
    ...     print([(r.output.name, r.status, r.vertices) for r in results], sorted(os.listdir(os.path.join(d, "out"))))
    [('tri.npz', 'baked', 3), ('bad.npz', 'failed', 0)] ['tri.npz']
    """
    if basis not in ("sh", "wavelet"):
        raise PrtkitError(f"basis {basis!r}: expected sh or wavelet")
    crease_angle = check_crease_angle(crease_angle)
    paths = [Path(p) for p in paths]
    outputs = batch_outputs(paths, out_dir, fmt)
    blocker_sources = [str(b) for b in blockers]
    pifu = str(fmt).lower().lstrip(".") == "pifu"
    if pifu:
        bake_args = check_pifu_bake(options, bake_args, basis)
    make_out_dir(out_dir)
    (check_pifu_outputs if pifu else check_outputs)(outputs, [*paths, *blocker_sources])
    blocker_meshes = [load_mesh(b, crease_angle) for b in blocker_sources]
    quiet = True if options is None else options.quiet
    results: list[BatchResult] = []
    with progress(len(paths), "meshes", unit="mesh", quiet=quiet, unit_scale=False) as bar:
        for path, out in zip(paths, outputs):
            bar.set_postfix_str(path.name)
            if skip_existing and (pifu_written(out) if pifu else out.exists()):
                result = BatchResult(path, out, "skipped")
            else:
                save = save_pifu if pifu else save_bake
                result = _bake_one(
                    path, out, options, basis, blocker_meshes, blocker_sources, bake_args, crease_angle, save
                )
            results.append(result)
            if on_result is not None:
                with bar.external_write_mode(file=sys.stderr):
                    on_result(result)
            bar.update(1)
    return results


def _bake_one(
    path: Path,
    out: Path,
    options,
    basis,
    blockers,
    blocker_sources,
    bake_args,
    crease_angle=DEFAULT_CREASE_ANGLE,
    save=save_bake,
) -> BatchResult:
    t0 = time.perf_counter()
    try:
        mesh = load_mesh(path, crease_angle)
        common = dict(blockers=blockers, source=str(path), blocker_sources=blocker_sources or None)
        bake: Bake | WaveletBake
        if basis == "wavelet":
            _check_wavelet_memory(mesh, blockers, options, bake_args.get("cube_size", 16))
            bake = bake_wavelet_mesh(mesh, options, **common, **bake_args)
        else:
            bake = bake_mesh(mesh, options, **common, **bake_args)
        save(out, bake)
    except MESH_ERRORS as exc:
        return BatchResult(path, out, "failed", error=_one_line(exc, path))
    return BatchResult(path, out, "baked", mesh.n_vertices, time.perf_counter() - t0, stats=dict(bake.stats))


def _check_wavelet_memory(mesh, blockers, options, n: int) -> None:
    # An interreflected wavelet bake gathers densely: V x C x 6 N^2 float64 per bounce.
    if options is not None and options.mode == "interreflected":
        v = mesh.n_vertices + sum(b.n_vertices for b in blockers)
        check_limit("array_bytes", v * options.channels * 6 * n * n * 8, "interreflected wavelet transfer")
