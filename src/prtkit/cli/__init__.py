"""The ``prtkit`` command: a thin layer over the library API.

Each subcommand lives in a module ``prtkit.cli.cmd_<name>`` that defines
``register(subparsers)``; the parser gathers them all.  Every user-facing
failure (:class:`prtkit.errors.PrtkitError`, ``ValueError`` from argument
checks, ``OSError`` from files) is printed as one line ``prtkit: error: ...``
and exits with status 2 (1 for Ctrl-C, 130 as is customary).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from .. import __version__
from ..errors import PrtkitError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prtkit",
        description="Precomputed Radiance Transfer toolkit: bake, light, relight, render, compress.",
    )
    parser.add_argument("--version", action="version", version=f"prtkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name.startswith("cmd_")):
        importlib.import_module(f"{__name__}.{mod}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("prtkit: interrupted", file=sys.stderr)
        return 130
    except (PrtkitError, ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
            msg = f"{exc.filename}: {exc.strerror or msg}"
        print(f"prtkit: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
