"""The texture kind in the registry: transfer per texel of a UV atlas (docs/texture-space.md)."""

from __future__ import annotations

from ..base import BakeKind
from ..common.suffix import by_suffix
from .glb import is_texture_bake_file, load_texture_bake, save_texture_glb
from .model import TextureBake, save_texture_npz, texture_summary


def save(path, bake: TextureBake) -> None:
    """Write a texture bake as .npz or .glb (by suffix), atomically.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.texture.model import BakeOptions, bake_texture_mesh, load_texture_npz
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(f"{d}/t.npz", b)
    ...     back = load_texture_npz(f"{d}/t.npz")
    >>> bool(np.array_equal(back.transfer, b.transfer)), back.texture_size
    (True, (16, 16))
    """
    by_suffix(path, save_texture_npz, save_texture_glb)(path, bake)


def describe(path, bake: TextureBake) -> dict:
    """What ``prtkit info`` prints for a texture bake: its file, texture size, texels, coverage and ``meta``.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.texture.model import BakeOptions, bake_texture_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> d = describe("t.npz", bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2)))
    >>> d["file"], d["texture_size"], d["texels"] > 0, d["mode"], d["rays"]
    ('t.npz', [16, 16], True, 'unshadowed', 0)
    """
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
