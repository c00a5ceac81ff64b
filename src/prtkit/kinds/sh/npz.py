"""The .npz bake file (docs/format-bake.md): numpy arrays, no pickles, byte-for-byte deterministic."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.npz import NpzReader, deterministic_npz
from ..common.cpca_blocks import cpca_arrays, cpca_from_arrays, decompress_checked
from ..common.members import WAVELET_ONLY, read_mesh, read_meta, read_numeric, refuse_foreign, require
from ..common.meta import FORMAT, VERSION
from .model import Bake, validate


def save_npz(path, bake: Bake) -> None:
    """Write ``bake`` as .npz, atomically (a compressed bake keeps only its CPCA form).

    Examples
    --------
    The same bake gives the same bytes.

    >>> import tempfile
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_npz(Path(d) / "a.npz", b)
    ...     save_npz(Path(d) / "b.npz", b)
    ...     (Path(d) / "a.npz").read_bytes() == (Path(d) / "b.npz").read_bytes()
    True
    """
    validate(bake, path)
    data = deterministic_npz(npz_members(bake))
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


class Cast:
    """``array`` as ``dtype``, converted only when read slice by slice (``cast[a:b]``): a member of
    :func:`npz_members` (``lazy=True``) whose whole converted copy is never held.

    Examples
    --------
    >>> c = Cast(np.arange(6.0).reshape(3, 2), np.float32)
    >>> c[1:].dtype, c[1:].tolist(), c.nbytes
    (dtype('float32'), [[2.0, 3.0], [4.0, 5.0]], 24)
    """

    def __init__(self, array: np.ndarray, dtype):
        self.array, self.dtype = array, np.dtype(dtype)
        self.shape, self.ndim = array.shape, array.ndim
        self.nbytes = int(np.prod(self.shape)) * self.dtype.itemsize

    def __getitem__(self, key) -> np.ndarray:
        return np.asarray(self.array[key]).astype(self.dtype)

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        return self.array.astype(dtype or self.dtype)


def npz_members(bake: Bake, lazy: bool = False) -> dict[str, Any]:
    """The arrays of ``bake``'s .npz, by member name, in file order (float32 sets are not copied).

    lazy : the mesh members (float32 positions and normals, uint32 faces) as :class:`Cast`, converted
    slice by slice by a streaming writer, instead of whole copies (0.5 GB for 10M vertices).

    Examples
    --------
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> m = npz_members(b)
    >>> list(m)[:6], m["faces"].dtype, m["transfer"].dtype
    (['format', 'version', 'convention', 'positions', 'normals', 'faces'], dtype('uint32'), dtype('float32'))
    """
    cast = Cast if lazy else (lambda a, t: a.astype(t))
    arrays = {
        "format": np.array(FORMAT),
        "version": np.array(VERSION),
        "convention": np.array(bake.convention),
        "positions": cast(bake.positions, np.float32),
        "normals": cast(bake.normals, np.float32),
        "faces": cast(bake.faces, np.uint32),
        "transfer": np.asarray(bake.transfer, dtype=np.float32),
        "order": np.array(bake.order),
        "mode": np.array(bake.mode),
        "meta": np.array(json.dumps(bake.meta, sort_keys=True)),
    }
    for key in ("bounces", "rays", "seed"):
        if key in bake.meta:
            arrays[key] = np.array(bake.meta[key])
    if bake.compressed is not None:
        del arrays["transfer"]
        arrays.update(cpca_arrays(bake.compressed))
    else:
        for name, t in bake.sets.items():
            if name != bake.mode:
                arrays[f"transfer_{name}"] = np.asarray(t, dtype=np.float32)
    return arrays


def load_npz(path) -> Bake:
    """Read an .npz bake; InputError naming the file when it is not a valid one.

    Only the members a bake uses are read (:class:`prtkit.io.npz.NpzReader`:
    each one's header is checked against the zip entry and the limits first),
    so other members, however large, are never decompressed.  Scalars
    (``order``, ``mode``, ``meta`` ...) must be 0-d arrays of the right kind,
    ``meta`` a JSON object of at most ``json_bytes`` (docs/limits.md), and
    every transfer set's header must fit the mesh before it is read.

    Examples
    --------
    >>> import tempfile
    >>> t = np.arange(12, dtype=np.float32).reshape(3, 1, 4)
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "shadowed", meta={"rays": 8})
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_npz(Path(d) / "tri.npz", b)
    ...     back = load_npz(Path(d) / "tri.npz")
    >>> bool(np.array_equal(back.transfer, t)), back.mode, back.meta["rays"]
    (True, 'shadowed', 8)
    """
    p = Path(path)
    with NpzReader(p) as z:
        require(z, p, [k for k in _REQUIRED if not (k == "transfer" and "cpca_labels" in z)], "bake")
        refuse_foreign(z, p, WAVELET_ONLY, "wavelet bake")
        order = z.read_scalar("order", "iu", "an integer")
        mode = z.read_scalar("mode", "U", "a text")
        convention = z.read_scalar("convention", "U", "a text") if "convention" in z else "unknown"
        meta = read_meta(z, p)
        for key in ("bounces", "rays", "seed"):
            if key in z:
                meta.setdefault(key, int(z.read_scalar(key, "iu", "an integer")))
        positions, normals, faces, v = read_mesh(z, p)
        compressed = None
        if "cpca_labels" in z:
            compressed = _read_cpca(z, p, v)
            transfer = decompress_checked(compressed, p)
        else:
            transfer = read_numeric(z, "transfer", "fiu", p, rows=v)
        sets = {}
        for name in z.names:
            if name.startswith("transfer_"):
                sets[name[len("transfer_") :]] = read_numeric(z, name, "fiu", p, rows=v, like=transfer.shape)
    sets[mode] = transfer
    bake = Bake(
        positions.astype(np.float64),
        normals.astype(np.float64),
        faces.astype(np.int64),
        transfer.astype(np.float32),
        int(order),
        mode,
        sets,
        meta,
        convention,
        compressed,
    )
    return validate(bake, p)


_REQUIRED = ("positions", "normals", "faces", "transfer", "order", "mode")
_CPCA_MEMBERS = ("labels", "weights", "means", "bases", "weight_scale", "mean_scale", "basis_scale")


def _read_cpca(z: NpzReader, p: Path, v: int):
    """The CPCA members, checked against the mesh and the limits before the transfer is decompressed."""
    d = {"cpca_bits": z.read_scalar("cpca_bits", "iu", "an integer")} if "cpca_bits" in z else {}
    if "cpca_shape" in z:
        shape, dtype = z.header("cpca_shape")
        if len(shape) != 1 or not 1 <= shape[0] <= 3 or dtype.kind not in "iu":
            raise InputError(p, f"'cpca_shape' must be 1 to 3 integers, got shape {shape} of {dtype}")
        d["cpca_shape"] = z.read("cpca_shape")
    for f in _CPCA_MEMBERS:
        if f"cpca_{f}" in z:
            d[f"cpca_{f}"] = read_numeric(z, f"cpca_{f}", "iu" if f == "labels" else "fiu", p)
    ct = cpca_from_arrays(d, p)
    if ct.n_vertices != v:
        raise InputError(p, f"compressed transfer has {ct.n_vertices} vertices, the mesh {v}")
    return ct
