"""What ``prtkit render`` shares between its per-vertex, per-texel and LDPRT paths: image suffixes, the background."""

from __future__ import annotations

import math

IMAGE_SUFFIXES = (".png", ".exr", ".hdr")


def background_of(text: str | None, light_is_env: bool):
    """``--background``: ``"env"`` (the map itself; the default for a map) or display R,G,B in 0..1."""
    if text is None:
        return "env" if light_is_env else (0.2, 0.2, 0.2)
    if text.strip().lower() == "env":
        if not light_is_env:
            raise ValueError(
                "--background env needs an environment map as --light (a light JSON or a wavelet "
                "light .npz holds only coefficients); give R,G,B instead"
            )
        return "env"
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) == 1:
        vals = vals * 3
    if len(vals) != 3 or not all(math.isfinite(x) for x in vals) or min(vals) < 0 or max(vals) > 1:
        raise ValueError(f"--background: expected env or R,G,B display values in 0..1, got {text!r}")
    return tuple(vals)
