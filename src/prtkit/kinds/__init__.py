"""Bake kinds, each a room of its own, behind one registry (docs/architecture.md, "Bake kinds").

* :mod:`.registry` -- :data:`KINDS` in one sniffing order; :func:`kind_of`, :func:`load_any`, :func:`load_as`,
  :func:`save_bake`, :func:`load_bake` (SH only), :func:`describe`.
* :mod:`.base` -- :class:`BakeKind`: name, label, model, sniff, load, save, describe, capabilities.
* :mod:`.common` -- what every kind shares (format names, the mesh members of a ``.npz``, CPCA blocks).
* :mod:`.sh`, :mod:`.wavelet`, :mod:`.texture`, :mod:`.ldprt`, :mod:`.dynamic`, :mod:`.probes`,
  :mod:`.wavelet_glossy` -- the kinds: model, options, files, bake and relight of each.

Examples
--------
>>> from prtkit.kinds import KINDS
>>> sorted(k.name for k in KINDS if k.can("relight"))
['ldprt', 'probes', 'sh', 'texture', 'wavelet', 'wavelet_glossy']
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .base import CAPABILITIES, BakeKind
    from .registry import (
        KINDS,
        describe,
        kind_for,
        kind_named,
        kind_of,
        kinds_that,
        light_kind,
        load_any,
        load_any_bake,
        load_as,
        load_bake,
        save_bake,
    )

__all__ = [
    "CAPABILITIES",
    "KINDS",
    "BakeKind",
    "describe",
    "kind_for",
    "kind_named",
    "kind_of",
    "kinds_that",
    "light_kind",
    "load_any",
    "load_any_bake",
    "load_as",
    "load_bake",
    "save_bake",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "base": "CAPABILITIES BakeKind",
        "registry": (
            "KINDS describe kind_for kind_named kind_of kinds_that light_kind load_any load_any_bake "
            "load_as load_bake save_bake"
        ),
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
