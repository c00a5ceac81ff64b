"""Scale: many meshes in one process (:func:`bake_batch`), a large diffuse bake in vertex blocks with a
checkpoint to resume (:func:`bake_streamed`), on threads or on Dask (:class:`DaskRunner`); docs/scale.md.

These ask a bake kind what it can do (``prtkit.kinds.kind_named(...).capabilities``), never its type.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .batch import BATCH_FORMATS, BatchResult, bake_batch, batch_outputs
    from .distributed import DaskRunner
    from .stream import STREAM_BYTES, StreamResult, bake_streamed, should_stream

__all__ = [
    "BATCH_FORMATS",
    "BatchResult",
    "DaskRunner",
    "STREAM_BYTES",
    "StreamResult",
    "bake_batch",
    "bake_streamed",
    "batch_outputs",
    "should_stream",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "batch": "BATCH_FORMATS BatchResult bake_batch batch_outputs",
        "distributed": "DaskRunner",
        "stream": "STREAM_BYTES StreamResult bake_streamed should_stream",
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
