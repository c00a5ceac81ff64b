"""Picking a writer or reader by a bake file's suffix (.npz or .glb), with one error for any other suffix."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ...errors import PrtkitError
from .meta import BAKE_SUFFIXES


def by_suffix(path, npz: Callable[..., Any], glb: Callable[..., Any]) -> Callable[..., Any]:
    """``npz`` or ``glb`` for ``path``'s suffix; PrtkitError naming the file for another suffix.

    >>> by_suffix("a.GLB", "n", "g")
    'g'
    """
    suffix = Path(path).suffix.lower()
    if suffix not in BAKE_SUFFIXES:
        raise PrtkitError(f"{path}: unknown bake format {suffix!r} (use .npz or .glb)")
    return npz if suffix == ".npz" else glb
