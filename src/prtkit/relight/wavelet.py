"""Wavelet relighting on the CPU: the sparse dot product of Ng, Ramamoorthi & Hanrahan 2003 (section 6).

For a sparse quantised transfer That (V x C rows, 6 N^2 Haar coefficients,
stored by coefficient) and a K-term light Lhat (:class:`prtkit.lights.wavelet.SparseLight`)
the exit radiance of vertex v in colour c is

    B[v, c] = sum_{i in K} That[v, c', i] Lhat[i, c]    (c' = c for 3-channel transfer, 0 for 1-channel)

(Ng 2003 eq. 3 restricted to the kept terms); only the K columns the light
keeps are read.  With all 6 N^2 terms it equals the pixel-basis product
sum_p T_p L_p (the transform is orthonormal).
"""

from __future__ import annotations

import numpy as np

from ..lights.wavelet import SparseLight, WaveletLight
from ..wavelet import SparseTransfer


def relight_wavelet(transfer: SparseTransfer, light: SparseLight | WaveletLight) -> np.ndarray:
    """Exit radiance (V, 3) float32 from a sparse wavelet transfer and a wavelet light.

    light : a :class:`SparseLight` (K terms) or a whole :class:`WaveletLight`
    (all 6 N^2 terms, the untruncated product).  The cube sizes must match:
    a light of another size is an error (re-project it), not a resampling.
    """
    if not isinstance(transfer, SparseTransfer):
        raise ValueError(f"transfer: expected a wavelet SparseTransfer, got {type(transfer).__name__}")
    if isinstance(light, WaveletLight):
        light = light.all_terms()
    if not isinstance(light, SparseLight):
        raise ValueError(f"light: expected a wavelet light (SparseLight or WaveletLight), got {type(light).__name__}")
    if light.size != transfer.size:
        raise ValueError(f"light: cube size {light.size} does not match the transfer's cube size {transfer.size}")
    return transfer.dot(light.indices, light.values)


__all__ = ["relight_wavelet"]
