"""The checkpoint of a streamed bake: ``OUT.partial/`` beside the output (docs/scale.md).

A streamed bake (:mod:`prtkit.scale.stream`) runs in passes (the direct
transfer, then each interreflection bounce, then their sum) over fixed vertex
blocks.  Every pass keeps, in the checkpoint folder:

* one raw little-endian array file per output array of the pass (``<array>.f32``,
  rows x channels x order**2 float32, preallocated), written block by block at
  the block's offset;
* one flag file (``<pass>.done``, one byte per block), a block's byte set to 1
  only after its rows were written.

``manifest.json`` records what is being baked (a hash of the mesh arrays, the
options, the block layout, the output format): :meth:`Checkpoint.open`
refuses to resume a different bake, in one line.  Because the rows are in
the page cache before the flag, a killed process (SIGKILL included) leaves a
checkpoint whose flagged blocks are complete; a power loss is not covered
(nothing is fsync'ed while baking).  ``lock`` holds an exclusive ``flock`` so
two bakes cannot write one checkpoint.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import ParameterError, PrtkitError
from ..io.atomic import atomic_write_bytes

#: Identifies the manifest; bumped when the layout of the folder changes.
CHECKPOINT_FORMAT = "prtkit-checkpoint"
CHECKPOINT_VERSION = 1


def checkpoint_dir(out) -> Path:
    """The checkpoint folder of output ``out``: ``OUT.partial`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def hash_arrays(*arrays) -> str:
    """SHA-256 (hex) of the arrays' shapes, dtypes and bytes, in order (None counts as a marker)."""
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none;")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape};".encode())
        flat = a.reshape(-1).view(np.uint8)
        for s in range(0, flat.size, 1 << 26):  # in slices: no copy of a large array
            h.update(flat[s : s + (1 << 26)].tobytes())  # 64 MiB at a time
    return h.hexdigest()


class Pass:
    """One pass of a checkpoint: its blocks' done flags and its arrays, written block by block."""

    def __init__(self, folder: Path, name: str, n_blocks: int, arrays: dict[str, tuple[int, ...]]):
        self.name = name
        self.n_blocks = n_blocks
        self.shapes = dict(arrays)
        self._fds: dict[str, int] = {}
        self.paths = {a: folder / f"{a}.f32" for a in arrays}
        flags = folder / f"{name}.done"
        for path, size in [(flags, n_blocks)] + [(self.paths[a], 4 * int(np.prod(s))) for a, s in arrays.items()]:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            have = os.fstat(fd).st_size
            if have == 0:
                os.ftruncate(fd, size)  # sparse: only the blocks written take disk space
            elif have != size:
                os.close(fd)
                raise PrtkitError(f"{path}: checkpoint file has {have} bytes, expected {size} (damaged checkpoint)")
            self._fds[str(path)] = fd
        self._flags = self._fds[str(flags)]

    def done(self) -> np.ndarray:
        """Bool (n_blocks,): the blocks whose rows are all written."""
        raw = os.pread(self._flags, self.n_blocks, 0)
        return np.frombuffer(raw, np.uint8) == 1

    def write(self, i: int, lo: int, rows: dict[str, np.ndarray]) -> None:
        """Write block ``i``'s rows (starting at row ``lo``) of each array, then flag the block done."""
        for a, r in rows.items():
            r = np.ascontiguousarray(r, dtype="<f4")
            row_bytes = 4 * int(np.prod(self.shapes[a][1:]))
            _pwrite_all(self._fds[str(self.paths[a])], r.tobytes(), lo * row_bytes)
        _pwrite_all(self._flags, b"\x01", i)

    def array(self, a: str) -> np.memmap:
        """Array ``a`` as a read-only memory map (rows not yet written read as zeros)."""
        return np.memmap(self.paths[a], dtype="<f4", mode="r", shape=self.shapes[a])

    def close(self) -> None:
        for fd in self._fds.values():
            with contextlib.suppress(OSError):
                os.close(fd)
        self._fds.clear()


def _pwrite_all(fd: int, data: bytes, offset: int) -> None:
    view = memoryview(data)
    while view:
        n = os.pwrite(fd, view, offset)
        view, offset = view[n:], offset + n


class Checkpoint:
    """An open checkpoint folder (use :meth:`open`); :meth:`add_pass` opens its passes."""

    def __init__(self, folder: Path, manifest: dict, resumed: bool, lock_fd: int):
        self.folder = folder
        self.manifest = manifest
        self.resumed = resumed
        self._lock = lock_fd
        self._passes: list[Pass] = []

    @classmethod
    def open(cls, out, fingerprint: dict, resume: bool) -> Checkpoint:
        """Open (``resume`` and one exists) or create the checkpoint of output ``out``.

        fingerprint : JSON-able description of the bake (mesh hash, options, block layout).
        With ``resume``, an existing checkpoint must have the same fingerprint (ParameterError on
        ``resume`` naming the first field that differs); without it, or when none exists, a fresh one replaces any
        old one.  ``.resumed`` says which happened.
        """
        folder = checkpoint_dir(out)
        manifest = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "bake": fingerprint}
        old = _read_manifest(folder) if resume else None
        if old is not None:
            _check_same(folder, old, manifest)
        lock = cls._lock_or_fail(folder, fresh=old is None)
        if old is None:
            atomic_write_bytes(folder / "manifest.json", json.dumps(manifest, sort_keys=True, indent=1).encode())
        return cls(folder, manifest, old is not None, lock)

    @staticmethod
    def _lock_or_fail(folder: Path, fresh: bool) -> int:
        if fresh and folder.exists():
            _guard_removal(folder)
            shutil.rmtree(folder)
        folder.mkdir(exist_ok=True)
        fd = os.open(folder / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise PrtkitError(f"{folder}: another bake is writing this checkpoint") from None
        return fd

    def add_pass(self, name: str, n_blocks: int, arrays: dict[str, tuple[int, ...]]) -> Pass:
        """Open (creating its files if needed) pass ``name`` of ``n_blocks`` blocks and its arrays' shapes."""
        p = Pass(self.folder, name, n_blocks, arrays)
        self._passes.append(p)
        return p

    def close(self) -> None:
        """Close the files and release the lock; the folder stays (to resume)."""
        for p in self._passes:
            p.close()
        if self._lock >= 0:
            os.close(self._lock)
            self._lock = -1

    def remove(self) -> None:
        """Close and delete the folder (after the output was written)."""
        self.close()
        _guard_removal(self.folder)
        shutil.rmtree(self.folder, ignore_errors=True)


def _guard_removal(folder: Path) -> None:
    # Only a folder that looks like a checkpoint is deleted: a user's folder of that name is left alone.
    allowed = {"manifest.json", "lock"}
    for p in folder.iterdir():
        if p.name not in allowed and p.suffix not in (".f32", ".done") and not p.name.startswith(".manifest.json"):
            raise PrtkitError(f"{folder}: exists and is not a prtkit checkpoint (holds {p.name}); move it away")


def _read_manifest(folder: Path) -> dict | None:
    path = folder / "manifest.json"
    if not path.is_file():
        return None
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        raise PrtkitError(f"{path}: checkpoint manifest is unreadable (damaged checkpoint; delete it)") from None
    if not isinstance(m, dict) or m.get("format") != CHECKPOINT_FORMAT:
        raise PrtkitError(f"{path}: not a prtkit checkpoint manifest")
    return m


def _check_same(folder: Path, old: dict, new: dict) -> None:
    if old.get("version") != new["version"]:
        raise PrtkitError(f"{folder}: checkpoint version {old.get('version')} cannot be resumed by this prtkit")
    a, b = old.get("bake", {}), new["bake"]
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            raise ParameterError(
                "resume",
                f"the checkpoint {folder} is of a different bake ({key}: {_short(a.get(key))} there, "
                f"{_short(b.get(key))} now); bake again without resuming to start over",
            )


def _short(v) -> str:
    text = json.dumps(v)
    return text if len(text) <= 40 else text[:37] + "..."
