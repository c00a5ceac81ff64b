"""Deterministic .npz files (the same arrays give the same bytes) and a checked reader of chosen members."""

from __future__ import annotations

import io
import math
import os
import stat
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..limits import check_limit


def deterministic_npz(arrays: dict[str, np.ndarray]) -> bytes:
    """The bytes of an .npz (deflated, no pickles) holding ``arrays`` under their names, in order.

    Unlike :func:`numpy.savez` the output depends only on the arrays: numpy.savez stamps the
    current time into the zip; a fixed date keeps output bytes reproducible.

    Examples
    --------
    The same arrays give the same bytes, and numpy reads them back.

    >>> import io
    >>> import numpy as np
    >>> from prtkit.io.npz import deterministic_npz
    >>> data = deterministic_npz({"a": np.arange(3), "b": np.eye(2)})
    >>> data == deterministic_npz({"a": np.arange(3), "b": np.eye(2)})
    True
    >>> with np.load(io.BytesIO(data)) as z:
    ...     sorted(z.files), z["a"].tolist()
    (['a', 'b'], [0, 1, 2])
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asanyarray(arr), allow_pickle=False)
            # Level 1: float data deflates about as well as at the default 6 (a bunny bake: 2.51 vs
            # 2.50 MB) in 60 % of the time, which a small bake notices.
            zf.writestr(info, b.getvalue(), compresslevel=1)
    return buf.getvalue()


_SLICE = 1 << 24
# What zipfile, zlib and numpy's header parser raise on corrupt data (RuntimeError: an encrypted
# entry; NotImplementedError: an unknown compression method).
_READ_ERRORS = (OSError, ValueError, EOFError, RuntimeError, NotImplementedError, zipfile.BadZipFile, zlib.error)


class NpzReader:
    """Reads chosen members of an ``.npz`` file, each checked before it is decompressed.

    Unlike :func:`numpy.load`, nothing is read until asked for, so members a
    caller does not need (a zip bomb's, say) are never inflated.  Before a
    member is read, its ``.npy`` header (shape, dtype) is parsed from the
    first bytes of the zip stream and checked: no object or pickled dtypes,
    the data size the header claims must equal what the zip entry declares
    (deflate cannot beat 1032:1, so the entry's compressed size bounds that
    too), and it must fit the limit ``array_bytes`` (docs/limits.md).  Every
    failure is an :class:`InputError` naming the file (and the member).

    Only a regular file is read: the file is opened without blocking (a FIFO
    in its place is refused, never waited on) and checked with ``fstat``.

    Use as a context manager; :attr:`names` lists the arrays it holds.

    Examples
    --------
    Headers are read without inflating the data; members are read one by one.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.npz import NpzReader, deterministic_npz
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "x.npz")
    ...     with open(path, "wb") as f:
    ...         _ = f.write(deterministic_npz({"t": np.zeros((2, 3), np.float32), "n": np.array(7)}))
    ...     with NpzReader(path) as z:
    ...         print("t" in z, z.header("t"), z.read("t").shape, z.read_scalar("n", "iu", "an integer"))
    True ((2, 3), dtype('float32')) (2, 3) 7
    """

    def __init__(self, path):
        self.path = Path(path)
        try:
            # Non-blocking: opening a FIFO must not wait for a writer; fstat then refuses all but regular files.
            fd = os.open(self.path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        except FileNotFoundError:
            raise InputError(self.path, "no such file") from None
        except IsADirectoryError:
            raise InputError(self.path, "is a directory, not an .npz file") from None
        except OSError as exc:
            raise InputError(self.path, f"cannot read: {exc.strerror or _why(exc)}") from None
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            os.close(fd)
            raise InputError(
                self.path, "is a directory, not an .npz file" if stat.S_ISDIR(mode) else "is not a regular file"
            )
        os.set_blocking(fd, True)
        self._file = os.fdopen(fd, "rb")
        try:
            self._zip = zipfile.ZipFile(self._file)
        except _READ_ERRORS as exc:
            self._file.close()
            raise InputError(self.path, f"cannot read: not an .npz (zip) file ({_why(exc)})") from None
        self._infos = {i.filename[:-4]: i for i in self._zip.infolist() if i.filename.endswith(".npy")}
        self.names = list(self._infos)

    def __enter__(self) -> NpzReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the file (leaving a ``with NpzReader(...)`` block does it).

        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     np.savez(Path(d) / "a.npz", x=np.zeros(2), y=np.ones(3))
        ...     z = NpzReader(Path(d) / "a.npz")
        ...     names = z.names
        ...     z.close()
        >>> sorted(names)
        ['x', 'y']
        """
        self._zip.close()
        self._file.close()

    def __contains__(self, name: str) -> bool:
        return name in self._infos

    def header(self, name: str) -> tuple[tuple[int, ...], np.dtype]:
        """(shape, dtype) of member ``name``, from its .npy header, checked as the class says.

        A member whose header claims more data than its zip entry holds is refused before anything is inflated:

        >>> import io, tempfile, zipfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     np.savez(Path(d) / "ok.npz", t=np.zeros((4, 2), np.float32))
        ...     with NpzReader(Path(d) / "ok.npz") as z:
        ...         print(z.header("t"))
        ...     npy = io.BytesIO()
        ...     np.save(npy, np.zeros(4, np.float32))
        ...     with zipfile.ZipFile(Path(d) / "bad.npz", "w") as zf:
        ...         zf.writestr("t.npy", npy.getvalue().replace(b"(4,)", b"(9,)"))
        ...     with NpzReader(Path(d) / "bad.npz") as z:
        ...         try:
        ...             z.header("t")
        ...         except InputError as exc:
        ...             print(exc.problem)
        ((4, 2), dtype('float32'))
        array 't' claims shape (9,) of float32 (36 bytes) but its zip entry holds 16 (truncated or corrupt file)
        """
        shape, dtype, _, _ = self._header(name)
        return shape, dtype

    def _header(self, name: str):
        info = self._infos.get(name)
        if info is None:
            raise InputError(self.path, f"has no array {name!r}")
        what = f"array {name!r}"
        try:
            with self._zip.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                elif version in ((2, 0), (3, 0)):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"unknown .npy version {version}")
                offset = f.tell()
        except (*_READ_ERRORS, SyntaxError) as exc:
            raise InputError(self.path, f"{what} has a bad .npy header ({_why(exc)})") from None
        if dtype.hasobject:
            raise InputError(self.path, f"{what} holds Python objects (pickles are not loaded)")
        nbytes = math.prod(shape) * dtype.itemsize  # Python ints: no overflow whatever the claim
        if info.file_size - offset != nbytes:
            raise InputError(
                self.path,
                f"{what} claims shape {shape} of {dtype} ({nbytes:,} bytes) but its zip entry holds "
                f"{max(info.file_size - offset, 0):,} (truncated or corrupt file)",
            )
        ratio = {zipfile.ZIP_STORED: 1, zipfile.ZIP_DEFLATED: 1032}.get(info.compress_type)
        if ratio is not None and info.file_size > ratio * info.compress_size + 1024:
            raise InputError(
                self.path,
                f"{what}'s zip entry claims {info.file_size:,} bytes from {info.compress_size:,} compressed, "
                f"more than its compression can give (corrupt file)",
            )
        check_limit("array_bytes", nbytes, what, self.path)
        return shape, dtype, fortran, offset

    def read(self, name: str) -> np.ndarray:
        """Member ``name`` as an array, after the checks of :meth:`header`; never unpickles.

        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     np.savez(Path(d) / "a.npz", t=np.arange(6).reshape(2, 3))
        ...     with NpzReader(Path(d) / "a.npz") as z:
        ...         z.read("t").tolist()
        [[0, 1, 2], [3, 4, 5]]
        """
        shape, dtype, fortran, offset = self._header(name)
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes == 0:
            return np.empty(shape, dtype)
        buf = np.empty(nbytes, np.uint8)
        try:
            with self._zip.open(self._infos[name]) as f:
                f.seek(offset)
                # In slices: ZipExtFile.readinto would inflate the whole member into a second buffer first.
                for start in range(0, nbytes, _SLICE):
                    chunk = f.read(min(_SLICE, nbytes - start))
                    if len(chunk) != min(_SLICE, nbytes - start):
                        raise EOFError(f"data ends after {start + len(chunk):,} of {nbytes:,} bytes")
                    buf[start : start + len(chunk)] = np.frombuffer(chunk, np.uint8)
                f.read(1)  # reaching the entry's end makes zipfile check its CRC
        except _READ_ERRORS as exc:
            raise InputError(self.path, f"array {name!r} cannot be read: truncated or corrupt ({_why(exc)})") from None
        return buf.view(dtype).reshape(shape, order="F" if fortran else "C")

    def read_scalar(self, name: str, kinds: str, what: str):
        """A 0-d member whose dtype kind is one of ``kinds`` ("U" text, "iu" integers) as a Python value.

        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     np.savez(Path(d) / "a.npz", mode=np.array("shadowed"), order=np.array([3]))
        ...     with NpzReader(Path(d) / "a.npz") as z:
        ...         print(z.read_scalar("mode", "U", "a text"))
        ...         try:
        ...             z.read_scalar("order", "iu", "an integer")
        ...         except InputError as exc:
        ...             print(exc.problem)
        shadowed
        'order' must be an integer, got an array of shape (1,) and type int64
        """
        shape, dtype = self.header(name)
        if shape != () or dtype.kind not in kinds:
            raise InputError(self.path, f"{name!r} must be {what}, got an array of shape {shape} and type {dtype}")
        return self.read(name).item()


def _why(exc: BaseException) -> str:
    text = str(exc).splitlines()[0][:120] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
