"""Texture-space bakes: diffuse transfer per texel of a UV atlas (docs/texture-space.md, docs/format-bake.md).

A :class:`TextureBake` is a separate type from the per-vertex
:class:`~prtkit.kinds.sh.Bake` (whose ``transfer`` has one row per vertex, which
every vertex consumer reads): it holds the mesh with its ``uvs``, the texture
size (W, H), the valid texels (column, row), their sample positions and
normals, and the transfer (N, C, order**2) of each valid texel.
:func:`transfer_image` gives the full (H, W, C, order**2) texture with its
gutters dilated ``padding`` rings, which the ``.glb`` and the renderer use.

The ``.npz`` members: ``format`` ("prtkit-texture-bake"), ``version``,
``basis`` ("sh"), ``convention``, ``positions``, ``normals``, ``faces``,
``uvs`` (V, 2), ``texture_size`` (2,) = (W, H), ``texel_index`` (N, 2) int32
(column, row), ``texel_positions`` (N, 3), ``texel_normals`` (N, 3),
``texel_buried`` (N,) bool, ``transfer`` (N, C, order**2) float32, ``order``,
``mode``, ``padding``, ``meta`` (JSON).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...geometry.atlas import check_texture_size, make_atlas
from ...geometry.mesh import Mesh
from ...geometry.texels import Texels, dilate, rasterize_texels
from ...io.atomic import atomic_path
from ...io.npz import NpzReader, deterministic_npz
from ...limits import check_limit
from ...relight import relight
from ...transfer import ORDER, BakeOptions
from ...transfer.texels import bake_texels, check_texture_bake_memory
from ..common.members import read_mesh, read_meta, read_numeric, require
from ..common.meta import CONVENTION

TEXTURE_FORMAT = "prtkit-texture-bake"
TEXTURE_VERSION = 1


@dataclass
class TextureBake:
    """A mesh with diffuse SH transfer per texel (see the module docstring for the shapes).

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2))
    >>> b.texture_size, b.transfer.shape[1:], b.n_texels == b.texel_index.shape[0]
    ((16, 16), (1, 4), True)
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    uvs: np.ndarray
    texture_size: tuple[int, int]
    texel_index: np.ndarray
    texel_positions: np.ndarray
    texel_normals: np.ndarray
    transfer: np.ndarray
    order: int
    mode: str
    padding: int = 4
    buried: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict, repr=False, compare=False)

    kind = "texture"

    @property
    def channels(self) -> int:
        return int(self.transfer.shape[1])

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_texels(self) -> int:
        return int(self.texel_index.shape[0])

    def transfer_set(self, name: str | None = None) -> np.ndarray:
        """The transfer (N, C, order**2); a texture bake holds only its baked ``mode``."""
        if name is not None and name != self.mode:
            raise InputError("bake", f"a texture bake holds only its {self.mode!r} transfer, not {name!r}")
        return self.transfer

    def flat_index(self) -> np.ndarray:
        """(N,) row-major texel numbers r * W + c."""
        return self.texel_index[:, 1].astype(np.int64) * self.texture_size[0] + self.texel_index[:, 0]


#: A texture over SPARSE_PIXELS pixels must have texels on at least 1/SPARSE_TEXELS of them
#: (xatlas fills 20 to 65 %): every consumer allocates W x H images, which a few texels must not claim.
SPARSE_TEXELS = 64
SPARSE_PIXELS = 2048 * 2048


def check_texture_claim(w: int, h: int, n: int | None, path) -> None:
    """Refuse a W x H texture over the limit ``image_pixels``, or, with ``n`` texels, one far larger than
    they fill (see :data:`SPARSE_TEXELS`; docs/limits.md); InputError naming ``path``.

    >>> check_texture_claim(4096, 4096, 100, "t.npz")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: t.npz: a texture of 4096 x 4096 for 100 texels: a texture over 2048 x 2048 needs ...
    """
    check_limit("image_pixels", w * h, f"texture of {w} x {h}", path)
    if n is not None and w * h > max(SPARSE_PIXELS, SPARSE_TEXELS * n):
        raise InputError(
            path,
            f"a texture of {w} x {h} for {n} texels: a texture over 2048 x 2048 needs texels on at least "
            f"1/{SPARSE_TEXELS} of its pixels ({-(-w * h // SPARSE_TEXELS):,}; a smaller texture holds these)",
        )


def validate_texture(b: TextureBake, path="bake") -> TextureBake:
    """Check shapes and ranges; InputError naming ``path``.

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> validate_texture(b, "t.npz") is b
    True
    """
    v = b.positions.shape[0] if b.positions.ndim == 2 else 0
    if b.positions.shape != (v, 3) or v == 0 or b.normals.shape != (v, 3) or b.uvs.shape != (v, 2):
        raise InputError(path, "positions, normals (V, 3) and uvs (V, 2) do not match")
    if b.faces.ndim != 2 or b.faces.shape[1] != 3 or (b.faces.size and (b.faces.min() < 0 or b.faces.max() >= v)):
        raise InputError(path, "faces must be (F, 3) indices into the vertices")
    try:
        w, h = (check_texture_size(int(s), "texture_size") for s in b.texture_size)
    except (TypeError, ValueError) as exc:
        raise InputError(path, str(exc)) from None
    n = b.texel_index.shape[0] if b.texel_index.ndim == 2 else -1
    if b.texel_index.shape != (n, 2) or n < 1:
        raise InputError(path, f"texel_index must be (N, 2) with N >= 1, got {b.texel_index.shape}")
    check_texture_claim(w, h, n, path)
    c, r = b.texel_index[:, 0], b.texel_index[:, 1]
    if c.min() < 0 or c.max() >= w or r.min() < 0 or r.max() >= h:
        raise InputError(path, f"texel_index: a texel lies outside the {w}x{h} texture")
    if len(np.unique(b.flat_index())) != n:
        raise InputError(path, "texel_index: a texel is listed twice")
    for name, a in (("texel_positions", b.texel_positions), ("texel_normals", b.texel_normals)):
        if a.shape != (n, 3):
            raise InputError(path, f"{name} must be ({n}, 3), got {a.shape}")
    n2 = b.order * b.order
    if (
        b.transfer.ndim != 3
        or b.transfer.shape[0] != n
        or b.transfer.shape[1] not in (1, 3)
        or b.transfer.shape[2] != n2
    ):
        raise InputError(path, f"transfer must be ({n}, 1|3, {n2}), got {b.transfer.shape}")
    for name, a in (("positions", b.positions), ("uvs", b.uvs), ("transfer", b.transfer)):
        if not np.all(np.isfinite(a)):
            raise InputError(path, f"{name} contain NaN or Inf")
    if not isinstance(b.meta, dict):
        raise InputError(path, "metadata must be a JSON object")
    return b


def bake_texture_mesh(
    mesh: Mesh,
    size: int,
    options: BakeOptions | None = None,
    *,
    atlas: str = "auto",
    padding: int = 4,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
) -> TextureBake:
    """Bake ``mesh`` into a ``size`` x ``size`` texture: atlas (``"auto"`` xatlas or ``"uv0"``), texels, transfer.

    Raises InputError naming ``source`` for a bad atlas (overlapping or missing
    UVs with ``uv0``, xatlas failing).  Timings are in ``bake.stats``.

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> b.texture_size, b.transfer.shape[1:], b.meta["atlas"]
    ((16, 16), (1, 4), 'auto')
    """
    opt = (options or BakeOptions()).check()
    where = source or mesh.name
    s = check_texture_size(size)
    check_texture_bake_memory(s, s, None, opt)  # before the atlas; bake_texels checks again with its texels
    at = make_atlas(mesh, size, atlas, padding, where)
    m = at.mesh
    assert m.uvs is not None  # make_atlas always sets them
    t0 = time.perf_counter()
    texels = rasterize_texels(m.positions, m.normals, m.faces, m.uvs, at.size)
    if texels.n == 0:
        raise InputError(where, "the atlas covers no texel")
    check_texture_claim(*at.size, texels.n, where)  # what the reader would refuse, before the bake
    raster_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = bake_texels(m, texels, opt, blockers=blockers, albedo=albedo)
    meta: dict = {
        "seed": opt.seed,
        "atlas": at.kind,
        "charts": at.charts,
        "albedo": "override" if albedo is not None else ("mesh colours" if mesh.albedo is not None else "1"),
        "bounces": opt.bounces if opt.mode == "interreflected" else 0,
        "rays": opt.rays if opt.mode != "unshadowed" else 0,
        "blockers": [Path(b).name for b in blocker_sources] if blocker_sources else [b.name for b in blockers],
    }
    if source is not None:
        meta["source"] = Path(source).name
    if opt.max_distance is not None:
        meta["max_distance"] = opt.max_distance
    bake = TextureBake(
        m.positions,
        m.normals,
        m.faces,
        m.uvs,
        at.size,
        texels.index,
        texels.positions,
        texels.normals,
        res.transfer,
        opt.order,
        opt.mode,
        padding,
        res.buried,
        meta,
    )
    bake.stats = {**res.stats, "atlas_seconds": at.seconds, "raster_seconds": raster_s}
    bake.stats["bake_seconds"] = time.perf_counter() - t0
    return bake


def texel_image(bake: TextureBake, values: np.ndarray, rings: int | None = None) -> np.ndarray:
    """Per-texel ``values`` (N, K) as an (H, W, K) float32 image, gutters dilated ``rings`` (default: padding).

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> texel_image(b, np.ones((b.n_texels, 2)), rings=0).sum(axis=(0, 1)).tolist() == [b.n_texels] * 2
    True
    """
    w, h = bake.texture_size
    k = int(np.prod(values.shape[1:]))
    check_limit("array_bytes", w * h * k * 4, f"texture image ({w}x{h}x{k})")
    img = np.zeros((h * w, k), np.float32)
    img[bake.flat_index()] = values.reshape(len(values), k)
    mask = np.zeros(h * w, bool)
    mask[bake.flat_index()] = True
    out, _ = dilate(img.reshape(h, w, k), mask.reshape(h, w), bake.padding if rings is None else rings)
    return out.astype(np.float32)


def transfer_image(bake: TextureBake) -> np.ndarray:
    """(H, W, C, order**2) float32: the transfer texture with its gutters dilated ``padding`` rings.

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> transfer_image(bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(order=2))).shape
    (16, 16, 1, 4)
    """
    w, h = bake.texture_size
    return texel_image(bake, bake.transfer).reshape(h, w, bake.channels, bake.order**2)


def relight_texture_bake(bake: TextureBake, light) -> np.ndarray:
    """Exit radiance (N, 3) float32 of every valid texel under SH light (order**2, 3) (T . L per channel).

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> L = np.outer([2 * np.sqrt(np.pi), 0, 0, 0], [1, 1, 1])  # constant radiance 1: a white furnace
    >>> bool(np.allclose(relight_texture_bake(b, L), 1.0))
    True
    """
    return relight(bake.transfer, light)


def lightmap(bake: TextureBake, radiance: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 lightmap of per-texel radiance (N, 3), gutters dilated ``padding`` rings.

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> lightmap(b, np.full((b.n_texels, 3), 0.5)).max(axis=(0, 1)).tolist()
    [0.5, 0.5, 0.5]
    """
    return texel_image(bake, np.asarray(radiance, np.float32))


def save_texture_npz(path, bake: TextureBake) -> None:
    """Write a texture bake as .npz, atomically and deterministically.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_texture_npz(Path(d) / "a.npz", b)
    ...     save_texture_npz(Path(d) / "b.npz", b)
    ...     (Path(d) / "a.npz").read_bytes() == (Path(d) / "b.npz").read_bytes(), is_texture_npz(Path(d) / "a.npz")
    (True, True)
    """
    validate_texture(bake, path)
    buried = np.zeros(bake.n_texels, bool) if bake.buried is None else bake.buried
    arrays = {
        "format": np.array(TEXTURE_FORMAT),
        "version": np.array(TEXTURE_VERSION),
        "basis": np.array("sh"),
        "convention": np.array(CONVENTION),
        "positions": bake.positions.astype(np.float32),
        "normals": bake.normals.astype(np.float32),
        "faces": bake.faces.astype(np.uint32),
        "uvs": bake.uvs.astype(np.float32),
        "texture_size": np.array(bake.texture_size, np.int32),
        "texel_index": bake.texel_index.astype(np.int32),
        "texel_positions": bake.texel_positions.astype(np.float32),
        "texel_normals": bake.texel_normals.astype(np.float32),
        "texel_buried": buried.astype(bool),
        "transfer": bake.transfer.astype(np.float32),
        "order": np.array(bake.order),
        "mode": np.array(bake.mode),
        "padding": np.array(bake.padding),
        "meta": np.array(json.dumps(bake.meta, sort_keys=True)),
    }
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def is_texture_npz(path) -> bool:
    """Whether an .npz is a texture bake: it has a ``texel_index`` member (membership only, nothing is read).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "t.npz", texel_index=np.zeros((1, 2), np.int32))
    ...     np.savez(Path(d) / "v.npz", transfer=np.zeros((3, 1, 4)))
    ...     is_texture_npz(Path(d) / "t.npz"), is_texture_npz(Path(d) / "v.npz")
    (True, False)
    """
    with NpzReader(path) as z:
        return "texel_index" in z


_REQUIRED: tuple[str, ...] = ("positions", "normals", "faces", "uvs", "texture_size", "texel_index")
_REQUIRED += ("texel_positions", "texel_normals", "transfer", "order", "mode")


def load_texture_npz(path) -> TextureBake:
    """Read a texture .npz bake; one-line InputError naming the file when it is not a valid one.

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_texture_mesh(quad, 16, BakeOptions(mode="unshadowed", order=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_texture_npz(Path(d) / "t.npz", b)
    ...     back = load_texture_npz(Path(d) / "t.npz")
    >>> np.array_equal(back.transfer, b.transfer), np.array_equal(back.texel_index, b.texel_index), back.order
    (True, True, 2)
    """
    p = Path(path)
    with NpzReader(p) as z:
        require(z, p, _REQUIRED, "texture bake")
        order = int(z.read_scalar("order", "iu", "an integer"))
        mode = str(z.read_scalar("mode", "U", "a text"))
        padding = int(z.read_scalar("padding", "iu", "an integer")) if "padding" in z else 4
        if not ORDER.lo <= order <= ORDER.hi or not 0 <= padding <= 64:
            raise InputError(p, f"order {order} ({ORDER.lo}..{ORDER.hi}) or padding {padding} (0..64) out of range")
        meta = read_meta(z, p)
        positions, normals, faces, v = read_mesh(z, p)
        uvs = read_numeric(z, "uvs", "f", p, rows=v)
        size = read_numeric(z, "texture_size", "iu", p)
        if size.shape != (2,):
            raise InputError(p, f"texture_size must be (W, H), got shape {size.shape}")
        w, h = int(size[0]), int(size[1])
        if not (16 <= w <= 8192 and 16 <= h <= 8192):
            raise InputError(p, f"texture_size {w}x{h} is outside 16..8192")
        shape, _ = z.header("texel_index")
        n = shape[0] if len(shape) == 2 else 0
        if n > w * h:
            raise InputError(p, f"texel_index has {n} texels, more than the {w}x{h} texture holds")
        check_texture_claim(w, h, n, p)  # before anything of W x H is made, here or by a consumer
        index = read_numeric(z, "texel_index", "iu", p)
        tpos = read_numeric(z, "texel_positions", "f", p, rows=n)
        tnrm = read_numeric(z, "texel_normals", "f", p, rows=n)
        transfer = read_numeric(z, "transfer", "f", p, rows=n)
        buried = z.read("texel_buried").astype(bool) if "texel_buried" in z else None
        if buried is not None and buried.shape != (n,):
            raise InputError(p, f"texel_buried must be ({n},), got {buried.shape}")
    b = TextureBake(
        positions.astype(np.float64),
        normals.astype(np.float64),
        faces.astype(np.int64),
        uvs.astype(np.float64),
        (w, h),
        index.astype(np.int32),
        tpos.astype(np.float64),
        tnrm.astype(np.float64),
        transfer.astype(np.float32),
        order,
        mode,
        padding,
        buried,
        meta,
    )
    return validate_texture(b, p)


def texture_summary(bake: TextureBake) -> dict:
    """What ``prtkit info`` reports of a texture bake."""
    w, h = bake.texture_size
    return {
        "kind": "PRT texture bake",
        "texture_size": [w, h],
        "texels": bake.n_texels,
        "coverage": round(bake.n_texels / (w * h), 4),
        # A .glb stores no per-texel flags: None (unknown), not a count of 0.
        "buried_texels": None if bake.buried is None else int(bake.buried.sum()),
        "vertices": bake.n_vertices,
        "faces": int(bake.faces.shape[0]),
        "order": bake.order,
        "channels": bake.channels,
        "mode": bake.mode,
        "padding": bake.padding,
        **{k: v for k, v in bake.meta.items()},
    }


def rebuild_texels(bake: TextureBake) -> Texels:
    """The texels of ``bake``'s atlas recomputed from its mesh (what a .glb reader does: the file has no texel list).

    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> bool(np.array_equal(rebuild_texels(b).index, b.texel_index))
    True
    """
    return rasterize_texels(bake.positions, bake.normals, bake.faces, bake.uvs, bake.texture_size)
