"""A glTF material's ``emissiveTexture``, decoded and sampled at vertex texture coordinates.

glTF 2.0 (sections 3.8 and 3.9.5): the emissive texture holds sRGB-encoded RGB (alpha ignored), decoded to
linear light (IEC 61966-2-1) before it is filtered, and multiplies ``emissiveFactor``; texture coordinates
put (0, 0) at the image's first (top-left) pixel, u to the right, v down.  The sampler's ``wrapS`` /
``wrapT`` (REPEAT by default, CLAMP_TO_EDGE, MIRRORED_REPEAT) apply; ``magFilter`` NEAREST samples the texel
under the point, anything else bilinearly between the four texel centres around it.  Mipmaps do not apply
to a point sample.  The image is a PNG or JPEG in a bufferView, a data: URI or a file beside the glTF.

Errors are InputError naming the file, one line each.

>>> img = np.array([[[1.0, 0, 0], [0, 0, 1.0]]])  # 1 x 2 texels: red left, blue right
>>> sample_texture(img, np.array([[0.25, 0.5], [0.5, 0.5], [0.75, 0.5]])).round(3).tolist()
[[1.0, 0.0, 0.0], [0.5, 0.0, 0.5], [0.0, 0.0, 1.0]]
"""

from __future__ import annotations

import io

import numpy as np

from ..errors import InputError
from ..limits import check_limit
from .gltf import _data_uri, _read_uri_file, gltf_index, view_bytes
from .image_headers import check_png_bytes
from .images import srgb_to_linear

REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT, NEAREST = 10497, 33071, 33648, 9728
WRAPS = (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT)


def _wrap(i: np.ndarray, n: int, mode: int) -> np.ndarray:
    """Texel indices ``i`` (any ints) folded into 0..n-1 by the glTF wrap ``mode``."""
    if mode == CLAMP_TO_EDGE:
        return np.clip(i, 0, n - 1)
    if mode == MIRRORED_REPEAT:
        m = np.mod(i, 2 * n)
        return np.where(m < n, m, 2 * n - 1 - m)
    return np.mod(i, n)


def sample_texture(image, uv, wrap=(REPEAT, REPEAT), nearest: bool = False) -> np.ndarray:
    """Linear RGB (N, 3) float64 of ``image`` (H, W, 3) linear at texture coordinates ``uv`` (N, 2) (glTF:
    u right, v down, texel centres at (i + 0.5) / W); ``wrap`` = (wrapS, wrapT), bilinear unless ``nearest``."""
    img = np.asarray(image, np.float64)
    h, w = img.shape[:2]
    uv = np.asarray(uv, np.float64)
    x, y = uv[:, 0] * w - 0.5, uv[:, 1] * h - 0.5
    if nearest:
        i = _wrap(np.floor(x + 0.5).astype(np.int64), w, wrap[0])
        j = _wrap(np.floor(y + 0.5).astype(np.int64), h, wrap[1])
        out: np.ndarray = img[j, i]
        return out
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    i0, j0 = x0.astype(np.int64), y0.astype(np.int64)
    ia, ib = _wrap(i0, w, wrap[0]), _wrap(i0 + 1, w, wrap[0])
    ja, jb = _wrap(j0, h, wrap[1]), _wrap(j0 + 1, h, wrap[1])
    top = img[ja, ia] * (1 - fx) + img[ja, ib] * fx
    bottom = img[jb, ia] * (1 - fx) + img[jb, ib] * fx
    result: np.ndarray = top * (1 - fy) + bottom * fy
    return result


def decode_srgb(data: bytes, path, what: str) -> np.ndarray:
    """A PNG or JPEG's RGB as linear light (H, W, 3) float64 (8 or 16 bits, grey or with alpha);
    InputError naming ``path`` when it does not decode or is over the ``image_pixels`` limit."""
    import cv2
    from PIL import Image, UnidentifiedImageError

    if bytes(data[:8]) == b"\x89PNG\r\n\x1a\n":  # the IHDR's claims checked before a pixel is decoded
        hd = check_png_bytes(data, path)
        width, height = hd.width, hd.height
    else:
        try:
            with Image.open(io.BytesIO(data)) as im:  # the header only: the size before any pixel is decoded
                width, height = im.size
        except (UnidentifiedImageError, Image.DecompressionBombError, OSError, ValueError):
            raise InputError(path, f"{what}: cannot decode the image (not a PNG or JPEG?)") from None
    check_limit("image_pixels", width * height, what, path)
    check_limit("array_bytes", width * height * 3 * 8, f"{what}: decoding the image of {width} x {height}", path)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype not in (np.uint8, np.uint16):
        raise InputError(path, f"{what}: cannot decode the image")
    if img.ndim == 2:
        img = img[:, :, None]
    rgb = np.repeat(img[:, :, :1], 3, axis=2) if img.shape[2] < 3 else img[:, :, 2::-1]  # BGR(A) -> RGB
    out: np.ndarray = srgb_to_linear(rgb / (255.0 if img.dtype == np.uint8 else 65535.0))
    return out


def texture_image(path, gltf, texture_index: int, cache: dict, what: str):
    """(linear image (H, W, 3), (wrapS, wrapT), nearest) of texture ``texture_index``."""
    t = gltf.textures[gltf_index(path, texture_index, gltf.textures, f"{what}: texture")]
    j = gltf_index(path, t.source, gltf.images, f"{what}: texture {texture_index} source image")
    image = gltf.images[j]
    key = ("image", j)
    if key not in cache:
        if image.bufferView is not None:
            data, off, length, _ = view_bytes(gltf, path, image.bufferView, cache)
            raw = bytes(data[off : off + length])
        elif isinstance(image.uri, str) and image.uri.startswith("data:"):
            raw = _data_uri(path, image.uri, f"image {j}")
        elif isinstance(image.uri, str):
            raw = bytes(_read_uri_file(path, image.uri, f"image {j}", None))
        else:
            raise InputError(path, f"{what}: image {j} has neither a bufferView nor a uri")
        cache[key] = decode_srgb(raw, path, f"{what}: image {j}")
    wrap, nearest = (REPEAT, REPEAT), False
    if t.sampler is not None:
        s = gltf.samplers[gltf_index(path, t.sampler, gltf.samplers, f"{what}: sampler")]
        wrap = (s.wrapS if s.wrapS is not None else REPEAT, s.wrapT if s.wrapT is not None else REPEAT)
        if any(m not in WRAPS for m in wrap):
            raise InputError(path, f"{what}: sampler wrap modes {wrap} are not glTF's")
        nearest = s.magFilter == NEAREST
    return cache[key], wrap, nearest


__all__ = ["CLAMP_TO_EDGE", "MIRRORED_REPEAT", "REPEAT", "decode_srgb", "sample_texture", "texture_image"]
