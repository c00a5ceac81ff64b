"""Generic files: atomic writes, images, glTF binary data, deterministic .npz, VEC4 packing, animations.

Nothing here knows what a bake is (that is :mod:`prtkit.kinds`).
"""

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
