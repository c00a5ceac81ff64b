"""``--quiet`` and ``--json``, the same on every subcommand (docs/cli.md, "Conventions").

``-q/--quiet``: nothing on success but the command's output files (errors and warnings still print).
``--json`` (the commands that print a summary line): one JSON object on stdout instead of that line,
with the numbers it prints: ``command``, ``outputs`` (the files written), ``seconds`` (the command's run)
and the counts of each command (docs/cli.md lists them).  It is printed once the outputs exist (after
the command's deferred renames, :func:`prtkit.io.atomic.after_outputs`); a command that fails prints its
one error line on stderr and no JSON.

A command registers ``func=reported(NAME, run)``; its ``run`` (and the helpers it calls) add their numbers
with :func:`note`, which does nothing without ``--json``.  ``--json`` implies ``--quiet`` for the human
lines (``args.quiet`` is set), so helpers that print only ``if not args.quiet`` stay silent.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable


def add_quiet_arg(p, help: str = "print nothing on success") -> None:
    """``-q/--quiet``."""
    p.add_argument("-q", "--quiet", action="store_true", help=help)


def add_json_arg(p) -> None:
    """``--json``: the summary as one JSON object on stdout."""
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary as one JSON object on stdout (outputs, counts, seconds; docs/cli.md) "
        "instead of the summary line",
    )


def add_summary_args(p, quiet_help: str = "print nothing on success") -> None:
    """``-q/--quiet`` and ``--json``."""
    add_quiet_arg(p, quiet_help)
    add_json_arg(p)


def wants_json(args) -> bool:
    return bool(getattr(args, "json", False))


def note(args, **fields) -> None:
    """Add ``fields`` to the JSON summary of this run (nothing without ``--json``)."""
    report = getattr(args, "json_report", None)
    if report is not None:
        report.update(fields)


def reported(command: str, run: Callable, fill: Callable | None = None) -> Callable:
    """``run(args)`` with ``--json``: the human lines off, a report filled by :func:`note` (and by
    ``fill(args, report)`` once the outputs exist: counts read back from them), printed as JSON."""

    def wrapped(args) -> int:
        if not wants_json(args):
            return run(args)
        from ..io.atomic import after_outputs

        args.quiet = True
        args.json_report = report = {"command": command}
        t0 = time.perf_counter()
        status = run(args)
        seconds = time.perf_counter() - t0

        def emit() -> None:
            if fill is not None:
                try:
                    fill(args, report)
                except Exception:  # noqa: BLE001 - the counts read back are a courtesy: never fail a done command
                    pass
            given = getattr(args, "output", None)
            outputs = report.pop("outputs", [given] if given else [])
            out: dict[str, object] = {"command": command, "outputs": [str(p) for p in outputs], **report}
            out["seconds"] = round(float(seconds), 3)
            print(dumps(out), flush=True)

        after_outputs(emit)
        return status

    wrapped.__wrapped__ = run  # type: ignore[attr-defined]
    wrapped.__doc__ = run.__doc__
    return wrapped


def dumps(obj) -> str:
    """``obj`` as one line of JSON (numpy scalars and arrays as numbers and lists)."""

    def default(o):
        if hasattr(o, "tolist"):
            return o.tolist()
        raise TypeError(type(o).__name__)

    return json.dumps(obj, default=default)
