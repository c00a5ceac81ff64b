"""Reading and writing an SH bake by suffix (.npz or .glb; docs/format-bake.md)."""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError, PrtkitError
from ..common.members import npz_basis
from ..common.meta import BASIS_SH
from ..common.suffix import by_suffix
from .glb import load_glb, save_glb
from .model import Bake
from .npz import load_npz, save_npz


def save_sh_bake(path, bake: Bake, *, glb_bits: int | str = "auto") -> None:
    """Write an SH ``bake`` as .npz or .glb (by suffix), atomically.

    ``glb_bits``: the .glb's dense transfer as float32 (32) or 16/8-bit integers (:func:`save_glb`).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_sh_bake(Path(d) / "tri.glb", b, glb_bits=16)
    ...     try:
    ...         save_sh_bake(Path(d) / "tri.npz", b, glb_bits=16)
    ...     except PrtkitError as exc:
    ...         print(str(exc).endswith("tri.npz: transfer bits 16 apply to .glb bakes only"))
    True
    """
    if glb_bits != "auto" and Path(path).suffix.lower() != ".glb":
        raise PrtkitError(f"{path}: transfer bits {glb_bits} apply to .glb bakes only")
    writer = by_suffix(path, save_npz, save_glb)
    if writer is save_glb:
        save_glb(path, bake, transfer_bits=glb_bits)
    else:
        save_npz(path, bake)


def load_sh_bake(path) -> Bake:
    """Read an SH bake (.npz or .glb) of :func:`save_sh_bake`; one-line InputError naming the file otherwise.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> t = np.arange(12, dtype=np.float32).reshape(3, 1, 4)
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_sh_bake(Path(d) / "tri.npz", b)
    ...     back = load_sh_bake(Path(d) / "tri.npz")
    ...     try:
    ...         load_sh_bake(Path(d) / "tri.obj")
    ...     except InputError as exc:
    ...         print(str(exc).endswith("tri.obj: unknown bake format '.obj' (expected .npz or .glb)"))
    True
    >>> np.array_equal(back.transfer, t), back.order
    (True, 2)
    """
    p = Path(path)
    if p.suffix.lower() not in (".npz", ".glb"):
        raise InputError(p, f"unknown bake format {p.suffix.lower()!r} (expected .npz or .glb)")
    if p.suffix.lower() == ".npz":
        basis = npz_basis(p)
        if basis != BASIS_SH:  # the registry asked every kind first: no kind of this prtkit reads it
            raise InputError(p, f"unknown basis {basis!r} (expected sh or wavelet)")
        return load_npz(p)
    return load_glb(p)
