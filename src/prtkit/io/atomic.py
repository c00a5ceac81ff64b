"""Atomic file output: write to a temporary file beside the target, then rename.

A reader (or a crash, or Ctrl-C, or SIGTERM) never sees a half-written file,
and a failed command leaves no output behind.  The checks run before any
work: :func:`check_writable` (the folder exists and is writable; an existing
target is a regular file, never a device, FIFO or socket that the rename
would replace) and :func:`check_outputs` (no output is one of the command's
inputs, so ``prtkit bake a.glb -o a.glb`` cannot destroy ``a.glb``).

The command line runs each command inside :func:`deferred_renames`: the
renames wait until the command has finished and its signals are settled, so
a Ctrl-C or SIGTERM at any moment leaves either nothing new (the temporary
files are removed) or, once the renames have begun, the whole output and
exit status 0 (see :class:`Renames`).
"""

from __future__ import annotations

import contextlib
import errno as _errno
import os
import secrets
import stat
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from ..errors import OutputError, PrtkitError

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def check_writable(path) -> None:
    """Fail early (before long work) when ``path`` cannot be written.

    Refused: a missing or unwritable folder, a directory, and an existing
    target that is not a regular file (``-o /dev/null``, a FIFO, a socket;
    followed through symlinks): the atomic rename would replace the special
    file itself, which as root destroys ``/dev/null`` for everyone.

    Examples
    --------
    A missing folder and a character device are refused before any work.

    >>> import os, tempfile
    >>> from prtkit.io.atomic import check_writable
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_writable(os.path.join(d, "new.npz"))  # absent is fine
    ...     try:
    ...         check_writable(os.path.join(d, "no", "x.npz"))
    ...     except Exception as exc:
    ...         print(type(exc).__name__, str(exc).endswith("does not exist"))
    PrtkitError True
    >>> check_writable("/dev/null")
    Traceback (most recent call last):
    ...
    prtkit.errors.OutputError: /dev/null: cannot write, it exists and is a character device (...)
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise PrtkitError(f"{path}: cannot write, directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise PrtkitError(f"{path}: cannot write, directory {parent} is not writable")
    try:
        st = os.stat(path)
    except FileNotFoundError:  # absent, or a dangling symlink: the rename makes a new file
        return
    except OSError as exc:
        raise OutputError(path, f"cannot write: {_problem(exc)}", exc.errno) from None
    if stat.S_ISDIR(st.st_mode):
        raise PrtkitError(f"{path}: cannot write, it is a directory")
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
        raise OutputError(path, f"cannot write, it exists and is {kind} (prtkit replaces only regular files)")


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # either is missing or unreadable: not the same existing file
        return False


def _files_of(path: Path) -> list[Path]:
    # A folder input (six cube faces) stands for every file directly inside it.
    if path.is_dir():
        with contextlib.suppress(OSError):
            return [p for p in path.iterdir() if p.is_file()]
        return []
    return [path]


def check_outputs(outputs: Iterable, inputs: Iterable = ()) -> None:
    """Refuse, before any work, outputs that would destroy an input or each other.

    Each output (``None`` entries are skipped) must pass :func:`check_writable`,
    must not be the same file as any input (``os.path.samefile``: symlinks and
    hard links resolved; an input folder counts as every file directly in
    it), and no two outputs may name the same file.  Raises
    :class:`~prtkit.errors.OutputError` naming the output and the input.

    Examples
    --------
    An output that is an input (here through a symlink) or named twice is refused.

    >>> import os, tempfile
    >>> from prtkit.errors import OutputError
    >>> from prtkit.io.atomic import check_outputs
    >>> with tempfile.TemporaryDirectory() as d:
    ...     a, link = os.path.join(d, "a.glb"), os.path.join(d, "l.glb")
    ...     _ = open(a, "w").write("x")
    ...     os.symlink(a, link)
    ...     check_outputs([os.path.join(d, "b.npz"), None], [a])  # fine
    ...     for outs in ([link], [os.path.join(d, "c"), os.path.join(d, "c")]):
    ...         try:
    ...             check_outputs(outs, [a])
    ...         except OutputError as exc:
    ...             print(exc.problem.split(";")[0])
    is the input ...a.glb
    named twice as an output
    """
    outs = [Path(o) for o in outputs if o is not None]
    ins = [f for i in inputs if i is not None for f in _files_of(Path(i))]
    for n, out in enumerate(outs):
        check_writable(out)
        for inp in ins:
            if _same(out, inp):
                what = "the input" if str(inp) == str(out) else f"the input {inp}"
                raise OutputError(out, f"is {what}; writing it would destroy it (choose another output file)")
        for other in outs[:n]:
            if _same(out, other) or os.path.abspath(out) == os.path.abspath(other):
                what = f"is the same file as the output {other}"
                if str(out) == str(other):
                    what = "named twice as an output"
                raise OutputError(out, f"{what}; give each output its own file")


def check_output(path, inputs: Iterable = ()) -> None:
    """:func:`check_outputs` for one output ``path``.

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.errors import OutputError
    >>> from prtkit.io.atomic import check_output
    >>> with tempfile.TemporaryDirectory() as d:
    ...     a = os.path.join(d, "a.glb")
    ...     _ = open(a, "w").write("x")
    ...     try:
    ...         check_output(a, [a])
    ...     except OutputError as exc:
    ...         print(exc.problem)
    is the input; writing it would destroy it (choose another output file)
    """
    check_outputs([path], inputs)


def _problem(exc: BaseException) -> str:
    # "No space left on device" -> "no space left on device"; messages without an errno as they are.
    text = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    return text[:1].lower() + text[1:]


def _write_error(path: Path, tmp: str, exc: BaseException) -> OutputError:
    """The failure of a write, named by the target (never the hidden temporary file)."""
    errno = getattr(exc, "errno", None)
    if errno is None:
        # Libraries (OpenEXR, OpenCV) report a full disk as a RuntimeError or an OSError without
        # errno, some in words ("... No space left on device."), some not at all.
        full = "no space left on device" in str(exc).lower()
        with contextlib.suppress(OSError):
            full = full or os.statvfs(path.parent).f_bavail == 0
        if full:
            return OutputError(path, "no space left on device", 28)
    problem = _problem(exc)
    if tmp:  # "" when the temporary file could not be made: replacing "" would put the path between letters
        problem = problem.replace(tmp, str(path))
    return OutputError(path, problem, errno)


class Renames:
    """The temporary files of one command and the renames that wait for its end (:func:`deferred_renames`).

    Every temporary file is noted *before* it is created, so :meth:`discard` can remove it whatever
    instant a signal lands at (inside the creation, between the write and the rename, in the middle of
    the clean-up).  :meth:`commit` makes the renames, in order, once the command has finished: the
    caller runs it where no signal can interrupt it (the CLI after :meth:`_Signals.settle`).

    Examples
    --------
    Inside :func:`deferred_renames` the target appears only at :meth:`Renames.commit`;
    :meth:`Renames.discard` would leave nothing behind.

    >>> import os, tempfile
    >>> from prtkit.io.atomic import atomic_write_bytes, deferred_renames
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with deferred_renames() as journal:
    ...         atomic_write_bytes(os.path.join(d, "x.bin"), b"1")
    ...         before = sorted(os.listdir(d))
    ...         journal.commit()
    ...     print(len(before), before[0].startswith(".x.bin."), os.listdir(d))
    1 True ['x.bin']
    """

    def __init__(self) -> None:
        self.temps: set[str] = set()  # created (or being created), neither renamed nor removed yet
        self.waiting: dict[str, tuple[str, Path]] = {}  # absolute target -> (temporary file, target)
        self.at_once = 0  # inside renames_at_once(): rename without waiting
        self.after: list[Callable[[], None]] = []  # after_outputs(): run once the renames are made

    def wait(self, tmp: str, path: Path) -> None:
        key = os.path.abspath(path)
        before = self.waiting.get(key)
        self.waiting[key] = (tmp, path)
        if before is not None:  # written twice: the last write wins
            self.forget(before[0])
            with contextlib.suppress(FileNotFoundError):
                os.unlink(before[0])

    def forget(self, tmp: str) -> None:
        self.temps.discard(tmp)
        for key in [k for k, (t, _) in self.waiting.items() if t == tmp]:
            del self.waiting[key]

    def commit(self) -> None:
        """Rename every waiting temporary file onto its target; a failure removes the rest and raises.

        >>> import os, tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     with deferred_renames() as journal:
        ...         atomic_write_bytes(os.path.join(d, "x.bin"), b"1")
        ...         before = os.listdir(d) == ["x.bin"]
        ...         journal.commit()
        ...     print(before, os.listdir(d))
        False ['x.bin']
        """
        while self.waiting:
            key = next(iter(self.waiting))
            tmp, path = self.waiting[key]
            try:
                os.replace(tmp, path)
            except OSError as exc:
                self.discard()
                raise _write_error(path, tmp, exc) from None
            del self.waiting[key]
            self.temps.discard(tmp)
        after, self.after = self.after, []
        self.discard()
        for action in after:
            action()

    def discard(self) -> None:
        """Remove every temporary file (the command failed or was stopped): nothing new is left; the
        :func:`after_outputs` actions are dropped with them."""
        self.after.clear()
        self.waiting.clear()
        while self.temps:
            with contextlib.suppress(OSError):
                os.unlink(self.temps.pop())


#: The renames of the command being run (:func:`deferred_renames`); None: rename at once.
_renames: Renames | None = None


@contextlib.contextmanager
def deferred_renames() -> Iterator[Renames]:
    """Within: :func:`atomic_path` writes its temporary file but leaves the rename to the caller's
    :meth:`Renames.commit` (or :meth:`Renames.discard`).  The command line wraps every command in it.

    Examples
    --------
    A stopped command discards its temporary files: nothing new is left.

    >>> import os, tempfile
    >>> from prtkit.io.atomic import atomic_write_bytes, deferred_renames
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with deferred_renames() as journal:
    ...         atomic_write_bytes(os.path.join(d, "x.bin"), b"1")
    ...         journal.discard()
    ...     print(os.listdir(d))
    []
    """
    global _renames
    before, _renames = _renames, Renames()
    try:
        yield _renames
    finally:
        _renames = before


@contextlib.contextmanager
def renames_at_once() -> Iterator[None]:
    """Within: :func:`atomic_path` renames as soon as its file is written, even in :func:`deferred_renames`
    (a batch's finished outputs stay when it is stopped).

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.io.atomic import atomic_write_bytes, deferred_renames, renames_at_once
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with deferred_renames() as journal:
    ...         with renames_at_once():
    ...             atomic_write_bytes(os.path.join(d, "x.bin"), b"1")
    ...         print(os.listdir(d))
    ...         journal.discard()  # a finished output stays
    ...     print(os.listdir(d))
    ['x.bin']
    ['x.bin']
    """
    journal = _renames
    if journal is None:
        yield
        return
    journal.at_once += 1
    try:
        yield
    finally:
        journal.at_once -= 1


def after_outputs(action: Callable[[], None]) -> None:
    """Run ``action`` once this command's outputs exist: at once outside :func:`deferred_renames` (or in
    :func:`renames_at_once`), else after :meth:`Renames.commit`, where no signal stops the command.

    A streamed bake removes its checkpoint this way: a SIGTERM before the output appears leaves the
    checkpoint to resume and exit 143; after it, the removal finishes and the status is 0.

    Examples
    --------
    >>> from prtkit.io.atomic import after_outputs, deferred_renames
    >>> done = []
    >>> after_outputs(lambda: done.append("now"))  # outside: at once
    >>> with deferred_renames() as journal:
    ...     after_outputs(lambda: done.append("later"))
    ...     print(done)
    ...     journal.commit()
    ['now']
    >>> done
    ['now', 'later']
    """
    journal = _renames
    if journal is None or journal.at_once:
        action()
    else:
        journal.after.append(action)


def _create_temp(path: Path, suffix: str, journal: Renames | None) -> str:
    """Create an empty hidden file ``.NAME.XXXXXXXX<suffix>`` beside ``path`` (0666 less the umask, the
    mode of any new file; never following a link); noted in ``journal`` before it exists."""
    folder = str(path.parent) if str(path.parent) else "."
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = os.path.join(folder, f".{path.name}.{secrets.token_hex(4)}{suffix}")
        if journal is not None:
            journal.temps.add(tmp)
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            if journal is not None:
                journal.temps.discard(tmp)  # someone else's file: never removed
            continue
        except OSError as exc:
            if journal is not None:
                journal.temps.discard(tmp)
            raise _write_error(path, "", exc) from None
        os.close(fd)
        return tmp
    raise OutputError(path, f"cannot create a temporary file in {folder}", _errno.EEXIST)


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    On any exception (including KeyboardInterrupt and the CLI's SIGTERM) the
    temporary file is removed and ``path`` is left untouched.  An OSError or
    RuntimeError of the write (a full disk, an I/O error) becomes an
    :class:`~prtkit.errors.OutputError` naming ``path``, e.g.
    ``"x.exr: no space left on device"``.  ``suffix`` defaults to the
    target's suffix so libraries that pick a format by extension still work.
    Inside :func:`deferred_renames` (the command line) the rename waits for
    the end of the command.

    Examples
    --------
    On success the temporary file replaces the target; on an error the target is untouched.

    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from prtkit.io.atomic import atomic_path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     target = Path(d) / "out.txt"
    ...     with atomic_path(target) as tmp:
    ...         _ = tmp.write_text("new")
    ...     try:
    ...         with atomic_path(target) as tmp:
    ...             _ = tmp.write_text("half-written")
    ...             raise KeyboardInterrupt
    ...     except KeyboardInterrupt:
    ...         pass
    ...     print(target.read_text(), os.listdir(d))
    new ['out.txt']
    """
    path = Path(path)
    check_writable(path)
    journal = _renames
    tmp = _create_temp(path, path.suffix if suffix is None else suffix, journal)
    try:
        yield Path(tmp)
        if journal is not None and not journal.at_once:
            journal.wait(tmp, path)
        else:
            os.replace(tmp, path)
            if journal is not None:
                journal.temps.discard(tmp)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if journal is not None:
            journal.forget(tmp)
        if isinstance(exc, (OSError, RuntimeError)) and not isinstance(exc, PrtkitError):
            raise _write_error(path, tmp, exc) from exc
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically.

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.io.atomic import atomic_write_bytes
    >>> with tempfile.TemporaryDirectory() as d:
    ...     atomic_write_bytes(os.path.join(d, "b.bin"), b"abc")
    ...     print(open(os.path.join(d, "b.bin"), "rb").read())
    b'abc'
    """
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
