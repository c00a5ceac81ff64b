"""Each vertex's tangent frame with z along its normal (Duff et al. 2017, "Building an Orthonormal Basis,
Revisited": branchless, elementwise), and directions taken into it in a fixed order (no BLAS, the same bits on
every CPU).  The glossy wavelet bake (h_k of the separable BRDF, :mod:`.separable_brdf`) and its relights
(g_k) use the same frames, so a loaded bake relights with the frames it was baked in.
"""

from __future__ import annotations

import numpy as np


def local_frames(normals) -> np.ndarray:
    """(V, 3, 3) rows tangent, bitangent, normal of each unit normal (Duff et al. 2017, branchless, elementwise):
    local = frame @ w.  The same frames serve the bake (h_k) and the relight (g_k).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.tangent_frames import local_frames
    >>> f = local_frames([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    >>> bool(np.allclose(f @ f.transpose(0, 2, 1), np.eye(3))), f[:, 2].tolist()
    (True, [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    """
    n = np.asarray(normals, dtype=np.float64)
    if n.ndim != 2 or n.shape[1] != 3:
        raise ValueError(f"normals: expected shape (V, 3), got {n.shape}")
    n = n / np.maximum(np.sqrt((n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1]) + n[:, 2] * n[:, 2]), 1e-300)[:, None]
    sign = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] * n[:, 0] * a, sign * b, -sign * n[:, 0]], -1)
    bt = np.stack([b, sign + n[:, 1] * n[:, 1] * a, -n[:, 1]], -1)
    return np.stack([t, bt, n], 1)


def to_local(frames: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """frame @ d for frames (V, 3, 3) and directions (V, ..., 3), written out in a fixed order (no BLAS).

    >>> import numpy as np
    >>> from prtkit.transfer.tangent_frames import local_frames, to_local
    >>> f = local_frames([[0.0, 1.0, 0.0]])
    >>> to_local(f, np.array([[[0.0, 1.0, 0.0]]])).round(12).tolist()  # the normal becomes local +z
    [[[0.0, 0.0, 1.0]]]
    """
    f = frames.reshape(frames.shape[0], *([1] * (dirs.ndim - 2)), 3, 3)
    x, y, z = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    return np.stack([(f[..., r, 0] * x + f[..., r, 1] * y) + f[..., r, 2] * z for r in range(3)], -1)


__all__ = ["local_frames", "to_local"]
