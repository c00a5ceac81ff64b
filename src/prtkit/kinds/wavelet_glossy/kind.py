"""The glossy wavelet kind in the registry: separable BRDF x Haar wavelets on the cube (Liu et al. 2004;
docs/wavelet.md, "Glossy wavelet bakes").  Derived from ``wavelet``: its sparse rows, checks and light."""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError, PrtkitError
from ..base import BakeKind
from ..common.members import npz_basis
from .files import load_wavelet_glossy_npz, save_wavelet_glossy_npz
from .model import BASIS_WAVELET_GLOSSY, WaveletGlossyBake, wavelet_glossy_summary
from .relight import relight


def sniff(path: Path) -> bool:
    """Whether ``path`` is an .npz declaring basis ``wavelet_glossy``; False if unreadable."""
    try:
        return path.suffix.lower() == ".npz" and npz_basis(path) == BASIS_WAVELET_GLOSSY
    except (PrtkitError, OSError, ValueError):
        return False


def load(path) -> WaveletGlossyBake:
    p = Path(path)
    if p.suffix.lower() != ".npz":
        raise InputError(p, "a glossy wavelet bake is an .npz")
    return load_wavelet_glossy_npz(p)


def describe(path, bake: WaveletGlossyBake) -> dict:
    return {
        "file": str(path),
        "kind": "PRT bake",
        "vertices": bake.n_vertices,
        "faces": int(bake.faces.shape[0]),
        **wavelet_glossy_summary(bake),
        **{k: v for k, v in bake.meta.items() if k not in ("basis", "cube_size", "bits")},
    }


KIND = BakeKind(
    name="wavelet_glossy",
    label="glossy wavelet bake",
    model=WaveletGlossyBake,
    sniff=sniff,
    load=load,
    save=save_wavelet_glossy_npz,
    describe=describe,
    relight=relight,
    capabilities=frozenset({"relight", "render", "compress"}),
    derived_from="wavelet",
    doc="docs/wavelet.md",
)
