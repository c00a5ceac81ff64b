"""The glossy wavelet kind in the registry: separable BRDF x Haar wavelets on the cube (Liu et al. 2004;
docs/wavelet.md, "Glossy wavelet bakes").  Derived from ``wavelet``: its sparse rows, checks and light."""

from __future__ import annotations

from pathlib import Path

from ...errors import PrtkitError
from ..base import BakeKind
from ..common.members import npz_basis
from ..common.suffix import by_suffix
from .files import load_wavelet_glossy_npz, save_wavelet_glossy_npz
from .glb import is_wavelet_glossy_glb, load_wavelet_glossy_glb, save_wavelet_glossy_glb
from .model import BASIS_WAVELET_GLOSSY, WaveletGlossyBake, wavelet_glossy_summary
from .relight import relight


def sniff(path: Path) -> bool:
    """Whether ``path`` declares a glossy wavelet bake (an .npz's ``basis``, a .glb's extras); False if unreadable."""
    try:
        if path.suffix.lower() == ".npz":
            return npz_basis(path) == BASIS_WAVELET_GLOSSY
        return path.suffix.lower() == ".glb" and is_wavelet_glossy_glb(path)
    except (PrtkitError, OSError, ValueError):
        return False  # unreadable: the SH reader, last in the order, says why


def load(path) -> WaveletGlossyBake:
    """Read a glossy wavelet bake (.npz or .glb, by suffix); InputError naming the file otherwise."""
    return by_suffix(path, load_wavelet_glossy_npz, load_wavelet_glossy_glb)(path)


def save(path, bake: WaveletGlossyBake) -> None:
    """Write a glossy wavelet bake as .npz or .glb (by suffix; a compressed bake as .npz only), atomically."""
    by_suffix(path, save_wavelet_glossy_npz, save_wavelet_glossy_glb)(path, bake)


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
    save=save,
    describe=describe,
    relight=relight,
    capabilities=frozenset({"relight", "render", "view", "compress"}),
    derived_from="wavelet",
    doc="docs/wavelet.md",
)
