"""The SH kind in the registry: per-vertex SH transfer (diffuse vectors, glossy matrices, CPCA-compressed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ..base import BakeKind, refuse_params
from .files import load_sh_bake, save_sh_bake
from .model import Bake
from .relight import relight_bake, relight_glossy_bake, resolve_light


def describe(path, bake: Bake) -> dict:
    """What ``prtkit info`` prints for an SH bake: sizes, order, mode, the transfer's mean DC or trace, CPCA."""
    t = bake.transfer
    glossy = t.ndim != 3
    d = {
        "file": str(path),
        "kind": "PRT bake",
        "variant": ("glossy" if glossy else "diffuse") + (", CPCA" if bake.compressed is not None else ""),
        "vertices": bake.n_vertices,
        "faces": int(bake.faces.shape[0]),
        "order": bake.order,
        "coefficients": bake.order**2,
        "channels": bake.channels,
        "mode": bake.mode,
        "sets": {k: list(v.shape) for k, v in bake.sets.items()},
        "convention": bake.convention,
        "transfer_bytes": int(sum(v.nbytes for v in bake.sets.values())),
    }
    if glossy:
        d["transfer"] = "matrices (order**2 x order**2 per channel)"
        d["mean_trace"] = float(np.trace(t, axis1=2, axis2=3).mean())
    else:
        d["mean_dc"] = float(t[:, :, 0].mean())
    d.update(bake.meta)
    if bake.compressed is not None:
        d["compressed_bytes"] = bake.compressed.nbytes()
        d["compression_ratio"] = round(t.astype(np.float32).nbytes / bake.compressed.nbytes(), 2)
    return d


def relight(bake: Bake, light, *, rotate=None, eye=None, set_name=None, terms=None, weighting=None) -> np.ndarray:
    """Exit radiance (V, 3) of an SH bake under ``light`` (a light JSON of its order or an environment map, turned
    by ``rotate``), toward ``eye`` for a glossy bake, from transfer set ``set_name`` (default: its mode)."""
    refuse_params("SH bake", "wavelet bakes", terms=terms, weighting=weighting)
    if bake.glossy and eye is None:
        raise ParameterError("eye", "a glossy bake is view-dependent; give the eye point")
    L = resolve_light(light, bake.order, rotate)
    return relight_glossy_bake(bake, L, eye, set_name) if bake.glossy else relight_bake(bake, L, set_name)


def _sniff(path: Path) -> bool:
    # The last kind of the registry's order: any .npz or .glb the others did not claim (its reader says
    # "not a prtkit bake" for a plain glTF binary).
    return path.suffix.lower() in (".npz", ".glb")


KIND = BakeKind(
    name="sh",
    label="SH bake",
    model=Bake,
    sniff=_sniff,
    load=load_sh_bake,
    save=save_sh_bake,
    describe=describe,
    relight=relight,
    capabilities=frozenset({"relight", "render", "view", "compress", "ldprt", "stream", "resume", "distributed"}),
    doc="docs/format-bake.md",
)
