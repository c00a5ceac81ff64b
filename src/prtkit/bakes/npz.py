"""The .npz bake file (docs/format-bake.md): numpy arrays, no pickles, byte-for-byte deterministic."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_path
from ..io.npz import deterministic_npz
from .cpca_blocks import cpca_arrays, cpca_from_arrays
from .model import FORMAT, VERSION, Bake, validate


def save_npz(path, bake: Bake) -> None:
    """Write ``bake`` as .npz, atomically (a compressed bake keeps only its CPCA form)."""
    validate(bake, path)
    arrays = {
        "format": np.array(FORMAT),
        "version": np.array(VERSION),
        "convention": np.array(bake.convention),
        "positions": bake.positions.astype(np.float32),
        "normals": bake.normals.astype(np.float32),
        "faces": bake.faces.astype(np.uint32),
        "transfer": bake.transfer.astype(np.float32),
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
                arrays[f"transfer_{name}"] = t.astype(np.float32)
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def load_npz(path) -> Bake:
    """Read an .npz bake; InputError naming the file when it is not a valid one."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(p, f"cannot read bake file ({type(exc).__name__})") from None
    compressed = None
    if "cpca_labels" in d:
        compressed = cpca_from_arrays(d, p)
        d["transfer"] = compressed.decompress()
    missing = [k for k in ("positions", "normals", "faces", "transfer", "order", "mode") if k not in d]
    if missing:
        raise InputError(p, f"not a prtkit bake: missing {', '.join(missing)}")
    try:
        meta = json.loads(str(d["meta"])) if "meta" in d else {}
    except json.JSONDecodeError:
        raise InputError(p, "metadata is not valid JSON") from None
    for key in ("bounces", "rays", "seed"):
        if key in d:
            meta.setdefault(key, int(d[key]))
    mode = str(d["mode"])
    sets = {k[len("transfer_") :]: d[k] for k in d if k.startswith("transfer_")}
    sets[mode] = d["transfer"]
    bake = Bake(
        d["positions"].astype(np.float64),
        d["normals"].astype(np.float64),
        d["faces"].astype(np.int64),
        d["transfer"].astype(np.float32),
        int(d["order"]),
        mode,
        sets,
        meta,
        str(d["convention"]) if "convention" in d else "unknown",
        compressed,
    )
    if compressed is not None and compressed.n_vertices != bake.n_vertices:
        raise InputError(p, f"compressed transfer has {compressed.n_vertices} vertices, the mesh {bake.n_vertices}")
    return validate(bake, p)
