"""Reading and writing bakes by file suffix (.npz or .glb)."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError, PrtkitError
from .glb import load_glb, save_glb
from .model import Bake
from .npz import load_npz, save_npz


def save_bake(path, bake: Bake) -> None:
    """Write ``bake`` as .npz or .glb (by suffix), atomically."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        save_npz(path, bake)
    elif suffix == ".glb":
        save_glb(path, bake)
    else:
        raise PrtkitError(f"{path}: unknown bake format {suffix!r} (use .npz or .glb)")


def load_bake(path) -> Bake:
    """Read a bake written by :func:`save_bake`; InputError naming the file otherwise."""
    p = Path(path)
    if not p.exists():
        raise InputError(p, "no such file")
    if not p.is_file():
        raise InputError(p, "is not a regular file")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return load_npz(p)
    if suffix == ".glb":
        return load_glb(p)
    raise InputError(p, f"unknown bake format {suffix!r} (expected .npz or .glb)")
