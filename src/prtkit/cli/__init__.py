"""The ``prtkit`` command: a thin layer over the library API.

Each subcommand lives in a module ``prtkit.cli.cmd_<name>`` that defines
``register(subparsers)``; the parser gathers them all.  Every user-facing
failure (:class:`prtkit.errors.PrtkitError`, ``ValueError`` from argument
checks, ``OSError`` from files, and argparse's own complaints) is printed as
one line ``prtkit: error: ...`` and exits with status 2.  Warnings raised
while a command runs (numpy's RuntimeWarnings on an input the command then
refuses) are held: shown after a success, dropped after a failure.

Signals: Ctrl-C (SIGINT) prints ``prtkit: interrupted`` and exits 130,
SIGTERM prints ``prtkit: terminated`` and exits 143 (128 + the signal, as a
shell reports them), at any moment of the run, the imports included.  The
command's atomic writes leave their temporary files unrenamed
(:func:`prtkit.io.atomic.deferred_renames`) until it has finished and its
signals are settled: a signal before that removes them all (nothing new is
left), one after it is ignored and the command exits 0 with its whole
output.  The first signal decides the status (see :class:`_Signals`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import signal
import sys
import warnings

from .. import __version__
from ..errors import Interrupted, PrtkitError, Terminated
from ._params import cli_message

#: signal -> (exit status 128 + signal, the word printed)
_EXIT: dict[int, tuple[int, str]] = {int(signal.SIGINT): (130, "interrupted"), int(signal.SIGTERM): (143, "terminated")}


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors: ``prtkit: error: MESSAGE`` and exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        # "argument --seed: --seed: must be ..." -> "--seed: must be ..." (our types name their option).
        message = re.sub(r"^argument ([^:]+): \1: ", r"\1: ", message)
        sub = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        hint = f" (see prtkit {sub} --help)" if sub else " (see prtkit --help)"
        self.exit(2, f"prtkit: error: {message}{hint}\n")


def commands() -> list[str]:
    """The subcommands, from the ``cmd_<name>.py`` modules present (nothing is imported)."""
    return sorted(m.name[4:] for m in pkgutil.iter_modules(__path__) if m.name.startswith("cmd_"))


#: The one subcommand :func:`build_parser` registers when :func:`main` runs it (None: all of them).
_ONLY: str | None = None
#: The parsed arguments of the command being run: an error from a library that names no file is
#: prefixed with the command's input files (_named).
_PARSED: list[argparse.Namespace] = []


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``prtkit`` parser with every subcommand, or with ``only`` that one.

    Each subcommand's module is imported to register it; :func:`main` registers only the
    subcommand it runs, so ``prtkit bake`` does not pay for importing ``render`` or ``view``.
    """
    only = only or _ONLY
    parser = _Parser(
        prog="prtkit",
        description="Precomputed Radiance Transfer toolkit: bake, light, relight, render, compress.",
    )
    parser.add_argument("--version", action="version", version=f"prtkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in [only] if only in commands() else commands():
        importlib.import_module(f"{__name__}.cmd_{name}").register(sub)
    parser.set_defaults(_subparsers=sub.choices)  # _dispatch: a subcommand's own error for its unknown flags
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The subcommand ``argv`` runs (its first word: the top level takes only --help and --version)."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first is not None and argv[0] == first and first in commands() else None


_NEGATIVE_LIST = re.compile(r"^-(\d|\.\d)[\d.eE+-]*(,[-+]?[\d.eE+-]+)*$")


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--rotate -90,0,0`` -> ``--rotate=-90,0,0``: argparse would take "-90,0,0" for an option."""
    out: list[str] = []
    for a in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_LIST.match(a):
            out[-1] = f"{out[-1]}={a}"
        else:
            out.append(a)
    return out


class _Signals:
    """SIGINT and SIGTERM raise in the main thread (:class:`Interrupted`, :class:`Terminated`); remembers the first.

    Installed only in the main thread and only over handlers that are not
    SIG_IGN (a command started with SIGINT ignored, e.g. ``nohup``, keeps
    ignoring it); the previous handlers come back on exit, so calling
    :func:`main` in-process leaves the caller's handlers as they were.

    Some libraries swallow the exception (trimesh's optional imports catch
    BaseException), so after a signal the exception is raised again every
    :data:`RERAISE_S` seconds (SIGALRM) until :meth:`settle` says main() has
    it; a second signal before then raises again too.  After :meth:`settle`,
    signals are ignored so that the way out is not interrupted.

    A signal that lands in code Python runs as a callback (a weakref callback of
    importlib's module locks, a ``__del__``) cannot propagate: Python would print
    it as "Exception ignored in ..." with a traceback.  While installed, such
    unraisable :class:`Interrupted` / :class:`Terminated` are dropped silently
    (the re-raise delivers them to main()); any other unraisable exception is
    reported as before.

    ``program``: main() runs as the process's command (``argv`` None): the
    handlers become SIG_IGN on exit instead of coming back, so a signal during
    the interpreter's own exit cannot turn a finished command (its outputs
    written) into a process killed by the signal.
    """

    RERAISE_S = 0.25

    def __init__(self, program: bool = False) -> None:
        self.program = program
        self.received: int | None = None
        self.settled = False
        self._old: dict[int, object] = {}
        self._alarm: object = None
        self._unraisable: object = None

    def _unraisable_hook(self, unraisable) -> None:
        if isinstance(unraisable.exc_value, (Interrupted, Terminated)):
            return
        self._unraisable(unraisable)  # type: ignore[operator]

    def _raise(self) -> None:
        raise Terminated() if self.received == signal.SIGTERM else Interrupted()

    def _handle(self, signum, frame) -> None:
        if self.settled:
            return  # main() is already on its way out: let it finish cleanly
        if self.received is None:
            self.received = signum
            if hasattr(signal, "setitimer"):
                self._alarm = signal.signal(signal.SIGALRM, self._again)
                signal.setitimer(signal.ITIMER_REAL, self.RERAISE_S, self.RERAISE_S)
        self._raise()

    def _again(self, signum, frame) -> None:
        if not self.settled:
            self._raise()

    def settle(self) -> None:
        """main() has caught the exception (or finished): stop raising."""
        self.settled = True
        if self._alarm is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self._alarm)  # type: ignore[arg-type]
            self._alarm = None

    def __enter__(self) -> _Signals:
        import threading

        if threading.current_thread() is threading.main_thread():
            self._unraisable, sys.unraisablehook = sys.unraisablehook, self._unraisable_hook
            for sig in _EXIT:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        self.settle()
        for sig, old in self._old.items():
            signal.signal(sig, signal.SIG_IGN if self.program else old)  # type: ignore[arg-type]
        if self._unraisable is not None:
            sys.unraisablehook = self._unraisable  # type: ignore[assignment]
            self._unraisable = None


def _stopped(signum: int) -> int:
    code, word = _EXIT.get(signum, (130, "interrupted"))
    print(f"prtkit: {word}", file=sys.stderr)
    return code


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush of the broken pipe stays quiet."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real stdout (captured in a test)
        pass


def _error_line(exc: BaseException) -> str:
    """The one line printed after ``prtkit: error:``; a library error's parameter as its flag (``_params``)."""
    text = cli_message(exc)
    if not isinstance(exc, PrtkitError):  # a library's message: its first line says what happened
        text = text.splitlines()[0] if text else ""
    msg = text or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{exc.filename}: {exc.strerror or msg}"
    elif not isinstance(exc, PrtkitError):
        msg = _named(msg)
    return _escaped(msg)


def _named(msg: str) -> str:
    """``msg`` of a library's error ("operands could not be broadcast ...") after the input files of the
    command, when it names none of them: the line must say which files the problem came from."""
    files: list[str] = []
    for args in _PARSED[-1:]:
        for value in vars(args).values():
            for v in value if isinstance(value, (list, tuple)) else [value]:
                if isinstance(v, (str, os.PathLike)) and str(v) and os.path.isfile(v) and str(v) not in files:
                    files.append(str(v))
    if not files or any(f in msg or os.path.basename(f) in msg for f in files):
        return msg
    return f"{', '.join(files)}: {msg}"


def _escaped(text: str) -> str:
    """``text`` with control characters as escapes (``\\n``, ``\\x1b``): a file name with a newline or a
    terminal escape must not forge a second stderr line or recolour the terminal."""
    return "".join(ch.encode("unicode_escape").decode("ascii") if ord(ch) < 32 or ord(ch) == 127 else ch for ch in text)


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    # One line per error: OpenCV would also log its own "[ERROR:0@...]" lines on stderr.
    os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
    _PARSED.clear()  # an earlier main() in this process (a test, a script) is not this command
    with _Signals(program=argv is None) as signals:
        renames: list = []  # the command's prtkit.io.atomic.Renames, once _run has begun running it
        try:
            try:
                # Warnings (numpy's RuntimeWarnings on a bad input the code then refuses, a library's
                # notes) wait for the end: shown after a success, dropped after a failure, whose
                # report is its one error line.
                with warnings.catch_warnings(record=True) as held:
                    status = _dispatch(argv, renames)
            finally:
                # A re-raised signal may land before this line: it then replaces the first
                # exception and is mapped below like it.
                signals.settle()
            # The outputs appear only now, when no signal can stop the command any more: a signal
            # before this line leaves nothing new (exit 130/143), one after it is ignored (exit 0).
            for r in renames:
                r.commit()
            if status == 0:
                for w in held:
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)
            return status
        except SystemExit:
            _discard(renames)
            raise  # argparse's --help, --version and one-line errors
        except BaseException as exc:
            signals.settle()  # the signal raised inside settle() itself: stop the re-raising now
            _discard(renames)  # every temporary file, whatever instant the command stopped at
            # A signal can surface as another exception (an import that failed half way
            # raises ImportError or SystemError): the signal decides the exit status.
            if signals.received is not None:
                return _stopped(signals.received)
            if isinstance(exc, BrokenPipeError):  # "prtkit info X | head": the reader left, as for cat
                _silence_stdout()
                return 141  # 128 + SIGPIPE, the status a shell reports for a tool the pipe stopped
            if isinstance(exc, KeyboardInterrupt):  # raised without our handler (another thread's, a test)
                return _stopped(signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
            if isinstance(exc, (PrtkitError, ValueError, OSError)):
                print(f"prtkit: error: {_error_line(exc)}", file=sys.stderr)
                return 2
            raise


def _discard(renames: list) -> None:
    for r in renames:
        r.discard()


def _dispatch(argv: list[str] | None, renames: list) -> int:
    """Run the command; its atomic writes wait in the ``Renames`` appended to ``renames`` (main() commits)."""
    words = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    if words == ["--version"]:  # answered before any subcommand (numpy and more) is imported
        print(f"prtkit {__version__}")
        return 0
    return _run(words, renames)


def _run(words: list[str], renames: list) -> int:
    global _ONLY
    # The parser imports the subcommand's module (no numerical module: the command imports those when it
    # runs, issue 30); a signal may land here too.
    _ONLY = _command_of(words) if words else None
    try:
        parser = build_parser()
    finally:
        _ONLY = None
    args, unknown = parser.parse_known_args(words)
    _PARSED.append(args)
    if unknown:  # "prtkit bake M --bogus": the hint names "prtkit bake --help", not the top level's
        sub = args._subparsers.get(getattr(args, "command", None) or "", parser)
        sub.error(f"unrecognized arguments: {' '.join(unknown)}")
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    # Only a command writes (parsing, --help and argparse's errors write nothing), so its journal of
    # atomic writes, and the imports it takes (secrets, hashlib), wait until it runs.
    from ..io.atomic import deferred_renames

    with deferred_renames() as journal:
        renames.append(journal)
        status = int(args.func(args) or 0)
    sys.stdout.flush()  # a closed pipe shows here, inside main(), not in the interpreter's last flush
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
