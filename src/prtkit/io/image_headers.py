"""Image headers read without decoding: the size a file claims, checked before any decoder allocates.

Part of :mod:`prtkit.io.images` (kept apart for length): :func:`read_image_header`
parses PNG's IHDR, the Radiance ``-Y H +X W`` line and every part's EXR
``dataWindow``/``channels`` with a few small reads (JPEG through PIL's lazy
open), and :func:`check_image_header` refuses a claim over the limits
``image_pixels`` or ``array_bytes`` (docs/limits.md), or one that the bytes
present cannot hold.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..limits import check_limit

HDR_EXTS = (".hdr", ".pic", ".rgbe")
EXR_EXTS = (".exr",)


@dataclass(frozen=True)
class ImageHeader:
    """What a file's header claims, read without decoding: size, and what decoding will allocate.

    Examples
    --------
    >>> from prtkit.io.image_headers import ImageHeader
    >>> hd = ImageHeader(width=4, height=2, decoded_bytes=224)
    >>> hd.width * hd.height, hd.min_file_bytes
    (8, 0)
    """

    width: int
    height: int
    #: Bytes the decoders will allocate for the pixels (their buffers and the float32 result).
    decoded_bytes: int
    #: The smallest file that can hold these pixels in this format (0 where the format gives no bound).
    min_file_bytes: int = 0


_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # colour type -> samples per pixel in the file
_HDR_RES = re.compile(rb"^([-+])([XY]) (\d{1,12}) ([-+])([XY]) (\d{1,12})$")
_EXR_MAGIC = 20000630
# Scanlines per chunk of each EXR compression:
# NO, RLE, ZIPS, ZIP, PIZ, PXR24, B44, B44A, DWAA, DWAB, HTJ2K256, HTJ2K32.
_EXR_LINES = (1, 1, 1, 16, 32, 16, 32, 32, 32, 256, 256, 32)


def _header_png(head: bytes, p: Path) -> ImageHeader:
    if len(head) < 33 or head[:8] != _PNG_SIG or head[12:16] != b"IHDR":
        raise InputError(p, "cannot decode image: no PNG signature and IHDR header (not a PNG file)")
    w, h, depth, ctype = struct.unpack(">IIBB", head[16:26])
    if ctype not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16):
        raise InputError(p, f"PNG header has an invalid colour type {ctype} or bit depth {depth}")
    raw = h * (1 + math.ceil(w * _PNG_CHANNELS[ctype] * depth / 8))  # filter byte + packed samples per row
    # Decoding: PIL's check (<= 4 bands of 2 bytes), OpenCV's buffer (<= 4 x 2 bytes), the float32 RGB.
    return ImageHeader(w, h, w * h * (8 + 8 + 12), 57 + raw // 1032)  # deflate's best ratio is 1032:1


def _header_hdr(f, p: Path) -> ImageHeader:
    head = f.read(1 << 16)
    lines = head.split(b"\n")
    if not lines[0].startswith(b"#?"):
        raise InputError(p, "cannot decode Radiance HDR: no '#?' signature (not an HDR file)")
    try:
        blank = lines.index(b"", 1)
        res = lines[blank + 1].strip()
    except (ValueError, IndexError):
        raise InputError(p, "cannot decode Radiance HDR (truncated or corrupt file): no resolution line") from None
    m = _HDR_RES.match(res)
    if m is None or m.group(1, 2, 4, 5) != (b"-", b"Y", b"+", b"X"):
        shown = res[:40].decode("ascii", "replace")
        raise InputError(p, f"Radiance HDR resolution line {shown!r} is not '-Y <height> +X <width>'")
    h, w = int(m.group(3)), int(m.group(6))
    header_bytes = sum(len(x) + 1 for x in lines[: blank + 2])
    # New-style RLE scanlines (8 <= W <= 32767) take >= 4 bytes + 4 channels x 2 bytes per run of <= 127.
    per_line = 4 + 8 * math.ceil(w / 127) if 8 <= w <= 0x7FFF else 4 * w
    return ImageHeader(w, h, w * h * 24, header_bytes + h * per_line)  # OpenCV's float32 BGR + our RGB copy


def _exr_attributes(f, p: Path, size: int):
    """One EXR header: {name: value bytes} of the attributes prtkit needs; None at the empty header ending a list."""
    out: dict[bytes, bytes] = {}
    while True:
        name = _exr_cstring(f, p)
        if not name:
            return out or None
        kind = _exr_cstring(f, p)
        (n,) = struct.unpack("<i", _exr_read(f, 4, p))
        if n < 0 or n > size - f.tell():
            shown = name.decode("ascii", "replace")
            raise InputError(p, f"EXR attribute {shown!r} claims {n} bytes past the file's end")
        if name in (b"dataWindow", b"channels", b"compression", b"tiles", b"type") or kind == b"chlist":
            out[name] = _exr_read(f, n, p)
        else:
            f.seek(n, 1)


def _exr_cstring(f, p: Path) -> bytes:
    s = bytearray()
    while (c := f.read(1)) != b"\0":
        if not c or len(s) > 255:
            raise InputError(p, "cannot decode EXR (truncated or corrupt file): bad header")
        s += c
    return bytes(s)


def _exr_read(f, n: int, p: Path) -> bytes:
    b = f.read(n)
    if len(b) != n:
        raise InputError(p, "cannot decode EXR (truncated or corrupt file): header ends early")
    return b


def _header_exr(f, p: Path, size: int) -> ImageHeader:
    magic, version = struct.unpack("<ii", _exr_read(f, 8, p))
    if magic != _EXR_MAGIC:
        raise InputError(p, "cannot decode EXR: bad magic number (not an OpenEXR file)")
    parts = []
    while (attrs := _exr_attributes(f, p, size)) is not None:
        parts.append(attrs)
        if not version & 0x1000:  # single part: one header, no empty header after it
            break
    if not parts:
        raise InputError(p, "EXR holds no image parts")
    w_max = h_max = decoded = chunks = 0
    for a in parts:
        if len(a.get(b"dataWindow", b"")) != 16:
            raise InputError(p, "EXR header has no dataWindow")
        x0, y0, x1, y1 = struct.unpack("<iiii", a[b"dataWindow"])
        w, h = x1 - x0 + 1, y1 - y0 + 1
        if w < 1 or h < 1:
            raise InputError(p, f"EXR dataWindow ({x0}, {y0})-({x1}, {y1}) is empty")
        check_limit("image_pixels", w * h, f"EXR image of {w} x {h}", p)
        w_max, h_max = max(w_max, w), max(h_max, h)
        sample, cl, i = 0, a.get(b"channels", b""), 0
        while i < len(cl) and cl[i] != 0:  # chlist entry: name\0, pixel type int32, 12 more bytes
            j = cl.find(b"\0", i)
            if j < 0 or j + 17 > len(cl):
                raise InputError(p, "EXR channel list is truncated or corrupt")
            sample += 2 if struct.unpack_from("<i", cl, j + 1)[0] == 1 else 4  # HALF, else UINT/FLOAT
            i = j + 17
        decoded += w * h * (sample + 12)
        tiles = a.get(b"tiles", b"")
        if len(tiles) >= 8:
            tx, ty = struct.unpack("<II", tiles[:8])
            chunks += math.ceil(w / max(tx, 1)) * math.ceil(h / max(ty, 1))
        else:
            comp = a.get(b"compression", b"\0")[0]
            chunks += math.ceil(h / (_EXR_LINES[comp] if comp < len(_EXR_LINES) else 256))
    # Every chunk has an 8-byte offset and at least an 8-byte chunk header (its y or tile, its size).
    return ImageHeader(w_max, h_max, decoded, f.tell() + 16 * chunks)


def read_image_header(path) -> ImageHeader:
    """The width, height and decoding cost an image file's header claims, without decoding its pixels.

    Raises :class:`InputError` naming the file for an unreadable or malformed
    header.  Does not check limits; :func:`read_image` does, via
    :func:`check_image_header`.

    Examples
    --------
    The size comes from the header alone, before any pixel is decoded.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.image_headers import read_image_header
    >>> from prtkit.io.images import write_image
    >>> with tempfile.TemporaryDirectory() as d:
    ...     for name in ("x.png", "x.hdr", "x.exr"):
    ...         write_image(os.path.join(d, name), np.zeros((3, 5, 3), np.float32))
    ...         hd = read_image_header(os.path.join(d, name))
    ...         print(name, hd.width, hd.height)
    x.png 5 3
    x.hdr 5 3
    x.exr 5 3
    """
    p = Path(path)
    ext = p.suffix.lower()
    try:
        with open(p, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if ext in HDR_EXTS:
                return _header_hdr(f, p)
            if ext in EXR_EXTS:
                return _header_exr(f, p, size)
            head = f.read(33)
    except struct.error:
        raise InputError(p, "cannot decode image (truncated or corrupt file): header ends early") from None
    except OSError as exc:
        raise InputError(p, f"cannot read: {exc.strerror or exc}") from None
    if head[:8] == _PNG_SIG:
        return _header_png(head, p)
    with _pil_unlimited() as pil:
        try:
            with pil.open(p) as im:  # lazy: reads the header only
                w, h = im.size
        except Exception as exc:
            detail = (str(exc).splitlines() or [""])[0][:200]
            raise InputError(p, f"cannot decode image (truncated or corrupt file): {detail}") from None
    return ImageHeader(w, h, w * h * (8 + 8 + 12))


def check_image_header(path) -> ImageHeader:
    """:func:`read_image_header`, then refuse what it claims beyond the limits or the bytes present.

    Examples
    --------
    A header claiming more pixels than the file could hold is refused.

    >>> import os, struct, tempfile, zlib
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.image_headers import check_image_header
    >>> ihdr = b"IHDR" + struct.pack(">IIBBBBB", 3000, 3000, 8, 2, 0, 0, 0)
    >>> png = bytes.fromhex("89504e470d0a1a0a") + struct.pack(">I", 13) + ihdr + struct.pack(">I", zlib.crc32(ihdr))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = open(os.path.join(d, "bomb.png"), "wb").write(png)
    ...     try:
    ...         check_image_header(os.path.join(d, "bomb.png"))
    ...     except InputError as exc:
    ...         print(exc.problem.split(",")[0])
    header claims 3000 x 3000 pixels
    """
    p = Path(path)
    hd = read_image_header(p)
    return _check_claims(hd, p, lambda: p.stat().st_size)


def read_png_header(data: bytes, path) -> ImageHeader:
    """The IHDR of a PNG held in memory (an image embedded in ``path``, e.g. a glTF data URI); limits unchecked.

    Examples
    --------
    >>> import struct
    >>> from prtkit.io.image_headers import read_png_header
    >>> ihdr = b"IHDR" + struct.pack(">IIBBBBB", 7, 2, 8, 6, 0, 0, 0)  # 7 x 2 RGBA, 8 bits
    >>> png = bytes.fromhex("89504e470d0a1a0a") + struct.pack(">I", 13) + ihdr + bytes(4)
    >>> hd = read_png_header(png, "data URI")
    >>> hd.width, hd.height
    (7, 2)
    >>> read_png_header(b"GIF89a" + bytes(40), "data URI")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: data URI: cannot decode image: no PNG signature and IHDR header (not a PNG file)
    """
    return _header_png(bytes(data[:33]), path)


def check_png_bytes(data: bytes, path) -> ImageHeader:
    """:func:`read_png_header`, refused as :func:`check_image_header` refuses a file's header: over the
    limits, or claiming more pixels than ``data`` can hold.

    Examples
    --------
    A real PNG passes; its header alone (no pixel data) claims more than it holds.

    >>> import io
    >>> import numpy as np
    >>> from PIL import Image
    >>> from prtkit.errors import InputError
    >>> from prtkit.io.image_headers import check_png_bytes
    >>> buf = io.BytesIO()
    >>> Image.fromarray(np.zeros((64, 64, 3), np.uint8)).save(buf, "PNG")
    >>> check_png_bytes(buf.getvalue(), "embedded").width
    64
    >>> try:
    ...     check_png_bytes(buf.getvalue()[:33], "embedded")
    ... except InputError as exc:
    ...     print(exc.problem.endswith("(truncated or corrupt file)"))
    True
    """
    return _check_claims(read_png_header(data, path), path, lambda: len(data), "the image")


def _check_claims(hd: ImageHeader, p, present, holder: str = "the file") -> ImageHeader:
    what = f"image of {hd.width} x {hd.height}"
    check_limit("image_pixels", hd.width * hd.height, what, p)
    check_limit("array_bytes", hd.decoded_bytes, f"decoding the {what}", p)
    size = present()
    if size < hd.min_file_bytes:
        raise InputError(
            p,
            f"header claims {hd.width} x {hd.height} pixels, which needs at least "
            f"{hd.min_file_bytes:,} bytes, but {holder} holds {size:,} (truncated or corrupt file)",
        )
    return hd


@contextlib.contextmanager
def _pil_unlimited():
    """PIL with its own decompression-bomb ceiling lifted: prtkit's configurable limit is checked instead."""
    from PIL import Image as PILImage

    saved = PILImage.MAX_IMAGE_PIXELS
    PILImage.MAX_IMAGE_PIXELS = None
    try:
        yield PILImage
    finally:
        PILImage.MAX_IMAGE_PIXELS = saved


__all__ = ["ImageHeader", "read_image_header", "check_image_header", "read_png_header", "check_png_bytes"]
