"""A preview picture of what SH light coefficients capture.

Panels side by side, each an equirect view (docs/environment-maps.md) of
``height`` x 2 ``height`` pixels under a label bar:

1. ``original``: the environment map itself (resampled; omitted for
   analytic lights),
2. ``SH order N``: the truncated expansion sum L_lm Y_lm(w),
3. ``diffuse (E/pi)``: exit radiance of a white diffuse surface whose normal
   points along w, E(n)/pi with E = sum A_l L_lm Y_lm(n) (Ramamoorthi &
   Hanrahan 2001).  Shown as radiance so it shares the others' scale.

Tone mapping (the same for every panel, so they can be compared): values
below 0 (ringing of the truncated expansion) are clipped to 0; the exposure
is set so the log-average luminance of the diffuse panel (over its pixels
of positive luminance, weighted by solid angle) maps to the key 0.18
(Reinhard et al. 2002, "Photographic tone reproduction", eq. 1-2),
times 2**ev; each channel then goes through Reinhard's x / (1 + x) and the
sRGB encoding.  Luminance is Rec. 709: 0.2126 R + 0.7152 G + 0.0722 B.
"""

from __future__ import annotations

import math

import numpy as np

from .. import sh
from ..io.images import linear_to_srgb, write_image
from .envmap import (
    Environment,
    equirect_directions,
    equirect_row_solid_angles,
    sample_cube,
    sample_equirect,
    to_equirect,
)
from .ops import irradiance
from .params import MAX_PREVIEW_HEIGHT as MAX_HEIGHT

_LUMA = np.array([0.2126, 0.7152, 0.0722])
_KEY = 0.18
_BAR = 20


def _exposure_scale(panel: np.ndarray) -> float:
    h = panel.shape[0]
    w = np.repeat(equirect_row_solid_angles(h)[:, None], panel.shape[1], axis=1)
    lum = panel @ _LUMA
    lit = lum > 0  # clipped ringing would drag a log-average toward zero
    if not lit.any():
        return 1.0
    log_avg = math.exp(float(np.sum(w[lit] * np.log(lum[lit])) / np.sum(w[lit])))
    return _KEY / max(log_avg, 1e-12)


def tonemap(panel: np.ndarray, scale: float) -> np.ndarray:
    """Linear radiance (H, W, 3) -> display sRGB in [0, 1]: clip < 0, scale, Reinhard x/(1+x), sRGB.

    Examples
    --------
    0 stays black, negatives are clipped; Reinhard maps 1 to 1/2, sRGB-encoded 0.7354.

    >>> import numpy as np
    >>> from prtkit.lights.preview import tonemap
    >>> np.round(tonemap(np.array([[[0.0, 1.0, -1.0]]]), 1.0), 4).tolist()
    [[[0.0, 0.7354, 0.0]]]
    """
    x = np.maximum(panel, 0.0) * scale
    return linear_to_srgb(x / (1.0 + x))


def _label(img: np.ndarray, texts: list[str], panel_w: int) -> np.ndarray:
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    pil = PILImage.fromarray(np.round(img * 255).astype(np.uint8), "RGB")
    draw = ImageDraw.Draw(pil)
    try:
        font = ImageFont.load_default(size=14)
    except TypeError:  # Pillow < 10.1 has one fixed bitmap font
        font = ImageFont.load_default()
    for i, t in enumerate(texts):
        draw.text((i * panel_w + 6, 3), t, fill=(235, 235, 235), font=font)
    return np.asarray(pil, dtype=np.float64) / 255.0


def preview_image(
    coeffs, env: Environment | None = None, height: int = 256, ev: float = 0.0, rotation=None, env_scale: float = 1.0
) -> np.ndarray:
    """Build the preview as display sRGB (height + label bar, n_panels * 2 height, 3) in [0, 1].

    ``height``: an integer in 8..:data:`MAX_HEIGHT` (ValueError otherwise).

    ``rotation`` (3x3) and ``env_scale`` apply to the original map's panel so
    it matches coefficients that were rotated / exposed after projection;
    ``ev`` brightens the whole picture by that many stops.

    Examples
    --------
    An analytic light has two panels (reconstruction, diffuse), each 2 height
    wide, under a 20-pixel label bar; values are display sRGB in [0, 1].

    >>> import numpy as np
    >>> from prtkit.lights import constant, preview_image
    >>> img = preview_image(constant(1.0), height=8)
    >>> img.shape, bool(img.min() >= 0 and img.max() <= 1)
    ((28, 32, 3), True)
    """
    if isinstance(height, bool) or not isinstance(height, (int, np.integer)) or not 8 <= height <= MAX_HEIGHT:
        raise ValueError(f"height: expected an integer in 8..{MAX_HEIGHT}, got {height!r}")
    if not (math.isfinite(ev) and math.isfinite(env_scale) and env_scale >= 0):
        raise ValueError(f"ev, env_scale: expected finite numbers (env_scale >= 0), got {ev!r}, {env_scale!r}")
    c = np.asarray(coeffs, dtype=float)
    order = sh.order_of(c.shape[0])
    dirs = equirect_directions(height).reshape(-1, 3)
    recon = sh.reconstruct(c, dirs).reshape(height, 2 * height, 3)
    diffuse = sh.reconstruct(irradiance(c), dirs).reshape(height, 2 * height, 3) / math.pi
    panels, labels = [], []
    if env is not None:
        if rotation is None:
            original = to_equirect(env, height).astype(np.float64)
        else:  # L'(w) = L(R^T w); for row vectors R^T w is w @ R
            look = (dirs @ np.asarray(rotation, dtype=float)).reshape(height, 2 * height, 3)
            sample = sample_equirect if env.layout == "equirect" else sample_cube
            original = sample(env.pixels, look).astype(np.float64)
        panels.append(original * float(env_scale))
        labels.append("original")
    panels += [recon, diffuse]
    labels += [f"SH order {order} ({order * order} coeffs; < 0 shown black)", "diffuse exit radiance (E/pi)"]
    # The diffuse panel carries the light's overall energy; a map's own
    # log-average is dominated by its many dim texels and overexposes the rest.
    scale = _exposure_scale(diffuse) * 2.0 ** float(ev)
    body = np.concatenate([tonemap(p, scale) for p in panels], axis=1)
    bar = np.full((_BAR, body.shape[1], 3), 0.12)
    out = np.concatenate([bar, body], axis=0)
    # Thin separators between panels.
    for i in range(1, len(panels)):
        out[:, i * 2 * height - 1 : i * 2 * height + 1] = 0.12
    return _label(out, labels, 2 * height)


def write_preview(
    path,
    coeffs,
    env: Environment | None = None,
    height: int = 256,
    ev: float = 0.0,
    rotation=None,
    env_scale: float = 1.0,
) -> None:
    """Write :func:`preview_image` to ``path`` (PNG), atomically.

    Examples
    --------
    >>> import os, tempfile
    >>> from prtkit.lights import constant, write_preview
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "preview.png")
    ...     write_preview(path, constant(1.0), height=8)
    ...     with open(path, "rb") as f:
    ...         print(f.read(4) == bytes([0x89]) + b"PNG")  # the PNG signature
    True
    """
    write_image(path, preview_image(coeffs, env, height, ev, rotation, env_scale), encoded=True)


__all__ = ["preview_image", "write_preview", "tonemap"]
