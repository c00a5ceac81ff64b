"""Reading and writing images as linear RGB float arrays.

Contract
--------
:func:`read_image` returns an :class:`Image`: ``pixels`` is a C-contiguous
float32 array (H, W, 3) of **linear** RGB, row 0 at the top of the picture,
column 0 at its left.

* Radiance ``.hdr`` / ``.pic`` (RGBE): OpenCV, ``IMREAD_UNCHANGED``, BGR
  reordered to RGB.  Values are whatever the file holds (radiance, usually).
* OpenEXR ``.exr``: the OpenEXR 3 Python bindings; half or float channels,
  any compression the library knows (Poly Haven ships ZIP/PIZ, the
  @pmndrs/assets copies DWAB).  An ``RGB``/``RGBA`` layer or separate
  ``R``, ``G``, ``B`` channels; a single ``Y`` (or any one) channel is grey.
* PNG / JPEG: 8- or 16-bit, decoded from sRGB to linear with the exact
  IEC 61966-2-1 curve; alpha is dropped, grey becomes RGB.

Every failure is an :class:`prtkit.errors.InputError` whose one-line message
names the file: missing or unreadable files, truncated or corrupt data,
unknown extensions, NaN or Inf pixels (refused, never clamped).

Before any decoder runs, the header's width and height are read cheaply
(:func:`prtkit.io.image_headers.read_image_header`: PNG's IHDR, the Radiance ``-Y H +X W`` line,
every part's EXR ``dataWindow`` and channels, JPEG through PIL's lazy open)
and checked against the limits ``image_pixels`` and ``array_bytes``
(docs/limits.md), and against the file's size where the format bounds it
(a PNG cannot deflate more than 1032:1, an RLE scanline of W pixels takes at
least 4 + 8 ceil(W/127) bytes, an EXR holds 8 offset bytes per chunk), so a
200 KB file cannot make the decoder allocate gigabytes or abort.  Native decoders print their own
complaints on the C-level stderr; they are captured so the user sees one
line only.

Negative pixels are not an error: lossy EXR compression (DWAA/DWAB, B44)
rings around very bright texels such as the sun and leaves a few values
below zero.  Radiance cannot be negative, so they are clamped to 0 and the
count is reported in ``Image.n_clamped`` (the CLI prints a note).  Clamping
adds a little energy around the hot spot; that is the price of a
non-negative light.

:func:`write_image` writes EXR (float32 or half), HDR or PNG (sRGB-encoded
8-bit, or ``encoded=True`` for display-referred values already in [0, 1]),
atomically via :func:`prtkit.io.atomic.atomic_path`.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .atomic import atomic_path
from .image_headers import EXR_EXTS, HDR_EXTS, ImageHeader, _pil_unlimited, check_image_header, read_image_header

LDR_EXTS = (".png", ".jpg", ".jpeg")
IMAGE_EXTS = HDR_EXTS + EXR_EXTS + LDR_EXTS


@dataclass(frozen=True)
class Image:
    """Linear RGB pixels (H, W, 3) float32, and how they were read.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.io.images import Image
    >>> im = Image(np.zeros((2, 4, 3), np.float32), "x.exr", kind="exr")
    >>> im.height, im.width, im.n_clamped
    (2, 4, 0)
    """

    pixels: np.ndarray
    path: str
    #: Number of channel values below zero that were clamped to 0.
    n_clamped: int = 0
    #: "hdr", "exr" or "ldr".
    kind: str = ""

    @property
    def height(self) -> int:
        """Rows H of the image.

        >>> Image(np.zeros((2, 4, 3), np.float32), "x.exr").height
        2
        """
        return int(self.pixels.shape[0])

    @property
    def width(self) -> int:
        """Columns W of the image.

        >>> Image(np.zeros((2, 4, 3), np.float32), "x.exr").width
        4
        """
        return int(self.pixels.shape[1])


# ---------------------------------------------------------------- colour


def srgb_to_linear(v) -> np.ndarray:
    """IEC 61966-2-1 decoding of values in [0, 1] (float64 out).

    Examples
    --------
    The sRGB curve fixes 0 and 1; mid-grey 0.5 is 0.214 in linear light.

    >>> import numpy as np
    >>> from prtkit.io.images import linear_to_srgb, srgb_to_linear
    >>> np.round(srgb_to_linear([0.0, 0.5, 1.0]), 4).tolist()
    [0.0, 0.214, 1.0]
    >>> v = np.linspace(0.0, 1.0, 11)
    >>> bool(np.allclose(linear_to_srgb(srgb_to_linear(v)), v))
    True
    """
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(v) -> np.ndarray:
    """IEC 61966-2-1 encoding; input clipped to [0, 1] first.

    Examples
    --------
    The linear segment below 0.0031308 has slope 12.92; out-of-range input is clipped.

    >>> import numpy as np
    >>> from prtkit.io.images import linear_to_srgb
    >>> np.round(linear_to_srgb([0.001, 0.214, 2.0, -1.0]), 4).tolist()
    [0.0129, 0.5, 1.0, 0.0]
    """
    v = np.clip(np.asarray(v, dtype=np.float64), 0.0, 1.0)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1.0 / 2.4) - 0.055)


# ------------------------------------------------------------ native stderr


@contextlib.contextmanager
def _captured_native_stderr():
    """Redirect fds 1 and 2 to a temp file while a C library decodes; yield a reader of what it said.

    libpng, libjpeg and OpenCV write warnings straight to fd 2, and the
    OpenEXR bindings print some to fd 1; either would break the CLI's
    one-line error contract.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # pragma: no cover - no std fds (embedded interpreters)
        yield lambda: ""
        return
    py_out = io.StringIO()  # pybind11's py::print goes to the Python-level sys.stdout
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        text = {"v": None}

        def said() -> str:
            if text["v"] is None:
                tmp.flush()
                tmp.seek(0)
                text["v"] = tmp.read().decode("utf-8", "replace") + py_out.getvalue()
            return text["v"]

        try:
            with contextlib.redirect_stdout(py_out), contextlib.redirect_stderr(py_out):
                yield said
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            said()


def _first_line(*texts: str, path=None) -> str:
    """First non-empty line of the decoders' chatter, without a repeated file name."""
    for t in texts:
        for line in (t or "").splitlines():
            line = line.strip()
            if path is not None and line.startswith(f"{path}: "):
                line = line[len(str(path)) + 2 :]
            if line and not line.startswith("[ERROR:") and not line.startswith("Warning:"):
                return line[:200]
    return ""


# ---------------------------------------------------------------- readers


def _read_hdr(path: Path) -> np.ndarray:

    with _captured_native_stderr():
        img = _cv2_imread(path)
    if img is None:
        raise InputError(path, "cannot decode Radiance HDR (truncated or corrupt file)")
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, 2::-1], dtype=np.float32)


def _pick_exr_rgb(channels: dict, path: Path) -> np.ndarray:
    names = list(channels)
    for key in ("RGB", "RGBA"):
        if key in channels:
            return np.asarray(channels[key].pixels)[:, :, :3]
    if all(k in channels for k in ("R", "G", "B")):
        return np.stack([np.asarray(channels[k].pixels) for k in ("R", "G", "B")], axis=-1)
    # Layered files name channels "<layer>.R"; take the first complete layer.
    for n in names:
        if n.endswith(".R"):
            stem = n[:-2]
            trio = [f"{stem}.{c}" for c in "RGB"]
            if all(t in channels for t in trio):
                return np.stack([np.asarray(channels[t].pixels) for t in trio], axis=-1)
    grey = "Y" if "Y" in channels else (names[0] if len(names) == 1 else None)
    if grey is not None:
        g = np.asarray(channels[grey].pixels)
        if g.ndim == 2:
            return np.repeat(g[:, :, None], 3, axis=2)
    raise InputError(path, f"EXR has no RGB, R/G/B or Y channels (found {', '.join(names) or 'none'})")


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    with _captured_native_stderr() as said:
        try:
            with OpenEXR.File(str(path), separate_channels=False) as f:
                parts = f.parts
                if not parts:
                    raise InputError(path, "EXR holds no image parts")
                rgb = _pick_exr_rgb(f.channels(), path)
        except InputError as exc:
            # A truncated file opens but yields no readable part: say why.
            detail = _first_line(said(), path=path)
            if detail and "no image parts" in exc.problem:
                raise InputError(path, f"cannot decode EXR (truncated or corrupt file): {detail}") from None
            raise
        except Exception as exc:  # the bindings raise RuntimeError / ValueError / TypeError
            detail = _first_line(said(), str(exc), path=path)
            raise InputError(
                path, "cannot decode EXR (truncated or corrupt file)" + (f": {detail}" if detail else "")
            ) from None
    if rgb.dtype.kind not in "fu":
        raise InputError(path, f"EXR channel type {rgb.dtype} is not supported")
    return np.ascontiguousarray(rgb, dtype=np.float32)


def _cv2_imread(path: Path):
    """cv2.imread, its own exceptions (e.g. its pixel ceiling, under a raised prtkit limit) as InputError."""
    import cv2

    try:
        return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise InputError(path, f"cannot decode image: {_first_line(str(exc)) or 'OpenCV error'}") from None


def _read_ldr(path: Path) -> np.ndarray:
    # PIL decodes fully and notices truncation (libjpeg alone pads a cut
    # JPEG with grey); OpenCV then gives the true bit depth (16-bit PNG).
    # PIL's own bomb ceiling is lifted: read_image checked prtkit's limit first.
    with _captured_native_stderr() as said, _pil_unlimited() as pil:
        try:
            with pil.open(path) as im:
                im.load()
        except Exception as exc:
            raise InputError(
                path, f"cannot decode image (truncated or corrupt file): {_first_line(str(exc))}"
            ) from None
        img = _cv2_imread(path)
    if img is None:
        detail = _first_line(said())
        raise InputError(path, "cannot decode image" + (f": {detail}" if detail else ""))
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(path, f"unsupported sample type {img.dtype}")
    # A table of the 2**8 or 2**16 decoded values gives the same float32 as decoding every pixel in
    # float64, without the several (H, W, 3) float64 temporaries.
    codes = np.arange(256 if img.dtype == np.uint8 else 65536)
    lut = srgb_to_linear(codes / float(codes[-1])).astype(np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    c = img.shape[2]
    if c in (1, 2):  # grey (+ alpha)
        rgb = np.repeat(img[:, :, :1], 3, axis=2)
    else:  # BGR or BGRA
        rgb = img[:, :, 2::-1]
    return np.ascontiguousarray(lut[rgb])


def read_image(path, *, clamp_negative: bool = True) -> Image:
    """Read an HDR/EXR/PNG/JPEG file as linear RGB; see the module docstring for the contract.

    Raises :class:`InputError` ("<path>: <problem>") for anything unreadable,
    NaN/Inf pixels, or an empty image.  Negative values are clamped to 0
    (counted in ``n_clamped``) unless ``clamp_negative`` is False.

    Examples
    --------
    A float EXR round-trips exactly.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.images import read_image, write_image
    >>> px = np.random.default_rng(0).random((2, 4, 3)).astype(np.float32)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_image(os.path.join(d, "x.exr"), px)
    ...     im = read_image(os.path.join(d, "x.exr"))
    >>> im.kind, im.pixels.shape, bool(np.array_equal(im.pixels, px))
    ('exr', (2, 4, 3), True)
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in IMAGE_EXTS:
        raise InputError(p, f"unknown image type {ext or '(no extension)'!r} (expected one of {', '.join(IMAGE_EXTS)})")
    if not p.exists():
        raise InputError(p, "no such file")
    if p.is_dir():
        raise InputError(p, "is a directory, not an image")
    if not os.access(p, os.R_OK):
        raise InputError(p, "permission denied")
    if not p.is_file():
        raise InputError(p, "is not a regular file")  # a FIFO would block a decoder, a device never end
    if p.stat().st_size == 0:
        raise InputError(p, "file is empty")
    check_image_header(p)  # before any decoder allocates what the header claims
    if ext in HDR_EXTS:
        px, kind = _read_hdr(p), "hdr"
    elif ext in EXR_EXTS:
        px, kind = _read_exr(p), "exr"
    else:
        px, kind = _read_ldr(p), "ldr"
    if px.ndim != 3 or px.shape[0] == 0 or px.shape[1] == 0:
        raise InputError(p, f"image has no pixels (shape {px.shape})")
    bad = ~np.isfinite(px)
    if bad.any():
        y, x, _ = np.argwhere(bad)[0]
        n = int(bad.any(axis=2).sum())
        raise InputError(p, f"{n} pixel(s) are NaN or Inf (first at row {y}, column {x})")
    n_clamped = 0
    if clamp_negative:
        neg = px < 0
        n_clamped = int(neg.sum())
        if n_clamped:
            px = np.maximum(px, 0.0)
    return Image(px, str(p), n_clamped, kind)


# ---------------------------------------------------------------- writers


def write_image(path, pixels, *, half: bool = False, encoded: bool = False) -> None:
    """Write RGB pixels (H, W, 3) to ``path`` atomically; the extension picks the format.

    ``.exr``: linear float32 (or float16 with ``half``), ZIP compression.
    ``.hdr``: RGBE via OpenCV.  ``.png``: 8-bit; linear values are clipped to
    [0, 1] and sRGB-encoded unless ``encoded`` says they already are display
    values in [0, 1].

    Examples
    --------
    A PNG stores 8 bits: linear 0.214 is encoded as sRGB 0.5 (128 / 255) and reads back near 0.214.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.io.images import read_image, write_image
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_image(os.path.join(d, "x.png"), np.full((1, 2, 3), 0.214))
    ...     back = read_image(os.path.join(d, "x.png")).pixels
    >>> back.shape, bool(np.allclose(back, 0.214, atol=0.003))
    ((1, 2, 3), True)
    """
    p = Path(path)
    a = np.asarray(pixels)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"pixels: expected shape (H, W, 3), got {a.shape}")
    ext = p.suffix.lower()
    if ext not in (".exr", ".hdr", ".png"):
        raise ValueError(f"{p}: cannot write {ext or 'files without an extension'} (use .exr, .hdr or .png)")
    with atomic_path(p) as tmp:
        if ext == ".exr":
            import OpenEXR

            dt = np.float16 if half else np.float32
            header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
            with OpenEXR.File(header, {"RGB": np.ascontiguousarray(a, dtype=dt)}) as f:
                f.write(str(tmp))
        elif ext == ".hdr":
            import cv2

            # Encode in memory and write from Python: cv2.imwrite keeps its descriptor open after a failed
            # write (a full disk stays full until the process exits).
            ok, buf = cv2.imencode(".hdr", np.ascontiguousarray(a[:, :, ::-1], dtype=np.float32))
            if not ok:
                raise OSError(f"{p}: OpenCV could not encode the HDR image")
            tmp.write_bytes(buf.tobytes())
        else:
            from PIL import Image as PILImage

            v = np.clip(a.astype(np.float64), 0.0, 1.0) if encoded else linear_to_srgb(a)
            PILImage.fromarray(np.round(v * 255.0).astype(np.uint8), "RGB").save(tmp, format="PNG")


__all__ = [
    "Image",
    "ImageHeader",
    "read_image",
    "read_image_header",
    "check_image_header",
    "write_image",
    "srgb_to_linear",
    "linear_to_srgb",
    "IMAGE_EXTS",
    "HDR_EXTS",
    "EXR_EXTS",
    "LDR_EXTS",
]
