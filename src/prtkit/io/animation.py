"""Image grids and animations: side-by-side comparison sheets, turntable GIFs and MP4s (written atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import PrtkitError
from .atomic import atomic_path


def compare_grid(images, labels, columns: int | None = None, label_height: int | None = None) -> np.ndarray:
    """Lay uint8 images (each (H, W, 3), the same size) side by side with a label strip under each.

    ``columns`` defaults to all in one row up to 4, then wrapping.  Labels
    are drawn with PIL's default font on a dark strip.

    Examples
    --------
    Three 4 x 6 images in two columns: two rows, each image over a label strip.

    >>> import numpy as np
    >>> from prtkit.io.animation import compare_grid
    >>> imgs = [np.full((4, 6, 3), v, np.uint8) for v in (0, 128, 255)]
    >>> g = compare_grid(imgs, ["a", "b", "c"], columns=2, label_height=5)
    >>> g.shape, g[0, 0].tolist(), g[0, 6].tolist(), g[9, 0].tolist()
    ((18, 12, 3), [0, 0, 0], [128, 128, 128], [255, 255, 255])
    >>> compare_grid(imgs, ["a"])
    Traceback (most recent call last):
    ...
    ValueError: compare_grid: need one label per image and at least one image
    """
    from PIL import Image, ImageDraw, ImageFont

    imgs = [np.asarray(i, dtype=np.uint8) for i in images]
    if not imgs or len(labels) != len(imgs):
        raise ValueError("compare_grid: need one label per image and at least one image")
    h, w = imgs[0].shape[:2]
    if any(i.shape != imgs[0].shape for i in imgs):
        raise ValueError("compare_grid: images differ in size")
    cols = columns or min(len(imgs), 4)
    rows = -(-len(imgs) // cols)
    fs = max(10, min(w // 24, 28))
    lh = label_height or fs + 10
    canvas = Image.new("RGB", (cols * w, rows * (h + lh)), (24, 24, 24))
    draw = ImageDraw.Draw(canvas)
    try:
        font = ImageFont.load_default(size=fs)
    except TypeError:  # Pillow < 10.1 has only the fixed bitmap font
        font = ImageFont.load_default()
    for n, (img, text) in enumerate(zip(imgs, labels)):
        x, y = (n % cols) * w, (n // cols) * (h + lh)
        canvas.paste(Image.fromarray(img, "RGB"), (x, y))
        draw.text((x + 6, y + h + (lh - fs) // 2 - 1), str(text), fill=(235, 235, 235), font=font)
    return np.asarray(canvas)


ANIMATION_SUFFIXES = (".gif", ".mp4")


def check_animation_writer(path) -> None:
    """Fail early when ``path``'s format cannot be written here (.gif always; .mp4 needs imageio-ffmpeg).

    Examples
    --------
    >>> from prtkit.io.animation import check_animation_writer
    >>> check_animation_writer("turn.gif")
    >>> check_animation_writer("turn.avi")
    Traceback (most recent call last):
    ...
    prtkit.errors.PrtkitError: turn.avi: unknown animation format '.avi' (use .gif or .mp4)
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".gif":
        return
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise PrtkitError(
                f"{path}: writing .mp4 needs the imageio-ffmpeg package, which is not installed; write a .gif instead"
            ) from None
        return
    raise PrtkitError(f"{path}: unknown animation format {suffix!r} (use .gif or .mp4)")


def write_animation(path, frames, fps: float = 24.0) -> None:
    """Write uint8 frames (N, H, W, 3) as a looping GIF (or .mp4 via imageio-ffmpeg), atomically.

    A failed write (a full disk) raises :class:`~prtkit.errors.OutputError`
    naming ``path`` and leaves neither ``path`` nor a temporary file.

    Examples
    --------
    A GIF of two frames reads back as two frames.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from PIL import Image
    >>> from prtkit.io.animation import write_animation
    >>> frames = np.zeros((2, 4, 4, 3), np.uint8)
    >>> frames[1] = 255
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_animation(os.path.join(d, "t.gif"), frames, fps=10)
    ...     with Image.open(os.path.join(d, "t.gif")) as im:
    ...         print(im.n_frames, im.size)
    2 (4, 4)
    """
    check_animation_writer(path)
    frames = np.asarray(frames, dtype=np.uint8)
    if frames.ndim != 4 or frames.shape[0] < 1 or frames.shape[3] != 3:
        raise ValueError(f"frames: expected shape (N, H, W, 3) with N >= 1, got {frames.shape}")
    with atomic_path(path) as tmp:
        if Path(path).suffix.lower() == ".gif":
            from PIL import Image

            # PIL directly, not imageio's pillow plugin: after a failed write (ENOSPC) that
            # plugin flushes again from __del__ and prints a second traceback on stderr.
            images = [Image.fromarray(f, "RGB") for f in frames]
            # Our own file object, closed on failure too: PIL keeps a file it opened after an
            # error, and an unlinked but open file still fills the disk.
            with open(tmp, "wb") as fh:
                # GIF delays are whole centiseconds; PIL takes the duration in milliseconds.
                images[0].save(
                    fh,
                    format="GIF",
                    save_all=True,
                    append_images=images[1:],
                    duration=int(round(1000.0 / fps)),
                    loop=0,
                )
        else:
            import imageio.v3 as iio

            iio.imwrite(tmp, frames, extension=".mp4", fps=fps)
