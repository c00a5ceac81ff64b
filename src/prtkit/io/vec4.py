"""Packing coefficient arrays into groups of four: glTF VEC4 attributes, RGBA32F texels, uniform vec4 arrays.

One layout serves the bake files, the offscreen renderer and the web viewer
(shaders/prt_*.vert read it): the last axis of length n is zero-padded to
4 * quads and cut into quads groups of four, in order.
"""

from __future__ import annotations

import numpy as np


def pack_vec4(values, quads: int | None = None) -> np.ndarray:
    """(..., n) -> (prod(...) * quads, 4) float32, the last axis zero-padded to 4 * quads.

    ``quads`` defaults to ceil(n / 4); it must be at least that.

    Examples
    --------
    >>> pack_vec4(np.arange(6.0).reshape(1, 6)).tolist()
    [[0.0, 1.0, 2.0, 3.0], [4.0, 5.0, 0.0, 0.0]]
    """
    a = np.asarray(values, dtype=np.float32)
    n = a.shape[-1]
    q = -(-n // 4) if quads is None else int(quads)
    if 4 * q < n:
        raise ValueError(f"quads: {q} groups of four cannot hold {n} values")
    out = np.zeros(a.shape[:-1] + (4 * q,), np.float32)
    out[..., :n] = a
    return out.reshape(-1, 4)
