"""File input/output: atomic writes, images, meshes, bake files."""

from .atomic import atomic_path, atomic_write_bytes

__all__ = ["atomic_path", "atomic_write_bytes"]
