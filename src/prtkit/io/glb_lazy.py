"""A .glb whose BIN chunk stays in the file: the 10M-vertex meshes of issue 19 are read without holding
the chunk (518 MB for 10.8M vertices) beside the arrays made from it (docs/scale.md).

:func:`load_glb_lazy` parses the chunks as ``pygltflib.GLTF2.load_binary`` does (the same fields, the
same exceptions for a malformed file) but records the BIN chunk as a :class:`FileRegion`;
:func:`prtkit.io.gltf.read_accessor` then reads each accessor from the file slice by slice.

The file is untrusted (docs/limits.md): every JSON chunk is checked against the ``json_bytes`` limit and
read only as far as the file goes, and every later read checks that the path still names the file that
was parsed (same device, inode, size and modification time), so a file truncated, rewritten or swapped
(a symlink pointed elsewhere) while a mesh is loaded is refused instead of read.
"""

from __future__ import annotations

import os
import stat
import struct
from pathlib import Path

from ..errors import InputError
from ..limits import check_limit

# O_NONBLOCK: a FIFO swapped in for the file cannot make the open hang (it is then refused by fstat).
_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)


def _open(path: Path):
    """``path`` opened for reading (a buffered binary file) and its ``os.stat_result``; InputError naming
    ``path`` when it cannot be opened or is not a regular file.  The caller closes the file."""
    try:
        fd = os.open(path, _FLAGS)
    except OSError as exc:
        raise InputError(path, f"cannot read glTF ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(path, "is not a regular file")
        return os.fdopen(fd, "rb"), st
    except BaseException:
        os.close(fd)
        raise


def file_identity(st: os.stat_result) -> tuple[int, int, int, int]:
    """(device, inode, size, mtime_ns): what a later read checks is still the file that was parsed.

    Examples
    --------
    A rewrite of another size is a different identity.

    >>> import os, tempfile
    >>> from prtkit.io.glb_lazy import file_identity
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "f")
    ...     _ = open(p, "wb").write(b"12")
    ...     a = file_identity(os.stat(p))
    ...     b = file_identity(os.stat(p))
    ...     _ = open(p, "wb").write(b"123")
    ...     print(a == b, a == file_identity(os.stat(p)), a[2])
    True False 2
    """
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


class FileRegion:
    """``length`` bytes of file ``path`` from byte ``offset``, read when asked (a lazily loaded GLB BIN chunk).

    ``len()``, ``region[a:b]`` (bytes) and :meth:`read`.  ``identity`` (device, inode, size, mtime_ns) is
    the file's when it was parsed: a read of a path that now names another file or a changed one (or
    none) raises InputError naming the file.  Each read opens and closes the file.

    Examples
    --------
    Slices are read from the file when asked; a file changed since is refused.

    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.glb_lazy import FileRegion, file_identity
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "f.bin"
    ...     _ = p.write_bytes(b"headerPAYLOAD")
    ...     r = FileRegion(p, 6, 7, file_identity(os.stat(p)))
    ...     print(len(r), r[:3], r.read(3, 100))
    ...     _ = p.write_bytes(b"x")
    ...     try:
    ...         r[:3]
    ...     except InputError as exc:
    ...         print(exc.problem)
    7 b'PAY' b'LOAD'
    the file changed while it was read
    """

    def __init__(self, path: Path, offset: int, length: int, identity: tuple[int, int, int, int] | None = None):
        self.path, self.offset, self.length, self.identity = path, offset, length, identity

    def __len__(self) -> int:
        return self.length

    def read(self, start: int, n: int) -> bytes:
        """Bytes ``start`` to ``start + n`` of the region.

        A read past the region's end is cut at it:

        >>> import os, tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = Path(d) / "f.bin"
        ...     _ = p.write_bytes(b"headerPAYLOADtrailer")
        ...     r = FileRegion(p, 6, 7, file_identity(os.stat(p)))
        ...     print(r.read(0, 3), r.read(4, 10), r.read(9, 1))
        b'PAY' b'OAD' b''
        """
        n = max(0, min(n, self.length - start))
        f, st = _open(self.path)
        with f:
            if self.identity is not None and file_identity(st) != self.identity:
                raise InputError(self.path, "the file changed while it was read")
            try:
                f.seek(self.offset + start)
                data = f.read(n)
            except OSError as exc:
                raise InputError(self.path, f"cannot read glTF ({exc.strerror})") from None
        if len(data) != n:
            raise InputError(self.path, "the file changed while it was read (it is shorter now)")
        return data

    def __getitem__(self, s: slice) -> bytes:
        start, stop, _ = s.indices(self.length)
        return self.read(start, stop - start)


def load_glb_lazy(cls, p: Path):
    """What ``pygltflib.GLTF2.load_binary`` makes of ``p``, chunk by chunk, the BIN chunk left in the file.

    Raises InputError naming ``p`` for a file that cannot be opened or is not a regular file, and for a
    JSON chunk over the ``json_bytes`` limit (checked before it is read); a malformed file raises what
    pygltflib would (struct, JSON and decoding errors, AttributeError for a BIN chunk before the JSON).

    Examples
    --------
    The BIN chunk stays in the file as a :class:`FileRegion` of the buffer's length.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from prtkit.io.glb_builder import GlbBuilder
    >>> from prtkit.io.glb_lazy import FileRegion, load_glb_lazy
    >>> from prtkit.io.gltf_json import FastGLTF2
    >>> b = GlbBuilder()
    >>> data = b.single_mesh({"POSITION": b.add(np.eye(3, dtype=np.float32), "VEC3", 5126, 34962)}, 0, {})
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "t.glb"
    ...     _ = p.write_bytes(data)
    ...     g = load_glb_lazy(FastGLTF2, p)
    ...     print(isinstance(g._prtkit_bin, FileRegion), len(g._prtkit_bin) == g.buffers[0].byteLength == 36)
    True True
    """
    f, st = _open(p)
    with f:
        size = st.st_size
        head = f.read(12)
        if bytes(head[:4]) != b"glTF":
            raise OSError("not a binary glTF")
        length = struct.unpack("<I", head[8:12])[0]
        index, obj = 12, None
        while index < length:
            f.seek(index)
            h = f.read(8)
            chunk_length = struct.unpack("<I", h[:4])[0]
            chunk_type = bytearray(struct.unpack("<BBBB", h[4:8])).decode()
            index += 8
            present = max(0, min(chunk_length, size - index))  # what pygltflib's slice of the file would hold
            if chunk_type == "JSON":
                check_limit("json_bytes", chunk_length, "glTF JSON", p)
                f.seek(index)
                obj = cls.from_json(f.read(present).decode("utf-8"), infer_missing=True)
            elif chunk_type == "BIN\x00":
                obj._prtkit_bin = FileRegion(p, index, present, file_identity(st))  # type: ignore[union-attr]
            index += chunk_length
    obj._path, obj._name = p.parent, p.name  # type: ignore[union-attr]  # None (no JSON chunk): AttributeError
    return obj


__all__ = ["FileRegion", "file_identity", "load_glb_lazy"]
