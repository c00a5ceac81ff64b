"""The texture bake's .glb: the mesh with TEXCOORD_0 and the transfer as 16-bit float textures.

Layout (docs/format-bake.md, "Texture bakes"): one node, one mesh, one
primitive with POSITION, NORMAL, TEXCOORD_0 and indices, and material 0
whose ``extras.prtkit`` holds ``format`` ("prtkit-texture-bake"), ``order``,
``channels``, ``mode``, ``texture_size`` [W, H], ``padding``, ``meta``,
``encoding`` ("png16-half") and ``transfer_images``: C * ceil(order**2 / 4)
PNG images as data URIs, image ``c * Q + q`` holding coefficients
4q..4q+3 of channel c in R, G, B, A.  Each 16-bit PNG sample is the IEEE
754 binary16 bit pattern of the coefficient (not a normalised integer), so
the PNG is lossless half-float storage in a format every glTF tool accepts;
a reader reinterprets the uint16 samples as float16 (in a browser:
DecompressionStream inflates the PNG's IDAT).  The images live in extras,
not in ``images``/``textures``, so no tool prunes them as unused and the
Khronos validator reports no issue; gutters are dilated ``padding`` rings.
The material's ``occlusionTexture`` (TEXCOORD_0, an 8-bit PNG) holds
T_0 / Y_0 clamped to [0, 1] -- the exit radiance under unit constant light,
i.e. ambient occlusion times albedo -- so generic glTF viewers show the
baked shadows.
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.atomic import atomic_path
from ...io.glb_builder import GlbBuilder
from ...io.gltf import load_gltf, read_accessor
from ...io.gltf_nodes import mesh_similarity
from ...io.image_headers import check_png_bytes, read_png_header
from ...limits import check_limit
from ...transfer import ORDER
from ..common.meta import CONVENTION
from .model import TEXTURE_FORMAT, TextureBake, check_texture_claim, rebuild_texels, transfer_image, validate_texture

ENCODING = "png16-half"
_PNG_URI = "data:image/png;base64,"


def encode_half_png(rgba: np.ndarray) -> bytes:
    """(H, W, 4) values -> PNG bytes, RGBA 16 bits per sample holding the float16 bit patterns."""
    import cv2

    bits = np.ascontiguousarray(np.asarray(rgba, np.float32).astype(np.float16)).view(np.uint16)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(bits[:, :, [2, 1, 0, 3]]), [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise OSError("OpenCV could not encode a 16-bit PNG")
    return buf.tobytes()


def decode_half_png(data: bytes, shape: tuple[int, int], path) -> np.ndarray:
    """PNG bytes of :func:`encode_half_png` -> (H, W, 4) float32; InputError naming ``path`` otherwise."""
    import cv2

    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 3 or img.shape != (shape[1], shape[0], 4):
        raise InputError(path, f"a transfer image is not a {shape[0]}x{shape[1]} 16-bit RGBA PNG")
    return np.ascontiguousarray(img[:, :, [2, 1, 0, 3]]).view(np.float16).astype(np.float32)


def _check_transfer_png(data: bytes, shape: tuple[int, int], path, i: int) -> None:
    """Refuse transfer image ``i`` of ``path`` by its PNG header, before a decoder allocates what it claims:
    the texture's W x H in 16-bit RGBA, then the limits and the bytes present
    (:func:`prtkit.io.image_headers.check_png_bytes`)."""
    try:
        hd = read_png_header(data, path)
        depth, ctype = data[24], data[25]  # IHDR: width, height (4 bytes each), bit depth, colour type
        if (hd.width, hd.height) != tuple(shape) or depth != 16 or ctype != 6:
            raise InputError(
                path,
                f"its PNG header claims {hd.width} x {hd.height}, bit depth {depth}, colour type {ctype}; "
                f"expected the texture's {shape[0]} x {shape[1]} in 16-bit RGBA (colour type 6)",
            )
        check_png_bytes(data, path)
    except InputError as exc:
        raise InputError(path, f"transfer image {i}: {exc.problem}") from None


Y00 = 0.5 / np.sqrt(np.pi)


def _png8(rgb: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise OSError("OpenCV could not encode a PNG")
    return buf.tobytes()


def save_texture_glb(path, bake: TextureBake) -> None:
    """Write a texture bake as .glb (layout in the module docstring), atomically."""
    import pygltflib as g

    validate_texture(bake, path)
    img = transfer_image(bake)  # (H, W, C, n2)
    h, w, c, n2 = img.shape
    q = -(-n2 // 4)
    padded = np.zeros((h, w, c, 4 * q), np.float32)
    padded[..., :n2] = img
    uris = [
        _PNG_URI + base64.b64encode(encode_half_png(padded[:, :, ch, 4 * k : 4 * k + 4])).decode("ascii")
        for ch in range(c)
        for k in range(q)
    ]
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
    builder.blob.extend(b"\0" * (-len(builder.blob) % 4))
    builder.views.append(g.BufferView(buffer=0, byteOffset=len(builder.blob), byteLength=len(ao_png)))
    builder.blob.extend(ao_png)
    extras = {
        "prtkit": {
            "format": TEXTURE_FORMAT,
            "convention": CONVENTION,
            "order": bake.order,
            "channels": c,
            "mode": bake.mode,
            "texture_size": [w, h],
            "padding": bake.padding,
            "encoding": ENCODING,
            "meta": bake.meta,
            "transfer_images": uris,
        }
    }
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, name="prtkit")],
        meshes=[g.Mesh(name="prtkit", primitives=[g.Primitive(attributes=attrs, indices=indices, material=0, mode=4)])],
        materials=[
            g.Material(
                name="prtkit-texture",
                extras=extras,
                occlusionTexture=g.OcclusionTextureInfo(index=0, texCoord=0),
            )
        ],
        textures=[g.Texture(source=0, sampler=0)],
        samplers=[g.Sampler(magFilter=9729, minFilter=9729, wrapS=33071, wrapT=33071)],
        images=[g.Image(bufferView=len(builder.views) - 1, mimeType="image/png")],
    )
    data = builder.finish(gltf)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def texture_glb_extras(path) -> dict | None:
    """``materials[0].extras.prtkit`` of a .glb when it is a texture bake, else None."""
    gltf = load_gltf(Path(path))
    mats = gltf.materials or []
    extras = getattr(mats[0], "extras", None) if mats else None
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    return info if isinstance(info, dict) and info.get("format") == TEXTURE_FORMAT else None


def load_texture_glb(path) -> TextureBake:
    """Read a texture .glb; the valid texels are recomputed from the mesh's UVs (one-line InputError otherwise)."""
    p = Path(path)
    gltf = load_gltf(p)
    mats = gltf.materials or []
    extras = getattr(mats[0], "extras", None) if mats else None
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    if not isinstance(info, dict) or info.get("format") != TEXTURE_FORMAT:
        raise InputError(p, "not a prtkit texture bake (materials[0].extras.prtkit.format)")
    try:
        order, c, mode = int(info["order"]), int(info["channels"]), str(info["mode"])
        w, h = (int(s) for s in info["texture_size"])
        padding = int(info.get("padding", 4))
        uris = list(info["transfer_images"])
        meta = dict(info.get("meta") or {})
    except (KeyError, TypeError, ValueError):
        raise InputError(
            p, "texture bake extras are incomplete (order, channels, mode, texture_size, images)"
        ) from None
    if info.get("encoding") != ENCODING or not ORDER.lo <= order <= ORDER.hi or c not in (1, 3):
        raise InputError(p, f"unsupported texture bake: encoding {info.get('encoding')!r}, order {order}, channels {c}")
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(p, f"texture_size {w}x{h} is outside 16..8192")
    q = -(-order * order // 4)
    if len(uris) != c * q:
        raise InputError(p, f"expected {c * q} transfer images, found {len(uris)}")
    check_texture_claim(w, h, None, p)
    check_limit("array_bytes", w * h * c * 4 * q * 4, f"transfer textures ({w}x{h}, {c * q} images)", p)
    prim = gltf.meshes[0].primitives[0] if gltf.meshes else None
    if prim is None or prim.attributes.TEXCOORD_0 is None or prim.indices is None:
        raise InputError(p, "the texture bake's mesh has no TEXCOORD_0 or indices")
    cache: dict = {}
    pos = read_accessor(gltf, p, prim.attributes.POSITION, cache).astype(np.float64)
    nrm = read_accessor(gltf, p, prim.attributes.NORMAL, cache).astype(np.float64)
    uvs = read_accessor(gltf, p, prim.attributes.TEXCOORD_0, cache).astype(np.float64)
    faces = read_accessor(gltf, p, prim.indices, cache).astype(np.int64).reshape(-1, 3)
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
        np.zeros((1, c, order * order), np.float32),
        order,
        mode,
        padding,
        None,
        meta,
    )
    texels = rebuild_texels(shell)
    check_texture_claim(w, h, texels.n, p)  # the texels are the UVs' at W x H: checked before any image
    flat = texels.flat()
    transfer = np.zeros((texels.n, c, 4 * q), np.float32)
    for i, uri in enumerate(uris):  # one image decoded at a time, only its texels kept
        if not isinstance(uri, str) or not uri.startswith(_PNG_URI):
            raise InputError(p, f"transfer image {i} is not a PNG data URI")
        try:
            data = base64.b64decode(uri[len(_PNG_URI) :], validate=True)
        except ValueError:
            raise InputError(p, f"transfer image {i}: bad base64") from None
        _check_transfer_png(data, (w, h), p, i)
        transfer[:, i // q, 4 * (i % q) : 4 * (i % q) + 4] = decode_half_png(data, (w, h), p).reshape(-1, 4)[flat]
    transfer = transfer[:, :, : order * order]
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
    """Whether ``path`` is a texture bake (.npz with ``texel_index``, .glb with the texture extras); False when
    it is something else or unreadable (the ordinary reader then says why)."""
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
    """Read a texture bake, .npz or .glb (by suffix)."""
    from .model import load_texture_npz

    return load_texture_npz(path) if Path(path).suffix.lower() == ".npz" else load_texture_glb(path)
