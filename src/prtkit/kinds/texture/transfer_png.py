"""The 16-bit RGBA PNGs of a texture bake's .glb: both encodings, and the header check before any decoding.

``png16-unorm`` (the layout since issue 24, :mod:`.glb`): each sample n is a
normalised 16-bit integer, value = offset + scale * n / 65535, with ``scale``
and ``offset`` chosen per texture and per RGBA channel from that channel's
min and max (:func:`quantise_unorm16`), so the 65536 steps cover exactly the
range present.  Rounding to the nearest step makes the error of every stored
value at most half a step: |decoded - value| <= scale / 131070 (one step is
scale / 65535).  A browser decodes such a PNG at 8 bits: its error is then at
most one 8-bit step, scale / 255.

``png16-half`` (the old layout, read only): each sample is the IEEE 754
binary16 bit pattern of the value.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ...io.image_headers import check_png_bytes, read_png_header

#: The normalised samples' largest value: a sample n means n / UNORM16_MAX in [0, 1].
UNORM16_MAX = 65535


def quantise_unorm16(rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, W, 4) values -> (uint16 samples (H, W, 4), scale (4,), offset (4,)), float64 scale and offset with
    value ~ offset + scale * n / 65535: per channel offset = min, scale = max - min (0 for a constant channel,
    whose samples are then all 0).

    Examples
    --------
    Each channel's min maps to 0 and its max to 65535; a constant channel has scale 0.

    >>> n, scale, offset = quantise_unorm16(np.array([[[0.0, 1.0, 2.0, 5.0], [1.0, 3.0, 2.0, 5.0]]]))
    >>> n[0].tolist(), scale.tolist(), offset.tolist()
    ([[0, 0, 0, 0], [65535, 65535, 0, 0]], [1.0, 2.0, 0.0, 0.0], [0.0, 1.0, 2.0, 5.0])
    """
    v = np.asarray(rgba, np.float64)
    lo = v.min(axis=(0, 1))
    scale = v.max(axis=(0, 1)) - lo
    safe = np.where(scale > 0, scale, 1.0)
    n = np.rint((v - lo) / safe * UNORM16_MAX)
    return np.clip(n, 0, UNORM16_MAX).astype(np.uint16), scale, lo


def dequantise_unorm16(samples: np.ndarray, scale, offset) -> np.ndarray:
    """uint16 samples (..., 4) -> float64 values offset + scale * n / 65535 (per channel).

    Examples
    --------
    The round trip errs by at most half a step, scale / 131070:

    >>> v = np.random.default_rng(0).random((4, 4, 4))
    >>> back = dequantise_unorm16(*quantise_unorm16(v))
    >>> bool(np.all(np.abs(back - v) <= (v.max((0, 1)) - v.min((0, 1))) / 131070 + 1e-15))
    True
    """
    return np.asarray(offset, np.float64) + np.asarray(scale, np.float64) * (samples.astype(np.float64) / UNORM16_MAX)


def encode_png16(samples: np.ndarray) -> bytes:
    """(H, W, 4) uint16 samples -> the bytes of an RGBA 16-bit PNG.

    Examples
    --------
    >>> s = np.arange(2 * 3 * 4, dtype=np.uint16).reshape(2, 3, 4) * 1000
    >>> data = encode_png16(s)
    >>> data[1:4], bool(np.array_equal(decode_png16(data, (3, 2), "t.png"), s))
    (b'PNG', True)
    """
    import cv2

    s = np.ascontiguousarray(np.asarray(samples, np.uint16)[:, :, [2, 1, 0, 3]])  # OpenCV writes BGRA
    ok, buf = cv2.imencode(".png", s, [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise OSError("OpenCV could not encode a 16-bit PNG")
    return buf.tobytes()


def decode_png16(data: bytes, shape: tuple[int, int], path) -> np.ndarray:
    """PNG bytes (checked first with :func:`check_transfer_png`) -> (H, W, 4) uint16 samples; InputError
    naming ``path`` when they are not a ``shape`` = (W, H) 16-bit RGBA image.

    Examples
    --------
    A PNG of another size is refused, naming the file:

    >>> decode_png16(encode_png16(np.zeros((2, 3, 4), np.uint16)), (4, 4), "t.glb")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: t.glb: a transfer image is not a 4x4 16-bit RGBA PNG
    """
    import cv2

    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 3 or img.shape != (shape[1], shape[0], 4):
        raise InputError(path, f"a transfer image is not a {shape[0]}x{shape[1]} 16-bit RGBA PNG")
    return np.ascontiguousarray(img[:, :, [2, 1, 0, 3]])


def encode_half_png(rgba: np.ndarray) -> bytes:
    """(H, W, 4) values -> PNG bytes holding their float16 bit patterns (the old ``png16-half`` encoding).

    Examples
    --------
    Half floats are exact for values such as 0.5, -2 and 1024:

    >>> v = np.array([[[0.5, -2.0, 1024.0, 0.0]]])
    >>> decode_half_png(encode_half_png(v), (1, 1), "t.glb").tolist()
    [[[0.5, -2.0, 1024.0, 0.0]]]
    """
    bits = np.ascontiguousarray(np.asarray(rgba, np.float32).astype(np.float16)).view(np.uint16)
    return encode_png16(bits)


def decode_half_png(data: bytes, shape: tuple[int, int], path) -> np.ndarray:
    """PNG bytes of :func:`encode_half_png` -> (H, W, 4) float32; InputError naming ``path`` otherwise.

    Examples
    --------
    >>> decode_half_png(encode_half_png(np.full((2, 2, 4), 0.25)), (2, 2), "t.glb").shape
    (2, 2, 4)
    """
    return decode_png16(data, shape, path).view(np.float16).astype(np.float32)


def check_transfer_png(data: bytes, shape: tuple[int, int], path, i: int) -> None:
    """Refuse transfer image ``i`` of ``path`` by its PNG header, before a decoder allocates what it claims:
    the texture's W x H in 16-bit RGBA, then the limits and the bytes present
    (:func:`prtkit.io.image_headers.check_png_bytes`).

    Examples
    --------
    The header is checked against the texture before anything is decoded:

    >>> check_transfer_png(encode_png16(np.zeros((2, 2, 4), np.uint16)), (2, 2), "t.glb", 0) is None
    True
    >>> check_transfer_png(encode_png16(np.zeros((2, 2, 4), np.uint16)), (8, 8), "t.glb", 3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: t.glb: transfer image 3: its PNG header claims 2 x 2, bit depth 16, colour type 6; ...
    """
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
