"""Generic files: atomic writes, images, glTF binary data, deterministic .npz, VEC4 packing, animations.

Nothing here knows what a bake is (that is :mod:`prtkit.kinds`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .atomic import atomic_path, atomic_write_bytes, check_output, check_outputs, check_writable
    from .npz import NpzReader, deterministic_npz

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "check_output",
    "check_outputs",
    "check_writable",
    "deterministic_npz",
    "NpzReader",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "atomic": "atomic_path atomic_write_bytes check_output check_outputs check_writable",
        "npz": "NpzReader deterministic_npz",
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
