"""The texture bake's .glb: the mesh with TEXCOORD_0 and the transfer as glTF textures engines can sample.

Layout (docs/format-bake.md, "Texture bakes"): one node, one mesh, one
primitive with POSITION, NORMAL, TEXCOORD_0 and indices, and material 0.
Texture 0 (image 0, an 8-bit PNG in a bufferView) is the material's
``occlusionTexture``: T_0 / Y_0 clamped to [0, 1] -- the exit radiance under
unit constant light, i.e. ambient occlusion times albedo -- so generic glTF
viewers show the baked shadows.  The textures after it are the transfer: real
glTF images (``bufferView`` + ``mimeType`` "image/png"), RGBA 16-bit PNGs of
normalised samples, entry c * Q + q of the extension (Q = ceil(order**2 / 4))
holding coefficients 4q..4q+3 of channel c in R, G, B, A, gutters dilated
``padding`` rings; channels with equal data (a grey albedo) share their
textures, so an entry's ``index`` is not always 1 + c * Q + q.  The material's
vendor extension
``PRTKIT_texture_transfer`` (in ``extensionsUsed``, not required) says how to
read them::

    {"format": "prtkit-texture-bake", "version": 2, "basis": "sh", "convention": ..., "order": N,
     "channels": C, "mode": ..., "texture_size": [W, H], "padding": P, "encoding": "png16-unorm",
     "meta": {...},
     "textures": [{"index": 1, "texCoord": 0, "channel": 0, "coefficients": [0, 1, 2, 3],
                   "scale": [s0, s1, s2, s3], "offset": [o0, o1, o2, o3]}, ...]}

each entry a glTF textureInfo plus: the channel, the SH coefficient in each of
R, G, B, A (-1: unused, zero), and per RGBA channel value = offset + scale *
sample, the sample normalised to [0, 1] (n / 65535 for a 16-bit PNG, n / 255
where a browser decodes it at 8 bits).  The quantisation and its error are in
:mod:`.transfer_png`.

The old layout (prtkit before issue 24) is still read: ``extras.prtkit`` of
material 0 with ``encoding`` "png16-half" and ``transfer_images``, data URIs of
PNGs whose 16-bit samples are IEEE binary16 bit patterns.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import gltf_index, load_gltf, read_accessor, view_bytes
from ...io.gltf_indices import read_faces
from ...io.gltf_nodes import mesh_similarity
from ...limits import check_limit
from ...transfer import ORDER
from ..common.meta import CONVENTION
from .model import TEXTURE_FORMAT, TextureBake, check_texture_claim, rebuild_texels, transfer_image, validate_texture
from .transfer_png import (
    check_transfer_png,
    decode_half_png,
    decode_png16,
    dequantise_unorm16,
    encode_png16,
    quantise_unorm16,
)

#: The material extension holding the transfer textures' layout (docs/format-bake.md).
EXTENSION = "PRTKIT_texture_transfer"
ENCODING = "png16-unorm"
GLB_VERSION = 2
#: The encoding of the old layout (transfer PNGs as data URIs in extras), read only.
LEGACY_ENCODING = "png16-half"
_PNG_URI = "data:image/png;base64,"

Y00 = 0.5 / np.sqrt(np.pi)


def _png8(rgb: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise OSError("OpenCV could not encode a PNG")
    return buf.tobytes()


def _add_image(builder: GlbBuilder, png: bytes) -> int:
    """``png`` appended to the buffer (4-byte aligned) as a bufferView; returns the view's index."""
    import pygltflib as g

    builder.blob.extend(b"\0" * (-len(builder.blob) % 4))
    builder.views.append(g.BufferView(buffer=0, byteOffset=len(builder.blob), byteLength=len(png)))
    builder.blob.extend(png)
    return len(builder.views) - 1


def save_texture_glb(path, bake: TextureBake) -> None:
    """Write a texture bake as .glb (layout in the module docstring), atomically.

    The transfer comes back within half a 16-bit step of each texture channel's range:

    >>> import tempfile
    >>> from prtkit.kinds.texture.model import BakeOptions, Mesh, bake_texture_mesh
    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_texture_glb(Path(d) / "t.glb", b)
    ...     back = load_texture_glb(Path(d) / "t.glb")
    >>> back.texture_size, bool(np.array_equal(back.texel_index, b.texel_index))
    ((16, 16), True)
    >>> bool(np.allclose(back.transfer, b.transfer, atol=1e-5))
    True
    """
    import pygltflib as g

    validate_texture(bake, path)
    img = transfer_image(bake)  # (H, W, C, n2)
    h, w, c, n2 = img.shape
    q = -(-n2 // 4)
    padded = np.zeros((h, w, c, 4 * q), np.float32)
    padded[..., :n2] = img
    builder = GlbBuilder()
    add = builder.add
    attrs = g.Attributes(
        POSITION=add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        NORMAL=add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
        TEXCOORD_0=add(bake.uvs.astype(np.float32), "VEC2", g.FLOAT, g.ARRAY_BUFFER),
    )
    indices = add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    # What generic viewers show: T_0 / Y_0, the exit radiance under unit constant light, as occlusion.
    ao = np.clip(img[:, :, :, 0].mean(axis=2) / Y00, 0.0, 1.0)
    ao_png = _png8(np.repeat(np.round(ao * 255).astype(np.uint8)[:, :, None], 3, axis=2))
    images = [g.Image(bufferView=_add_image(builder, ao_png), mimeType="image/png", name="prtkit_occlusion")]
    entries = []
    known: dict[bytes, int] = {}  # equal channels (a grey albedo) share one texture
    for i in range(c * q):
        ch, k = divmod(i, q)
        samples, scale, offset = quantise_unorm16(padded[:, :, ch, 4 * k : 4 * k + 4])
        png = encode_png16(samples)
        if png not in known:
            known[png] = len(images)
            name = f"prtkit_transfer_c{ch}_q{k}"
            images.append(g.Image(bufferView=_add_image(builder, png), mimeType="image/png", name=name))
        entries.append(
            {
                "index": known[png],
                "texCoord": 0,
                "channel": ch,
                "coefficients": [4 * k + j if 4 * k + j < n2 else -1 for j in range(4)],
                "scale": [float(x) for x in scale],
                "offset": [float(x) for x in offset],
            }
        )
    ext = {
        "format": TEXTURE_FORMAT,
        "version": GLB_VERSION,
        "basis": "sh",
        "convention": CONVENTION,
        "order": bake.order,
        "channels": c,
        "mode": bake.mode,
        "texture_size": [w, h],
        "padding": bake.padding,
        "encoding": ENCODING,
        "meta": bake.meta,
        "textures": entries,
    }
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        extensionsUsed=[EXTENSION],
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, name="prtkit")],
        meshes=[g.Mesh(name="prtkit", primitives=[g.Primitive(attributes=attrs, indices=indices, material=0, mode=4)])],
        materials=[
            g.Material(
                name="prtkit-texture",
                extensions={EXTENSION: ext},
                occlusionTexture=g.OcclusionTextureInfo(index=0, texCoord=0),
            )
        ],
        textures=[g.Texture(source=i, sampler=0, name=images[i].name) for i in range(len(images))],
        samplers=[g.Sampler(magFilter=9729, minFilter=9729, wrapS=33071, wrapT=33071)],
        images=images,
    )
    data = builder.finish(gltf)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _layout_of(gltf) -> tuple[str, dict] | None:
    """("extension", the PRTKIT_texture_transfer object) or ("extras", the old ``extras.prtkit``) of material 0
    when it declares a texture bake, else None."""
    mats = gltf.materials or []
    if not mats:
        return None
    exts = getattr(mats[0], "extensions", None)
    info = exts.get(EXTENSION) if isinstance(exts, dict) else None
    if isinstance(info, dict) and info.get("format") == TEXTURE_FORMAT:
        return "extension", info
    extras = getattr(mats[0], "extras", None)
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    if isinstance(info, dict) and info.get("format") == TEXTURE_FORMAT:
        return "extras", info
    return None


def texture_glb_extras(path) -> dict | None:
    """The texture bake's description in a .glb (the ``PRTKIT_texture_transfer`` extension of material 0, or
    the old layout's ``extras.prtkit``), else None.

    >>> import tempfile
    >>> from prtkit.kinds.texture.model import BakeOptions, Mesh, bake_texture_mesh
    >>> v, f = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]])
    >>> b = bake_texture_mesh(Mesh(v, f, np.tile([0, 1.0, 0], (4, 1))), 16, BakeOptions(mode="unshadowed", order=2))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_texture_glb(Path(d) / "t.glb", b)
    ...     info = texture_glb_extras(Path(d) / "t.glb")
    >>> info["format"], info["encoding"]
    ('prtkit-texture-bake', 'png16-unorm')
    """
    found = _layout_of(load_gltf(Path(path)))
    return None if found is None else found[1]


#: One transfer image to decode: its bytes (read when called), the channel, the coefficient in each of
#: R, G, B, A (-1: none) and the decoder of its bytes into (H, W, 4) values.
_Source = tuple[Callable[[], bytes], int, list[int], Callable[[bytes], np.ndarray]]


def _numbers(p: Path, value, n: int, what: str) -> list[float]:
    ok = isinstance(value, list) and len(value) == n
    ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    if not ok:
        raise InputError(p, f"{what} must be {n} finite numbers, got {str(value)[:80]}")
    return [float(x) for x in value]


def _extension_sources(gltf, p: Path, info: dict, shape: tuple[int, int], c: int, n2: int) -> list[_Source]:
    """The transfer textures that the extension lists, each checked down to its bufferView; every channel's
    every coefficient held exactly once."""
    entries = info.get("textures")
    q = -(-n2 // 4)
    if not isinstance(entries, list) or len(entries) != c * q:
        found = len(entries) if isinstance(entries, list) else "none"
        raise InputError(p, f"{EXTENSION}: expected {c * q} transfer textures, found {found}")
    held: dict[tuple[int, int], int] = {}
    cache: dict = {}
    sources: list[_Source] = []
    for i, e in enumerate(entries):
        what = f"{EXTENSION} texture {i}"
        if not isinstance(e, dict):
            raise InputError(p, f"{what} is not an object")
        t = gltf_index(p, e.get("index"), gltf.textures, f"{what}: texture")
        if e.get("texCoord", 0) != 0:
            raise InputError(p, f"{what}: texCoord {e.get('texCoord')!r} (the bake's UVs are TEXCOORD_0)")
        ch, coeffs = e.get("channel"), e.get("coefficients")
        if isinstance(ch, bool) or not isinstance(ch, int) or not 0 <= ch < c:
            raise InputError(p, f"{what}: channel {ch!r} is not one of the {c} channels")
        if not (isinstance(coeffs, list) and len(coeffs) == 4 and all(type(k) is int and -1 <= k < n2 for k in coeffs)):
            raise InputError(p, f"{what}: coefficients must be 4 integers in -1..{n2 - 1}, got {str(coeffs)[:80]}")
        for k in (k for k in coeffs if k >= 0):
            if (ch, k) in held:
                raise InputError(p, f"{what}: channel {ch} coefficient {k} is held twice")
            held[(ch, k)] = i
        scale = _numbers(p, e.get("scale"), 4, f"{what}: scale")
        offset = _numbers(p, e.get("offset"), 4, f"{what}: offset")
        src = gltf.textures[t].source
        j = gltf_index(p, src, gltf.images, f"{what}: texture {t} source image")
        image = gltf.images[j]
        if image.bufferView is None or image.mimeType != "image/png":
            raise InputError(p, f"{what}: image {j} is not a PNG in a bufferView (mimeType image/png)")

        def read(view=image.bufferView) -> bytes:
            data, off, length, _ = view_bytes(gltf, p, view, cache)
            return bytes(data[off : off + length])

        def decode(data: bytes, scale=scale, offset=offset) -> np.ndarray:
            return dequantise_unorm16(decode_png16(data, shape, p), scale, offset)

        sources.append((read, ch, coeffs, decode))
    if len(held) != c * n2:
        ch, k = next((a, b) for a in range(c) for b in range(n2) if (a, b) not in held)
        raise InputError(p, f"{EXTENSION}: no texture holds channel {ch} coefficient {k}")
    return sources


def _legacy_sources(p: Path, info: dict, shape: tuple[int, int], c: int, n2: int) -> list[_Source]:
    """The old layout's data URIs (``extras.prtkit.transfer_images``), image c * Q + q holding 4q..4q+3."""
    uris = info.get("transfer_images")
    q = -(-n2 // 4)
    if not isinstance(uris, list) or len(uris) != c * q:
        raise InputError(p, f"expected {c * q} transfer images, found {len(uris) if isinstance(uris, list) else 0}")
    sources: list[_Source] = []
    for i, uri in enumerate(uris):
        if not isinstance(uri, str) or not uri.startswith(_PNG_URI):
            raise InputError(p, f"transfer image {i} is not a PNG data URI")

        def read(uri=uri, i=i) -> bytes:
            try:
                return base64.b64decode(uri[len(_PNG_URI) :], validate=True)
            except ValueError:
                raise InputError(p, f"transfer image {i}: bad base64") from None

        coeffs = [4 * (i % q) + j if 4 * (i % q) + j < n2 else -1 for j in range(4)]
        sources.append((read, i // q, coeffs, lambda data: decode_half_png(data, shape, p)))
    return sources


def load_texture_glb(path) -> TextureBake:
    """Read a texture .glb, either layout; the valid texels are recomputed from the mesh's UVs (one-line
    InputError otherwise).

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "t.glb").write_bytes(b"not a glb")
    ...     try:
    ...         load_texture_glb(Path(d) / "t.glb")
    ...     except InputError as exc:
    ...         print(type(exc).__name__, exc.path.endswith("t.glb"))
    InputError True
    """
    p = Path(path)
    gltf = load_gltf(p)
    found = _layout_of(gltf)
    if found is None:
        raise InputError(p, f"not a prtkit texture bake (materials[0].extensions.{EXTENSION}.format)")
    layout, info = found
    try:
        order, c, mode = int(info["order"]), int(info["channels"]), str(info["mode"])
        w, h = (int(s) for s in info["texture_size"])
        padding = int(info.get("padding", 4))
        meta = dict(info.get("meta") or {})
    except (KeyError, TypeError, ValueError):
        raise InputError(
            p, "texture bake description is incomplete (order, channels, mode, texture_size, images)"
        ) from None
    encoding = ENCODING if layout == "extension" else LEGACY_ENCODING
    if info.get("encoding") != encoding or not ORDER.lo <= order <= ORDER.hi or c not in (1, 3):
        raise InputError(p, f"unsupported texture bake: encoding {info.get('encoding')!r}, order {order}, channels {c}")
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(p, f"texture_size {w}x{h} is outside 16..8192")
    n2 = order * order
    q = -(-n2 // 4)
    if layout == "extension":
        sources = _extension_sources(gltf, p, info, (w, h), c, n2)
    else:
        sources = _legacy_sources(p, info, (w, h), c, n2)
    check_texture_claim(w, h, None, p)
    check_limit("array_bytes", w * h * c * 4 * q * 4, f"transfer textures ({w}x{h}, {c * q} images)", p)
    prim = gltf.meshes[0].primitives[0] if gltf.meshes else None
    if prim is None or prim.attributes.TEXCOORD_0 is None or prim.indices is None:
        raise InputError(p, "the texture bake's mesh has no TEXCOORD_0 or indices")
    cache: dict = {}
    pos = read_accessor(gltf, p, prim.attributes.POSITION, cache).astype(np.float64)
    nrm = read_accessor(gltf, p, prim.attributes.NORMAL, cache).astype(np.float64)
    uvs = read_accessor(gltf, p, prim.attributes.TEXCOORD_0, cache).astype(np.float64)
    faces = read_faces(gltf, p, prim.indices, cache)
    sim = mesh_similarity(gltf, p, 0)  # as the SH reader: the node's similarity, or one line refusing it
    if sim is not None:
        pos, nrm = sim.apply(pos, nrm)
    rot = None if sim is None else sim.rotation
    shell = TextureBake(
        pos,
        nrm,
        faces,
        uvs,
        (w, h),
        np.zeros((1, 2), np.int32),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.zeros((1, c, n2), np.float32),
        order,
        mode,
        padding,
        None,
        meta,
    )
    texels = rebuild_texels(shell)
    check_texture_claim(w, h, texels.n, p)  # the texels are the UVs' at W x H: checked before any image
    flat = texels.flat()
    transfer = np.zeros((texels.n, c, n2), np.float32)
    for i, (read, ch, coeffs, decode) in enumerate(sources):  # one image decoded at a time, its texels kept
        data = read()
        check_transfer_png(data, (w, h), p, i)
        values = decode(data).reshape(-1, 4)[flat]
        for j, k in enumerate(coeffs):
            if k >= 0:
                transfer[:, ch, k] = values[:, j]
    if rot is not None:  # transfer is a function of world light directions: turned by the node's rotation
        from ...sh import rotation_matrix

        transfer = (transfer.astype(np.float64) @ rotation_matrix(rot, order).T).astype(np.float32)
    b = TextureBake(
        pos,
        nrm,
        faces,
        uvs,
        (w, h),
        texels.index,
        texels.positions,
        texels.normals,
        np.ascontiguousarray(transfer),
        order,
        mode,
        padding,
        None,
        meta,
    )
    return validate_texture(b, p)


def is_texture_bake_file(path) -> bool:
    """Whether ``path`` is a texture bake (.npz with ``texel_index``, .glb with the texture extension or the old
    layout's extras); False when it is something else or unreadable (the ordinary reader then says why).

    >>> is_texture_bake_file("missing.glb")  # unreadable: not claimed (the SH reader, last, says why)
    False
    """
    from .model import is_texture_npz

    p = Path(path)
    try:
        if not p.is_file():
            return False
        if p.suffix.lower() == ".npz":
            return is_texture_npz(p)
        return p.suffix.lower() == ".glb" and texture_glb_extras(p) is not None
    except InputError:
        return False


def load_texture_bake(path) -> TextureBake:
    """Read a texture bake, .npz or .glb (by suffix).

    >>> load_texture_bake("missing.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: missing.npz: no such file
    """
    from .model import load_texture_npz

    return load_texture_npz(path) if Path(path).suffix.lower() == ".npz" else load_texture_glb(path)
