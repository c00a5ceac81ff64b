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
(nothing is fsync'ed while baking).  ``lock`` holds an exclusive ``flock`` (and
the holder's pid) so two bakes cannot write one checkpoint.

A checkpoint never discloses or destroys a file prtkit did not make (docs/scale.md,
docs/limits.md): the folder is opened once (``O_NOFOLLOW``, never a symbolic link)
and every file in it through that descriptor (``dir_fd``, ``O_NOFOLLOW``); a file
must be a regular file of this user with one link, of the size the manifest
records for it (``"files"``), else it is refused in one line naming it.  The lock
is taken before anything is created or removed in the folder; a folder holding any
name a checkpoint does not use (a subfolder, a user's file) is refused untouched;
and a finished checkpoint deletes only its own files, by name, then the folder if
it is empty.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from ..errors import InputError, ParameterError, PrtkitError
from ..io.nofollow import check_entry, file_id, moved, open_dir, open_in, pwrite_all, show_name, unlink_in
from ..limits import check_limit

#: Identifies the manifest; bumped when the layout of the folder changes.
CHECKPOINT_FORMAT = "prtkit-checkpoint"
CHECKPOINT_VERSION = 1

_PASSES = r"direct|sum|bounce[1-9][0-9]{0,5}|probes|probe_surface"
_ARRAYS = r"unshadowed|shadowed|interreflected|bounce[1-9][0-9]{0,5}|probe_(?:transfer|extra|surface)"
#: Every name a checkpoint folder may hold (the manifest's temporary file included): any other name means
#: the folder is not (only) prtkit's, and it is refused untouched.
CHECKPOINT_NAMES = re.compile(
    rf"manifest\.json|lock|\.manifest\.json\.[A-Za-z0-9_.]+|(?:{_PASSES})\.done|(?:{_ARRAYS})\.f32"
)
_MANIFEST_TMP = ".manifest.json.tmp"
WHAT = "a checkpoint"  # what OUT.partial is, in messages


def checkpoint_dir(out) -> Path:
    """The checkpoint folder of output ``out``: ``OUT.partial`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def hash_arrays(*arrays) -> str:
    """SHA-256 (hex) of the arrays' shapes, dtypes and bytes, in order (None counts as a marker).

    Examples
    --------
    >>> import hashlib, numpy as np
    >>> from prtkit.scale.checkpoint import hash_arrays
    >>> a = np.arange(4, dtype=np.int32)
    >>> hash_arrays(a) == hashlib.sha256(b"<i4(4,);" + a.tobytes()).hexdigest()
    True
    >>> hash_arrays(a) == hash_arrays(a.reshape(2, 2)), hash_arrays(a, None) == hash_arrays(a)  # shapes count
    (False, False)
    """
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
    """One pass of a checkpoint: its blocks' done flags and its arrays, written block by block.

    Its files are opened through the checkpoint's folder descriptor ``dir_fd`` without following links;
    a name not in ``existing`` is created (``O_EXCL``), one in it must be a checkpoint file
    (:func:`prtkit.io.nofollow.check_entry`).

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.scale.checkpoint import Checkpoint
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = os.path.join(d, "b.npz")
    ...     ck = Checkpoint.open(out, {"mesh": 1}, resume=False)
    ...     p = ck.add_pass("direct", 2, {"shadowed": (4, 1, 1)})
    ...     p.write(1, 2, {"shadowed": [[[5.0]], [[6.0]]]})  # block 1: rows 2 and 3
    ...     ck.close()
    ...     ck = Checkpoint.open(out, {"mesh": 1}, resume=True)  # the next run finds block 1 done
    ...     p = ck.add_pass("direct", 2, {"shadowed": (4, 1, 1)})
    ...     print(ck.resumed, p.done().tolist(), p.array("shadowed")[:, 0, 0].tolist())
    ...     ck.remove()
    True [False, True] [0.0, 0.0, 5.0, 6.0]
    """

    def __init__(
        self,
        folder: Path,
        name: str,
        n_blocks: int,
        arrays: dict[str, tuple[int, ...]],
        dir_fd: int,
        existing: set[str] | frozenset[str] = frozenset(),
    ):
        self.name = name
        self.n_blocks = n_blocks
        self.shapes = dict(arrays)
        self._fds: dict[str, int] = {}
        self.ids: dict[str, tuple[int, int]] = {}  # file name -> (device, inode): what remove() may delete
        self.paths = {a: folder / f"{a}.f32" for a in arrays}
        try:
            for fname, size in pass_files(name, n_blocks, arrays).items():
                fd = open_in(folder, dir_fd, fname, os.O_RDWR, create=fname not in existing, what=WHAT)
                self._fds[fname] = fd
                st = os.fstat(fd)
                self.ids[fname] = file_id(st)
                have = st.st_size
                if have == 0:
                    os.ftruncate(fd, size)  # sparse: only the blocks written take disk space
                elif have != size:
                    raise InputError(
                        folder / fname, f"checkpoint file has {have} bytes, expected {size} (damaged checkpoint)"
                    )
        except BaseException:
            self.close()
            raise
        self._flags = self._fds[f"{name}.done"]

    def done(self) -> np.ndarray:
        """Bool (n_blocks,): the blocks whose rows are all written."""
        raw = os.pread(self._flags, self.n_blocks, 0)
        return np.frombuffer(raw, np.uint8) == 1

    def write(self, i: int, lo: int, rows: dict[str, np.ndarray]) -> None:
        """Write block ``i``'s rows (starting at row ``lo``) of each array, then flag the block done."""
        for a, r in rows.items():
            r = np.ascontiguousarray(r, dtype="<f4")
            row_bytes = 4 * int(np.prod(self.shapes[a][1:]))
            pwrite_all(self._fds[f"{a}.f32"], r.tobytes(), lo * row_bytes)
        pwrite_all(self._flags, b"\x01", i)

    def array(self, a: str) -> np.memmap:
        """Array ``a`` as a read-only memory map of the file already open (rows not yet written read as zeros)."""
        with open(os.dup(self._fds[f"{a}.f32"]), "rb") as fh:  # the map keeps its own descriptor
            return np.memmap(fh, dtype="<f4", mode="r", shape=self.shapes[a])

    def close(self) -> None:
        for fd in self._fds.values():
            with contextlib.suppress(OSError):
                os.close(fd)
        self._fds.clear()


def pass_files(name: str, n_blocks: int, arrays: dict[str, tuple[int, ...]]) -> dict[str, int]:
    """The files of pass ``name`` and their sizes in bytes: its flags (one byte a block), then its arrays.

    Examples
    --------
    >>> from prtkit.scale.checkpoint import pass_files
    >>> pass_files("direct", 3, {"shadowed": (10, 1, 4)})  # a flag byte a block, 4 bytes a float32
    {'direct.done': 3, 'shadowed.f32': 160}
    """
    return {f"{name}.done": int(n_blocks), **{f"{a}.f32": 4 * int(np.prod(s)) for a, s in arrays.items()}}


class Checkpoint:
    """An open checkpoint folder (use :meth:`open`); :meth:`add_pass` opens its passes.

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.scale.checkpoint import Checkpoint
    >>> with tempfile.TemporaryDirectory() as d:
    ...     Checkpoint.open(os.path.join(d, "b.npz"), {"order": 3}, resume=False).close()
    ...     Checkpoint.open(os.path.join(d, "b.npz"), {"order": 4}, resume=True)  # another bake: refused
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: resume: ...order...
    """

    def __init__(self, folder: Path, manifest: dict, resumed: bool, lock_fd: int, dir_fd: int = -1, own=None):
        self.folder = folder
        self.manifest = manifest
        self.resumed = resumed
        self._lock = lock_fd
        self._dir = dir_fd
        self._dir_id = file_id(os.fstat(dir_fd)) if dir_fd >= 0 else None
        # name -> (device, inode) of the files this checkpoint made or checked: remove() deletes these only
        self._own: dict[str, tuple[int, int]] = dict(own or {})
        if lock_fd >= 0:
            self._own["lock"] = file_id(os.fstat(lock_fd))
        self._passes: list[Pass] = []

    @classmethod
    def open(cls, out, fingerprint: dict, resume: bool) -> Checkpoint:
        """Open (``resume`` and one exists) or create the checkpoint of output ``out``.

        fingerprint : JSON-able description of the bake (mesh hash, options, block layout).
        With ``resume``, an existing checkpoint must have the same fingerprint (ParameterError on
        ``resume`` naming the first field that differs); without it, or when none exists, a fresh one replaces any
        old one.  ``.resumed`` says which happened.  The lock is taken first (PrtkitError "... is in use by
        another prtkit (pid N)" while another bake holds it); a file that is not a checkpoint file prtkit
        made (a link, a folder, another user's, another size than the manifest says) is an InputError naming
        it, and a name a checkpoint does not use refuses the folder; nothing is removed in either case.
        """
        folder = checkpoint_dir(out)
        manifest: dict = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "bake": fingerprint}
        dir_fd, lock = _lock(folder)
        try:
            entries = _scan(folder, dir_fd)  # again, under the lock
            old = _read_manifest(folder, dir_fd) if resume and "manifest.json" in entries else None
            if old is not None:
                _check_same(folder, old, manifest)
                _check_sizes(folder, entries, old)
                manifest["files"] = dict(old.get("files") or {})
                own = {name: file_id(st) for name, st in entries.items() if name != "lock"}
            else:  # a fresh checkpoint: the old one's files go, by name (all checked by _scan)
                for name in sorted(set(entries) - {"lock"}):
                    unlink_in(dir_fd, name)
                manifest["files"] = {}
                own = {"manifest.json": _write_manifest(dir_fd, manifest)}
        except BaseException:
            os.close(lock)
            os.close(dir_fd)
            raise
        return cls(folder, manifest, old is not None, lock, dir_fd, own)

    def add_pass(self, name: str, n_blocks: int, arrays: dict[str, tuple[int, ...]]) -> Pass:
        """Open (creating its files if needed) pass ``name`` of ``n_blocks`` blocks and its arrays' shapes."""
        if self._dir < 0:
            raise PrtkitError(f"{self.folder}: the checkpoint is closed")
        files = pass_files(name, n_blocks, arrays)
        listed = self.manifest.setdefault("files", {})
        if any(listed.get(f) != size for f, size in files.items()):
            listed.update(files)  # listed before they are made: a file in the folder is one the manifest names
            self._own["manifest.json"] = _write_manifest(self._dir, self.manifest)
        p = Pass(self.folder, name, n_blocks, arrays, self._dir, existing=set(self._own))
        self._own.update(p.ids)
        self._passes.append(p)
        return p

    def close(self) -> None:
        """Close the files and release the lock; the folder stays (to resume)."""
        for p in self._passes:
            p.close()
        for attr in ("_lock", "_dir"):
            fd = getattr(self, attr)
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
                setattr(self, attr, -1)

    def remove(self) -> None:
        """Delete the checkpoint's own files, by name, then the folder if nothing else is left in it; close.

        Called while the lock is held (after the output was written), so no other bake can have taken the
        folder in between; after :meth:`close` the lock is taken again first, and a folder another bake
        holds (or that was replaced) is left alone.  Files the checkpoint did not make are never touched.
        """
        for p in self._passes:
            p.close()
        if self._lock < 0:
            try:
                self._dir, self._lock = _lock(self.folder, create=False)
            except (PrtkitError, OSError):
                return
            if file_id(os.fstat(self._dir)) != self._dir_id:
                self.close()
                return
            self._own["lock"] = file_id(os.fstat(self._lock))
        try:
            for name in sorted(set(self._own) - {"lock"}) + ["lock"]:  # the lock last, still held
                with contextlib.suppress(OSError):  # the output is written: a file left behind does no harm
                    unlink_in(self._dir, name, self._own[name])
            with contextlib.suppress(OSError):  # not empty (a file that is not prtkit's), or replaced
                if file_id(os.stat(self.folder, follow_symlinks=False)) == self._dir_id:
                    os.rmdir(self.folder)
        finally:
            self.close()


def _scan(folder: Path, dir_fd: int) -> dict[str, os.stat_result]:
    """The entries of the checkpoint folder, each checked (never followed); refuses a folder that is not
    only a checkpoint, before anything in it is touched."""
    names = sorted(os.listdir(dir_fd))
    for name in names:
        if not CHECKPOINT_NAMES.fullmatch(name):
            raise InputError(folder, f"exists and is not a prtkit checkpoint (holds {show_name(name)}); move it away")
    entries = {}
    for name in names:
        try:
            st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
        except FileNotFoundError:  # removed meanwhile by the bake that holds it
            continue
        check_entry(folder / name, st, WHAT)
        entries[name] = st
    return entries


def _lock(folder: Path, create: bool = True) -> tuple[int, int]:
    """Open the folder and take its lock before anything in it is created or removed: (folder fd, lock fd).

    A foreign folder is refused untouched (:func:`_scan` before the lock file is made); a lock another
    prtkit holds is a one-line refusal naming its pid.  The lock file is unlinked (locked) by the bake
    that finishes, so a lock taken on a file no longer in the folder, or a folder no longer at its path,
    is tried again.
    """
    for _ in range(5):
        dir_fd = open_dir(folder, create=create, what=WHAT)
        try:
            _scan(folder, dir_fd)
            try:
                fd = open_in(folder, dir_fd, "lock", os.O_RDWR | os.O_CREAT, what=WHAT)
            except InputError:
                if moved(folder, dir_fd):  # the folder went (a bake finished): again
                    os.close(dir_fd)
                    continue
                raise
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                pid = _holder(fd)
                os.close(fd)
                raise PrtkitError(
                    f"{folder} is in use by another prtkit (pid {pid}): another bake is writing this checkpoint"
                ) from None
            if _same_lock(folder, dir_fd, fd):
                os.ftruncate(fd, 0)
                pwrite_all(fd, f"{os.getpid()}\n".encode(), 0)
                return dir_fd, fd
            os.close(fd)
        except BaseException:
            os.close(dir_fd)
            raise
        os.close(dir_fd)
    raise PrtkitError(f"{folder}: the checkpoint kept changing while being opened (another prtkit is using it)")


def _same_lock(folder: Path, dir_fd: int, fd: int) -> bool:
    """Whether the locked file is still ``lock`` in the folder, and the folder still at its path."""
    try:
        named = os.stat("lock", dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return False
    return file_id(named) == file_id(os.fstat(fd)) and not moved(folder, dir_fd)


def _holder(fd: int) -> str:
    """The pid the holder of lock ``fd`` wrote into it ("unknown" before it did)."""
    with contextlib.suppress(OSError, ValueError):
        text = os.pread(fd, 32, 0).decode("ascii").strip()
        if text.isdigit():
            return text
    return "unknown"


def _read_manifest(folder: Path, dir_fd: int) -> dict:
    path = folder / "manifest.json"
    fd = open_in(folder, dir_fd, "manifest.json", os.O_RDONLY, what=WHAT)
    try:
        size = check_limit("json_bytes", os.fstat(fd).st_size, "the checkpoint manifest", path)
        with open(fd, "rb", closefd=False) as fh:
            raw = fh.read(size + 1)
        m = json.loads(raw)
    except PrtkitError:
        raise
    except (OSError, ValueError, RecursionError):
        raise InputError(path, "checkpoint manifest is unreadable (damaged checkpoint; delete it)") from None
    finally:
        os.close(fd)
    if not isinstance(m, dict) or m.get("format") != CHECKPOINT_FORMAT:
        raise InputError(path, "not a prtkit checkpoint manifest")
    return m


def _check_sizes(folder: Path, entries: dict[str, os.stat_result], manifest: dict) -> None:
    """On resume: every array and flag file is one the manifest lists, of the size it records (or still empty)."""
    files = manifest.get("files")
    if files is None:  # a manifest of before the list: the passes check the sizes against the shapes
        return
    if not isinstance(files, dict):
        raise InputError(folder / "manifest.json", "not a prtkit checkpoint manifest (files is not a table)")
    for name, st in entries.items():
        if name in ("lock", "manifest.json") or name.startswith(".manifest.json."):
            continue
        if name not in files:
            raise InputError(folder / name, "was not made by this checkpoint (its manifest does not list it)")
        if st.st_size not in (0, files[name]):
            raise InputError(
                folder / name, f"has {st.st_size} bytes, the manifest says {files[name]} (damaged checkpoint)"
            )


def _write_manifest(dir_fd: int, manifest: dict) -> tuple[int, int]:
    """Write ``manifest.json`` atomically in the folder of ``dir_fd`` (a temporary file made there, renamed);
    returns its (device, inode)."""
    data = json.dumps(manifest, sort_keys=True, indent=1).encode()
    unlink_in(dir_fd, _MANIFEST_TMP)
    fd = os.open(
        _MANIFEST_TMP, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644, dir_fd=dir_fd
    )
    try:
        pwrite_all(fd, data, 0)
        made = file_id(os.fstat(fd))
    finally:
        os.close(fd)
    os.replace(_MANIFEST_TMP, "manifest.json", src_dir_fd=dir_fd, dst_dir_fd=dir_fd)
    return made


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
