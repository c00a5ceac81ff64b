"""Generic files: atomic writes, images, glTF binary data, deterministic .npz, VEC4 packing, animations.

Nothing here knows what a bake is (that is :mod:`prtkit.kinds`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "atomic": "atomic_path atomic_write_bytes check_output check_outputs check_writable",
            "npz": "NpzReader deterministic_npz",
        },
        __all__,
    )
