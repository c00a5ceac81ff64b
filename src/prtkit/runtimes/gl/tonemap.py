"""The display transform: linear radiance to 8-bit sRGB (the numpy twin of shaders/tonemap.glsl)."""

from __future__ import annotations

import numpy as np

from ...io.images import linear_to_srgb


def tone_map(radiance, exposure: float = 0.0) -> np.ndarray:
    """Display values uint8 (..., 3) of linear radiance: round(255 srgb(clamp(radiance 2**EV, 0, 1))).

    The numpy twin of shaders/tonemap.glsl.

    Examples
    --------
    Linear 0.2158 is sRGB 128 / 255; one stop of exposure doubles the radiance; above 1 clips.

    >>> from prtkit.runtimes.gl.tonemap import tone_map
    >>> tone_map([[0.0, 0.2158, 2.0]]).tolist(), tone_map([[0.1079, 0.1079, 0.1079]], exposure=1.0).tolist()
    ([[0, 128, 255]], [[128, 128, 128]])
    """
    v = linear_to_srgb(np.asarray(radiance, dtype=np.float64) * 2.0 ** float(exposure))
    return np.round(v * 255.0).astype(np.uint8)
