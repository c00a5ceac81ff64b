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
import re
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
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
