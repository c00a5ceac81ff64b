"""Files of a folder prtkit manages, opened through the folder's descriptor and never through a link.

A folder prtkit keeps between runs (a streamed bake's checkpoint ``OUT.partial/``,
docs/scale.md) may have been left, or edited, by someone else.  These helpers keep
the rules of docs/limits.md ("Checkpoints"): the folder is opened once with
``O_NOFOLLOW`` (:func:`open_dir`), every file in it relative to that descriptor
with ``O_NOFOLLOW`` (:func:`open_in`), and a file must be a regular file of this
user with one hard link (:func:`check_entry`), else it is refused with an
:class:`~prtkit.errors.InputError` naming ``FOLDER/NAME`` and the problem ("is a
symbolic link", "is not a regular file", ...).  :func:`unlink_in` deletes one entry
by name (never what a link names, never a tree), optionally only while it is still
the file that was made.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path

from ..errors import InputError

FileId = tuple[int, int]


def file_id(st: os.stat_result) -> FileId:
    """(device, inode) of a stat result: which file an entry is.

    Examples
    --------
    A hard link is the same file; another file is not.

    >>> import os, tempfile
    >>> from prtkit.io.nofollow import file_id
    >>> with tempfile.TemporaryDirectory() as d:
    ...     a, b, c = (os.path.join(d, n) for n in "abc")
    ...     _ = open(a, "w").write("x")
    ...     os.link(a, b)
    ...     _ = open(c, "w").write("x")
    ...     print(file_id(os.stat(a)) == file_id(os.stat(b)), file_id(os.stat(a)) == file_id(os.stat(c)))
    True False
    """
    return st.st_dev, st.st_ino


def show_name(name: str) -> str:
    """A file name for a one-line message: as it is when printable, else escaped (no forged lines).

    Examples
    --------
    >>> from prtkit.io.nofollow import show_name
    >>> show_name("pass-1.npy"), show_name("evil" + chr(10) + "line") == repr("evil" + chr(10) + "line")
    ('pass-1.npy', True)
    """
    return name if name.isprintable() else ascii(name)


def _problem(exc: OSError) -> str:
    text = exc.strerror or str(exc)
    return text[:1].lower() + text[1:]


def _link(what: str) -> str:
    return f"is a symbolic link (prtkit never follows links in {what}; remove it to start over)"


def open_dir(folder: Path, *, create: bool, what: str) -> int:
    """A descriptor of ``folder`` (made if absent and ``create``), never through a link; it must be the user's.

    what : what the folder is, for messages (``"a checkpoint"``).

    Examples
    --------
    A symlink to a folder is refused; the folder itself opens.

    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.nofollow import open_dir
    >>> with tempfile.TemporaryDirectory() as d:
    ...     fd = open_dir(Path(d) / "ck", create=True, what="a checkpoint")
    ...     os.close(fd)
    ...     os.symlink(Path(d) / "ck", Path(d) / "ln")
    ...     try:
    ...         open_dir(Path(d) / "ln", create=False, what="a checkpoint")
    ...     except InputError as exc:
    ...         print(exc.problem)
    is a symbolic link (prtkit never follows links in a checkpoint; remove it to start over)
    """
    if create:
        with contextlib.suppress(FileExistsError):
            os.mkdir(folder)
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError as exc:
        if os.path.islink(folder):
            raise InputError(folder, _link(what)) from None
        if exc.errno == errno.ENOTDIR:
            raise InputError(folder, f"exists and is not a folder ({what} is a folder; move it away)") from None
        raise InputError(folder, f"cannot open {what}: {_problem(exc)}") from None
    st = os.fstat(fd)
    if st.st_uid != os.getuid():
        os.close(fd)
        raise InputError(folder, f"is owned by another user (uid {st.st_uid}); {what} must be your own")
    return fd


def refusal(st: os.stat_result, what: str) -> str | None:
    """Why ``st`` (an lstat, or the fstat of a file opened without following links) is not a file prtkit made
    in ``what``, or None.

    Examples
    --------
    A regular file of one's own with one link passes; a second hard link does not.

    >>> import os, tempfile
    >>> from prtkit.io.nofollow import refusal
    >>> with tempfile.TemporaryDirectory() as d:
    ...     a = os.path.join(d, "a")
    ...     _ = open(a, "w").write("x")
    ...     ok = refusal(os.lstat(a), "a checkpoint")
    ...     os.link(a, os.path.join(d, "b"))
    ...     print(ok, refusal(os.lstat(a), "a checkpoint").split(" (")[0])
    None has 2 hard links
    """
    if stat.S_ISLNK(st.st_mode):
        return _link(what)
    if not stat.S_ISREG(st.st_mode):
        return f"is not a regular file ({what} holds only the files prtkit made; move it away)"
    if st.st_uid != os.getuid():
        return f"is owned by another user (uid {st.st_uid}), not made by this prtkit"
    if st.st_nlink != 1:
        return f"has {st.st_nlink} hard links (a file prtkit made has one; it may be a file outside {what})"
    return None


def check_entry(path: Path, st: os.stat_result, what: str) -> None:
    """Raise an InputError naming ``path`` when :func:`refusal` refuses ``st``.

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.nofollow import check_entry
    >>> with tempfile.TemporaryDirectory() as d:
    ...     try:
    ...         check_entry(Path(d) / "sub", os.lstat(d), "a checkpoint")
    ...     except InputError as exc:
    ...         print(exc.path.endswith("sub"), exc.problem.split(" (")[0])
    True is not a regular file
    """
    why = refusal(st, what)
    if why is not None:
        raise InputError(path.parent / show_name(path.name), why)


def open_in(folder: Path, dir_fd: int, name: str, flags: int, *, create: bool = False, what: str) -> int:
    """Open file ``name`` of ``folder`` relative to its descriptor ``dir_fd``, without following a link,
    and check it (:func:`check_entry`).

    create : make it (``O_EXCL``: it must not exist yet); else ``flags`` decide (``O_CREAT`` in them,
    without ``O_EXCL``, opens or makes it).  A refusal is an InputError naming ``folder/name``.

    Examples
    --------
    ``create`` makes a new file; a symlink in the folder is refused.

    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.nofollow import open_dir, open_in
    >>> with tempfile.TemporaryDirectory() as d:
    ...     folder = Path(d)
    ...     dfd = open_dir(folder, create=False, what="a checkpoint")
    ...     fd = open_in(folder, dfd, "p.npy", os.O_WRONLY, create=True, what="a checkpoint")
    ...     os.close(fd)
    ...     os.symlink("p.npy", folder / "ln")
    ...     try:
    ...         open_in(folder, dfd, "ln", os.O_RDONLY, what="a checkpoint")
    ...     except InputError as exc:
    ...         print(exc.problem.split(" (")[0])
    ...     os.close(dfd)
    is a symbolic link
    """
    path = folder / name
    flags |= os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK  # never a link; never blocks on a FIFO
    if create:
        flags |= os.O_CREAT | os.O_EXCL
    try:
        fd = os.open(name, flags, 0o644, dir_fd=dir_fd)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(path, _link(what)) from None
        if exc.errno == errno.EEXIST:
            raise InputError(path, f"appeared while {what} was being written (not made by this prtkit)") from None
        raise InputError(path, f"cannot open: {_problem(exc)}") from None
    try:
        check_entry(path, os.fstat(fd), what)
    except BaseException:
        os.close(fd)
        raise
    return fd


def unlink_in(dir_fd: int, name: str, only: FileId | None = None) -> None:
    """Delete entry ``name`` of the folder of ``dir_fd`` (the entry itself, never what a link names); with
    ``only``, just while it is still that file (device, inode): a file put in its place meanwhile stays.

    Examples
    --------
    With ``only``, a file put in place of the one made stays.

    >>> import os, tempfile
    >>> from prtkit.io.nofollow import file_id, unlink_in
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = os.path.join(d, "a")
    ...     _ = open(p, "w").write("x")
    ...     made = file_id(os.stat(p))
    ...     os.rename(p, p + ".old")  # kept, so its inode is not reused
    ...     _ = open(p, "w").write("someone else's")
    ...     dfd = os.open(d, os.O_RDONLY)
    ...     unlink_in(dfd, "a", only=made)
    ...     kept = sorted(os.listdir(d))
    ...     unlink_in(dfd, "a")
    ...     unlink_in(dfd, "a")  # already gone: no error
    ...     os.close(dfd)
    ...     print(kept, sorted(os.listdir(d)))
    ['a', 'a.old'] ['a.old']
    """
    with contextlib.suppress(FileNotFoundError):
        if only is not None and file_id(os.stat(name, dir_fd=dir_fd, follow_symlinks=False)) != only:
            return
        os.unlink(name, dir_fd=dir_fd)


def moved(folder: Path, dir_fd: int) -> bool:
    """Whether ``folder`` no longer names the folder of ``dir_fd`` (removed, or replaced).

    Examples
    --------
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.io.nofollow import moved
    >>> with tempfile.TemporaryDirectory() as d:
    ...     folder = Path(d) / "ck"
    ...     folder.mkdir()
    ...     fd = os.open(folder, os.O_RDONLY)
    ...     still = moved(folder, fd)
    ...     folder.rmdir()
    ...     print(still, moved(folder, fd))
    ...     os.close(fd)
    False True
    """
    try:
        return file_id(os.stat(folder, follow_symlinks=False)) != file_id(os.fstat(dir_fd))
    except FileNotFoundError:
        return True


def pwrite_all(fd: int, data: bytes, offset: int) -> None:
    """Write all of ``data`` at ``offset`` (``os.pwrite`` may write less than asked).

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.io.nofollow import pwrite_all
    >>> with tempfile.TemporaryDirectory() as d:
    ...     fd = os.open(os.path.join(d, "f"), os.O_RDWR | os.O_CREAT)
    ...     pwrite_all(fd, b"abc", 0)
    ...     pwrite_all(fd, b"XY", 1)
    ...     print(os.pread(fd, 10, 0))
    ...     os.close(fd)
    b'aXY'
    """
    view = memoryview(data)
    while view:
        n = os.pwrite(fd, view, offset)
        view, offset = view[n:], offset + n
