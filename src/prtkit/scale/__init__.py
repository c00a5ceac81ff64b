"""Scale: many meshes in one process (:func:`bake_batch`), a large diffuse bake in vertex blocks with a
checkpoint to resume (:func:`bake_streamed`), on threads or on Dask (:class:`DaskRunner`); docs/scale.md.

These ask a bake kind what it can do (``prtkit.kinds.kind_named(...).capabilities``), never its type.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "batch": "BATCH_FORMATS BatchResult bake_batch batch_outputs",
            "distributed": "DaskRunner",
            "stream": "STREAM_BYTES StreamResult bake_streamed should_stream",
        },
        __all__,
    )
