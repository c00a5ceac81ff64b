"""The CPCA sets of a compressed glossy wavelet bake in its .npz: ``compression`` ("cpca"), ``cpca_sets`` R and,
per row set r, ``k{r}_cpca_labels`` (V,), ``k{r}_cpca_weights`` (V, M), ``k{r}_cpca_means`` (C, 6 N^2),
``k{r}_cpca_bases`` (C, M, 6 N^2), ``k{r}_cpca_bits``, ``k{r}_cpca_shape`` (1, 6 N^2) and, quantised, the
scales (``weight_scale`` (C, M), ``mean_scale`` (C,), ``basis_scale`` (C,)), as an SH CPCA bake's ``cpca_*``
(kinds/common/cpca_blocks.py).  Every header is checked before its data is read."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...compress.cpca import CompressedTransfer
from ...errors import InputError
from ...io.npz import NpzReader
from ..common.cpca_blocks import cpca_arrays, cpca_from_arrays


def compressed_members(cts: tuple[CompressedTransfer, ...]) -> dict:
    """The .npz members of R compressed row sets (module docstring)."""
    out: dict = {"compression": np.array("cpca"), "cpca_sets": np.array(len(cts))}
    for r, ct in enumerate(cts):
        for name, a in cpca_arrays(ct).items():
            if name.startswith("cpca_"):
                out[f"k{r}_{name}"] = a
    return out


def read_compressed(z: NpzReader, p: Path, sets: int, v: int, cells: int) -> tuple[CompressedTransfer, ...]:
    """The R = ``sets`` compressed row sets of ``v`` vertices x ``cells`` coefficients; InputError naming ``p``."""
    if z.read_scalar("compression", "U", "a text") != "cpca":
        raise InputError(p, "compression: only 'cpca' is known")
    if z.read_scalar("cpca_sets", "iu", "an integer") != sets:
        raise InputError(p, f"cpca_sets: expected {sets} (one per row of a vertex)")
    out = []
    for r in range(sets):
        key = f"k{r}_cpca_"
        for name in ("labels", "weights", "means", "bases", "bits", "shape"):
            if key + name not in z:
                raise InputError(p, f"compressed bake is missing {key + name!r}")
        shape, _ = z.header(key + "weights")
        m = shape[1] if len(shape) == 2 else -1
        c_shape, _ = z.header(key + "means")
        c = c_shape[0] if len(c_shape) == 2 else -1
        want = {"labels": (v,), "weights": (v, m), "means": (c, cells), "bases": (c, m, cells), "shape": (2,)}
        want.update(weight_scale=(c, m), mean_scale=(c,), basis_scale=(c,))
        if m < 0 or not 1 <= c <= v or m > cells:
            raise InputError(p, f"{key}weights {shape} / means {c_shape}: expected ({v}, M) and (C, {cells})")
        d: dict = {}
        for name, sh in want.items():
            if key + name not in z:
                continue
            got, dt = z.header(key + name)
            integers = name in ("labels", "shape")
            if tuple(got) != sh or dt.kind not in ("iu" if integers else "iuf"):
                want_type = "integers" if integers else "numbers"
                raise InputError(p, f"{key + name!r} has shape {got} of {dt}, expected {sh} of {want_type}")
            d["cpca_" + name] = z.read(key + name)
        d["cpca_bits"] = z.read_scalar(key + "bits", "iu", "an integer")
        if tuple(int(x) for x in d["cpca_shape"]) != (1, cells):
            raise InputError(p, f"{key}shape: expected (1, {cells})")
        out.append(cpca_from_arrays(d, p))
    return tuple(out)
