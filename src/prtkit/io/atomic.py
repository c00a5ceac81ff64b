"""Atomic file output: write to a temporary file beside the target, then rename.

A reader (or a crash, or Ctrl-C) never sees a half-written file, and a failed
command leaves no output behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import PrtkitError


def check_writable(path) -> None:
    """Fail early (before long work) when ``path`` cannot be written."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise PrtkitError(f"{path}: cannot write, directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise PrtkitError(f"{path}: cannot write, directory {parent} is not writable")
    if path.is_dir():
        raise PrtkitError(f"{path}: cannot write, it is a directory")


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    On any exception (including KeyboardInterrupt) the temporary file is
    removed and ``path`` is left untouched.  ``suffix`` defaults to the
    target's suffix so libraries that pick a format by extension still work.
    """
    path = Path(path)
    check_writable(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.",
        suffix=(path.suffix if suffix is None else suffix),
        dir=str(path.parent if str(path.parent) else "."),
    )
    os.close(fd)
    # mkstemp makes 0600 files; outputs should get the usual permissions (0666 less the umask).
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
