"""The display transform: linear radiance to 8-bit sRGB (the numpy twin of shaders/tonemap.glsl)."""

from __future__ import annotations

import numpy as np

from ...io.images import linear_to_srgb


def tone_map(radiance, exposure: float = 0.0) -> np.ndarray:
    """Display values uint8 (..., 3) of linear radiance: round(255 srgb(clamp(radiance 2**EV, 0, 1))).

    The numpy twin of shaders/tonemap.glsl.
    """
    v = linear_to_srgb(np.asarray(radiance, dtype=np.float64) * 2.0 ** float(exposure))
    return np.round(v * 255.0).astype(np.uint8)
