"""Diffuse relighting on the CPU: the seed's dot product, per vertex.

For diffuse transfer T (V, C, n^2) and an SH light L (n^2, 3) the exit
radiance of vertex v in colour c is

    B[v, c] = sum_k T[v, c', k] L[k, c]      with c' = c for 3-channel
                                              transfer, c' = 0 for 1-channel

(Sloan, Kautz & Snyder 2002, eq. 2; the seed's "PRTとは(4)" loop).
"""

from __future__ import annotations

import numpy as np

from ..lights.checks import check_light
from ..sh import order_of
from .kernels import dense


def relight(transfer, light, backend: str = "auto") -> np.ndarray:
    """Exit radiance (V, 3) float32 from transfer (V, C, n^2) and light (n^2, 3).

    The product runs in one fused pass over the transfer (:mod:`prtkit.relight.kernels`: numba
    for large meshes, numpy otherwise or when numba is unavailable; ``backend`` "auto", "numba"
    or "numpy" picks one).  Accumulation is in float32.

    The orders must match: a light of another order is an error (re-project
    it with ``prtkit light --order N``), because silently truncating or
    zero-padding hides a mistake in the pipeline.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight import relight
    >>> T = np.zeros((1, 1, 4)); T[0, 0, 0] = 1.0  # one vertex that sees only the DC term
    >>> L = np.zeros((4, 3)); L[0] = [0.5, 1.0, 2.0]
    >>> relight(T, L).tolist()
    [[0.5, 1.0, 2.0]]
    """
    t = np.asarray(transfer)
    try:
        order = order_of(t.shape[2]) if t.ndim == 3 and t.shape[1] in (1, 3) else 0
    except ValueError:
        order = 0
    if not order:
        raise ValueError(f"transfer: expected shape (V, 1|3, order**2), got {t.shape}")
    L = check_light(light, order)
    return dense(t, L, backend)
