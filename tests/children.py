"""Child processes of the tests: signals as on a terminal, and no child outlives its test.

A test run started in the background (``make test &`` in a non-interactive
shell, ``nohup``) has SIGINT ignored, and every child inherits that (POSIX);
prtkit rightly keeps an inherited ignored SIGINT ignored.  So a test that
starts a child starts it with :func:`start`, which

* restores SIGINT and SIGTERM to their defaults in the child (``preexec_fn``),
  so the child behaves as if started from a terminal, wherever pytest was
  started (``ignore_sigint=True`` starts it as from ``nohup`` instead);
* puts the child in a process group of its own, and registers it: the
  autouse fixture of conftest.py kills that group (the child and anything it
  started) when the test ends, pass or fail, and :func:`kill_all` runs at exit.

:func:`on_a_terminal` starts a child whose stderr is a pseudo-terminal, so
prtkit draws its progress bar there: the bar is the observable event "the
work has begun" that timing-sensitive tests wait on (never a sleep), with
:meth:`Terminal.wait_for_progress` or :meth:`Terminal.wait_for`.  :meth:`Terminal.text` is what the terminal shows
in the end (a carriage return goes back to the start of the line, so a bar
that was cleared leaves nothing).
"""

from __future__ import annotations

import atexit
import fcntl
import os
import signal
import struct
import subprocess
import sys
import termios
import threading
import time

PRTKIT = [sys.executable, "-m", "prtkit"]

#: Generous: a deadline for events on a loaded machine, not an expected duration.
DEADLINE_S = 120.0

_started: list[subprocess.Popen] = []


def _preexec(ignore_sigint: bool, then):
    def preexec() -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_DFL)
        if ignore_sigint:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if then is not None:
            then()

    return preexec


def start(args, *, ignore_sigint: bool = False, **kwargs) -> subprocess.Popen:
    """``subprocess.Popen(args, **kwargs)`` with SIGINT and SIGTERM at their defaults in the child (SIGINT
    ignored if ``ignore_sigint``), in a process group of its own, stdin /dev/null unless given; killed
    when the test ends.  A ``preexec_fn`` given runs after the signals are set."""
    kwargs.setdefault("stdin", subprocess.DEVNULL)
    preexec = _preexec(ignore_sigint, kwargs.pop("preexec_fn", None))
    proc = subprocess.Popen([str(a) for a in args], preexec_fn=preexec, process_group=0, **kwargs)
    _started.append(proc)
    return proc


def started() -> int:
    """How many children were started so far (a mark for :func:`kill_since`)."""
    return len(_started)


def kill(proc: subprocess.Popen) -> None:
    """SIGKILL to ``proc``'s process group (the child and its own children), then reap it and close its pipes.

    Once the child has been reaped its pid is free again (pid_max is 32768 here): a live process with that pid
    is another one (Linux keeps a pid reserved while any process still has it as its group, so the child's own
    orphans cannot coexist with it), perhaps the leader of another test's group, which must not be killed."""
    if proc.returncode is None or not _exists(proc.pid):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass  # the group is gone: the child ended and left nothing behind
    if proc.poll() is None:
        proc.kill()
    try:
        proc.communicate(timeout=30)
    except (ValueError, OSError, subprocess.TimeoutExpired):
        pass  # pipes already read and closed by the test


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's
    return True


def kill_since(mark: int) -> None:
    """Kill every child started after :func:`started` returned ``mark``, newest first."""
    while len(_started) > mark:
        kill(_started.pop())


def kill_all() -> None:
    kill_since(0)


atexit.register(kill_all)


def proc_status(pid: int) -> dict[str, str]:
    """The fields of /proc/PID/status (Linux): ``SigIgn``, ``SigCgt`` (hex masks), ``State``, ..."""
    with open(f"/proc/{pid}/status") as f:
        return {k: v.strip() for k, v in (line.split(":", 1) for line in f if ":" in line)}


def signal_mask_has(mask: str, sig: int) -> bool:
    """Whether the hex signal mask of /proc/PID/status (``SigIgn``, ``SigCgt``) holds ``sig``."""
    return bool(int(mask, 16) & (1 << (sig - 1)))


class Terminal:
    """The master side of the pseudo-terminal a child writes its stderr to; a thread reads it all the time
    (so the child never blocks on a full terminal) until the child and its children have closed it."""

    def __init__(self, master: int) -> None:
        self._fd = master
        self._data = bytearray()
        self._cond = threading.Condition()
        self._closed = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                chunk = os.read(self._fd, 65536)
            except OSError:  # EIO: every writer has closed the terminal
                chunk = b""
            with self._cond:
                if not chunk:
                    self._closed = True
                    self._cond.notify_all()
                    break
                self._data += chunk
                self._cond.notify_all()
        os.close(self._fd)

    def raw(self) -> bytes:
        with self._cond:
            return bytes(self._data)

    def wait_for(self, text: bytes, *, since: int = 0, proc: subprocess.Popen | None = None,
                 timeout: float = DEADLINE_S) -> int:  # fmt: skip
        """Until ``text`` appears in the output at or after byte ``since``; the offset just past it.

        Fails at once when the output ends (or ``proc`` exits) before it appears, or after ``timeout``."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                at = self._data.find(text, since)
                if at >= 0:
                    return at + len(text)
                left = deadline - time.monotonic()
                if self._closed or left <= 0 or (proc is not None and proc.poll() is not None):
                    shown = screen(bytes(self._data))
                    raise AssertionError(f"{text!r} never appeared on the terminal; it shows: {shown!r}")
                self._cond.wait(min(left, 0.1))

    def wait_for_progress(self, proc: subprocess.Popen | None = None, timeout: float = DEADLINE_S) -> int:
        """Until prtkit's progress bar has been drawn twice (its first drawing is made while the bar is being
        set up; the second, by an update, means the work's loop has begun); the offset just past it."""
        first = self.wait_for(b"%|", proc=proc, timeout=timeout)
        return self.wait_for(b"%|", since=first, proc=proc, timeout=timeout)

    def text(self, timeout: float = DEADLINE_S) -> str:
        """Everything the terminal shows once the child has closed it (see :func:`screen`)."""
        self._reader.join(timeout)
        assert not self._reader.is_alive(), "the terminal is still open"
        return screen(self.raw())


def on_a_terminal(args, *, columns: int = 100, **kwargs) -> tuple[subprocess.Popen, Terminal]:
    """:func:`start` with the child's stderr on a new pseudo-terminal ``columns`` wide (not its controlling
    terminal: the test sends the signals itself); the child and the :class:`Terminal` reading it."""
    master, slave = os.openpty()
    try:
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
        proc = start(args, stderr=slave, **kwargs)
    except BaseException:
        os.close(master)
        raise
    finally:
        os.close(slave)
    return proc, Terminal(master)


def screen(raw: bytes) -> str:
    """The lines a terminal shows for ``raw``: ``\\r\\n`` ends a line, a lone ``\\r`` goes back to the start of
    the line and what follows overwrites it; trailing blanks dropped."""
    lines = []
    for line in raw.decode("utf-8", "replace").replace("\r\n", "\n").split("\n"):
        cells: list[str] = []
        col = 0
        for ch in line:
            if ch == "\r":
                col = 0
                continue
            if col < len(cells):
                cells[col] = ch
            else:
                cells.append(ch)
            col += 1
        lines.append("".join(cells).rstrip())
    return "\n".join(lines)
