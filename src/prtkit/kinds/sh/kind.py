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
    """What ``prtkit info`` prints for an SH bake: sizes, order, mode, the transfer's mean DC or trace, CPCA.

    Examples
    --------
    >>> from prtkit.kinds.sh.model import Bake
    >>> tri, f = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), f, np.full((3, 1, 4), 0.5), 2, "unshadowed")
    >>> d = describe("tri.npz", b)
    >>> d["variant"], d["vertices"], d["coefficients"], d["mean_dc"]
    ('diffuse', 3, 4, 0.5)
    """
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
    by ``rotate``), toward ``eye`` for a glossy bake, from transfer set ``set_name`` (default: its mode).

    Examples
    --------
    A transfer of DC 1 / (2 sqrt(pi)) under a constant light of radiance 1 (DC 2 sqrt(pi)) gives exit radiance 1.

    >>> import tempfile
    >>> from prtkit.lights import constant, save_light
    >>> from prtkit.kinds.sh.model import Bake
    >>> t = np.zeros((3, 1, 4)); t[:, :, 0] = 0.5 / np.sqrt(np.pi)
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_light(Path(d) / "white.json", constant(1.0, order=2))
    ...     rgb = relight(b, Path(d) / "white.json")
    >>> rgb.shape, bool(np.allclose(rgb, 1.0))
    ((3, 3), True)
    >>> relight(b, "white.json", terms=64)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: terms: applies to wavelet bakes only (this is an SH bake)
    """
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
