"""The texture kind in the registry: transfer per texel of a UV atlas (docs/texture-space.md)."""

from __future__ import annotations

from ..base import BakeKind
from ..common.suffix import by_suffix
from .glb import is_texture_bake_file, load_texture_bake, save_texture_glb
from .model import TextureBake, save_texture_npz, texture_summary


def save(path, bake: TextureBake) -> None:
    by_suffix(path, save_texture_npz, save_texture_glb)(path, bake)


def describe(path, bake: TextureBake) -> dict:
    return {"file": str(path), **texture_summary(bake)}


KIND = BakeKind(
    name="texture",
    label="texture bake",
    model=TextureBake,
    sniff=is_texture_bake_file,
    load=load_texture_bake,
    save=save,
    describe=describe,
    capabilities=frozenset({"relight", "render", "view", "texture"}),
    doc="docs/texture-space.md",
)
