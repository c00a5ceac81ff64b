"""The ``prtkit`` command: a thin layer over the library API.

Each subcommand lives in a module ``prtkit.cli.cmd_<name>`` that defines
``register(subparsers)``; the parser gathers them all.  Every user-facing
failure (:class:`prtkit.errors.PrtkitError`, ``ValueError`` from argument
checks, ``OSError`` from files, and argparse's own complaints) is printed as
one line ``prtkit: error: ...`` and exits with status 2.

Signals: Ctrl-C (SIGINT) prints ``prtkit: interrupted`` and exits 130,
SIGTERM prints ``prtkit: terminated`` and exits 143 (128 + the signal, as a
shell reports them), at any moment of the run, the imports included; atomic
writes remove their temporary files on the way out, so no partial output
is left.  The first signal wins: later ones are ignored while cleaning up.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import re
import signal
import sys

from .. import __version__
from ..errors import PrtkitError, Terminated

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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="prtkit",
        description="Precomputed Radiance Transfer toolkit: bake, light, relight, render, compress.",
    )
    parser.add_argument("--version", action="version", version=f"prtkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name.startswith("cmd_")):
        importlib.import_module(f"{__name__}.{mod}").register(sub)
    return parser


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
    """SIGINT and SIGTERM raise in the main thread (KeyboardInterrupt, :class:`Terminated`); remembers the first.

    Installed only in the main thread and only over handlers that are not
    SIG_IGN (a command started with SIGINT ignored, e.g. ``nohup``, keeps
    ignoring it); the previous handlers come back on exit, so calling
    :func:`main` in-process leaves the caller's handlers as they were.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self._old: dict[int, object] = {}

    def _handle(self, signum, frame) -> None:
        if self.received is not None:
            return  # already stopping: let the cleanup (removing temporary files) finish
        self.received = signum
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    def __enter__(self) -> _Signals:
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in _EXIT:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)  # type: ignore[arg-type]


def _stopped(signum: int) -> int:
    code, word = _EXIT.get(signum, (130, "interrupted"))
    print(f"prtkit: {word}", file=sys.stderr)
    return code


def _error_line(exc: BaseException) -> str:
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{exc.filename}: {exc.strerror or msg}"
    return msg


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    with _Signals() as signals:
        try:
            # The parser imports every subcommand (numpy and more): a signal may land here too.
            parser = build_parser()
            args = parser.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
            if not getattr(args, "func", None):
                parser.print_help()
                return 0
            return int(args.func(args) or 0)
        except SystemExit:
            raise  # argparse's --help, --version and one-line errors
        except BaseException as exc:
            # A signal can surface as another exception (an import that failed half way
            # raises ImportError or SystemError): the signal decides the exit status.
            if signals.received is not None:
                return _stopped(signals.received)
            if isinstance(exc, KeyboardInterrupt):  # raised without our handler (another thread's, a test)
                return _stopped(signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
            if isinstance(exc, (PrtkitError, ValueError, OSError)):
                print(f"prtkit: error: {_error_line(exc)}", file=sys.stderr)
                return 2
            raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
