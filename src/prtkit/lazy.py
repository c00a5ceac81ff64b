"""Lazy package namespaces (PEP 562): a package's public names, each loaded from its submodule on first use.

Importing a package then costs nothing numerical, so ``prtkit --help`` builds its parsers from packages that
also hold numpy code (issue 30).  A package states its names twice, on purpose: in an ``if TYPE_CHECKING:``
block of imports (what mypy and IDEs read) and in the table given here (what runs);
``tests/test_public_names.py`` checks that the two agree.

Example
-------
>>> import sys, types
>>> pkg = types.ModuleType("demo_pkg")
>>> sys.modules["demo_pkg"] = pkg
>>> sys.modules["demo_pkg.util"] = util = types.ModuleType("demo_pkg.util")
>>> util.answer = 42
>>> pkg.__getattr__, pkg.__dir__ = lazy_names("demo_pkg", {"util": "answer"}, ["answer"])
>>> pkg.answer, "answer" in dir(pkg)
(42, True)
>>> pkg.nothing
Traceback (most recent call last):
...
AttributeError: module 'demo_pkg' has no attribute 'nothing'
>>> del sys.modules["demo_pkg"], sys.modules["demo_pkg.util"]
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable, Iterable, Mapping
from importlib import import_module


def lazy_names(
    package: str,
    sources: Mapping[str, str],
    public: Iterable[str],
    shadowed: Iterable[str] = (),
    renamed: Mapping[str, str] | None = None,
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package named ``package`` (already in ``sys.modules``).

    sources : submodule -> its public names, space-separated; public : the package's ``__all__``;
    shadowed : public names that are also submodules' names (``prtkit.sh.product``): they stay the
    function even after the submodule is imported, as an eager ``from .product import product`` left them
    (the import system sets a loaded submodule on its package; the package's class is swapped to undo it);
    renamed : public name -> its name in the submodule, where the two differ (``from .x import A as B``).
    A name is looked up once and then kept in the package's namespace.
    """
    table = {name: module for module, names in sources.items() for name in names.split()}
    listed = frozenset(public)
    original = dict(renamed or {})
    pkg = sys.modules[package]

    def __getattr__(name: str) -> object:
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f"{package}.{table[name]}"), original.get(name, name))
        setattr(pkg, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(pkg), *listed})

    hidden = frozenset(shadowed)
    if hidden:

        class _Package(types.ModuleType):
            def __setattr__(self, name: str, value: object) -> None:
                if name in hidden and isinstance(value, types.ModuleType):
                    value = getattr(value, name)
                super().__setattr__(name, value)

        pkg.__class__ = _Package
    return __getattr__, __dir__


__all__ = ["lazy_names"]
