"""The texel a direction falls in, as a numba function other kernels call (one copy of the cube's convention).

:func:`prtkit.wavelet.cube.direction_to_texel` is the numpy form; kernels that resample cubes inside a
compiled loop (``prtkit.relight.wavelet_field``, ``prtkit.relight.wavelet_lookup``) call :func:`texel_kernel`'s
function instead, so the face choice, the (s, t) signs and the clipping live here once.  Ties between axes go
to x, then y.

Examples
--------
>>> import numpy as np
>>> from prtkit.wavelet import cube_directions, direction_to_texel, texel_index
>>> texel = texel_kernel()
>>> d = cube_directions(4).reshape(-1, 3) * 1.7  # any length: only the direction counts
>>> got = np.array([texel(-x, y, z, 4) for x, y, z in d])  # GL's frame: x negated
>>> bool((got == texel_index(*direction_to_texel(d, 4), 4)).all())
True
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np


@cache
def texel_kernel() -> Callable[[float, float, float, int], int]:
    """``texel(gx, gy, gz, n) -> int``: the flat index (face N + row) N + column of direction g on an N cube.

    g is in OpenGL's cube-map frame, g = (-x, y, z) of a prtkit direction (``direction_to_face``), so a
    kernel folds the negation into its rotation.

    Compiled once (numba, ``cache=True``); called from other ``njit`` functions as a closure constant.
    """
    import numba as nb

    def texel(gx: float, gy: float, gz: float, n: int) -> int:  # pragma: no cover - compiled; direction_to_texel
        ax, ay, az = abs(gx), abs(gy), abs(gz)
        if ax >= ay and ax >= az:
            face = 0 if gx > 0 else 1
        elif ay >= az:
            face = 2 if gy > 0 else 3
        else:
            face = 4 if gz > 0 else 5
        if face == 0:
            sc = -gz
        elif face == 1:
            sc = gz
        elif face == 5:
            sc = -gx
        else:
            sc = gx
        if face == 2:
            tc = gz
        elif face == 3:
            tc = -gz
        else:
            tc = -gy
        ma = ax if face < 2 else (ay if face < 4 else az)
        if ma == 0.0:
            ma = 1.0
        col = min(max(int(np.floor(0.5 * (sc / ma + 1.0) * n)), 0), n - 1)
        row = min(max(int(np.floor(0.5 * (tc / ma + 1.0) * n)), 0), n - 1)
        return (face * n + row) * n + col

    compiled: Callable[[float, float, float, int], int] = nb.njit(cache=True, nogil=True)(texel)
    return compiled
