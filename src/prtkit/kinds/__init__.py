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

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "base": "CAPABILITIES BakeKind",
            "registry": (
                "KINDS describe kind_for kind_named kind_of kinds_that light_kind load_any load_any_bake "
                "load_as load_bake save_bake"
            ),
        },
        __all__,
    )
