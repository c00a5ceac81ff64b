"""Relighting local, deformable PRT (Sloan, Luna & Snyder 2005) on the CPU: rotate lobes, dot with the light.

Each vertex stores N zonal lobes (axes in its local frame, per-band
coefficients per channel).  For a pose with frames F (columns tangent,
normal, bitangent; :mod:`prtkit.geometry.tangents`) the world axis of a
lobe is F a, and the exit radiance is

    B[v, c] = sum_i sum_l sqrt(4 pi / (2l+1)) z[v, c, i, l] sum_m Y_lm(F a_i) L_lm,c      (Sloan 2005, eq. 6)

O(order**2) per lobe (one SH evaluation at the rotated axis), instead of
the O(order**3) of rotating the full transfer vector.
"""

from __future__ import annotations

import numpy as np

from ..lights.checks import check_light
from ..sh import band_scale, eval_basis, order_of, zh_to_sh


def _check(frames, axes, coeffs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = np.asarray(frames, dtype=np.float64)
    a = np.asarray(axes, dtype=np.float64)
    z = np.asarray(coeffs, dtype=np.float64)
    v = f.shape[0] if f.ndim == 3 else -1
    if f.shape != (v, 3, 3):
        raise ValueError(f"frames: expected shape (V, 3, 3), got {f.shape}")
    if a.ndim != 3 or a.shape[0] != v or a.shape[2] != 3:
        raise ValueError(f"axes: expected shape ({v}, N, 3), got {a.shape}")
    if z.ndim != 4 or z.shape[0] != v or z.shape[1] not in (1, 3) or z.shape[2] != a.shape[1]:
        raise ValueError(f"coeffs: expected shape ({v}, 1|3, {a.shape[1]}, order), got {z.shape}")
    return f, a, z


def world_axes(frames, axes) -> np.ndarray:
    """Lobe axes (V, N, 3) in the world: F a for local axes a (V, N, 3) and frames F (V, 3, 3), renormalised.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight import world_axes
    >>> F = np.array([[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])  # swaps x and y
    >>> world_axes(F, [[[0.0, 2.0, 0.0]]]).tolist()  # local up becomes world +X, unit length
    [[[1.0, 0.0, 0.0]]]
    """
    w = np.einsum("vij,vnj->vni", np.asarray(frames, np.float64), np.asarray(axes, np.float64))
    return w / np.linalg.norm(w, axis=-1, keepdims=True)


def ldprt_transfer(frames, axes, coeffs) -> np.ndarray:
    """The SH transfer vectors (V, C, order**2) of the posed lobes (for checks and for SH consumers).

    frames (V, 3, 3); axes (V, N, 3) local; coeffs (V, C, N, order).

    Examples
    --------
    One lobe along +Y in an identity frame: the zonal entries are its z_l.

    >>> import numpy as np
    >>> from prtkit.relight import ldprt_transfer
    >>> T = ldprt_transfer(np.eye(3)[None], [[[0.0, 1.0, 0.0]]], [[[[1.0, 0.5, 0.25]]]])
    >>> T.shape, np.round(T[0, 0, [0, 2, 6]], 12).tolist()
    ((1, 1, 9), [1.0, 0.5, 0.25])
    """
    f, a, z = _check(frames, axes, coeffs)
    sh = zh_to_sh(world_axes(f, a), np.moveaxis(z, 1, -1))  # (V, n2, C)
    return np.moveaxis(sh, -1, 1)


def relight_ldprt(frames, axes, coeffs, light) -> np.ndarray:
    """Exit radiance (V, 3) float32 of posed lobes under an SH light (order**2, 3).

    A 1-channel fit lights all three colours with the same lobes; the
    light's order must equal the lobes' (as for :func:`prtkit.relight.relight`).

    Examples
    --------
    The lobes relight exactly as their SH transfer does.

    >>> import numpy as np
    >>> from prtkit.lights import directional
    >>> from prtkit.relight import ldprt_transfer, relight, relight_ldprt
    >>> from prtkit.sh import euler_yxz
    >>> frames = euler_yxz(30, 20, 0)[None]
    >>> axes, z = [[[0.0, 1.0, 0.0], [0.6, 0.0, 0.8]]], [[[[1.0, 0.5, 0.2], [0.0, 0.3, 0.1]]]]
    >>> L = directional([0.0, 1.0, 0.0], order=3)
    >>> bool(np.allclose(relight_ldprt(frames, axes, z, L), relight(ldprt_transfer(frames, axes, z), L), atol=1e-5))
    True
    """
    f, a, z = _check(frames, axes, coeffs)
    order = z.shape[3]
    L = check_light(light, order).astype(np.float64)
    v, c, n_lobes, _ = z.shape
    scale = band_scale(order)
    out = np.zeros((v, 3))
    wa = world_axes(f, a)
    for i in range(n_lobes):
        y = eval_basis(wa[:, i], order)  # (V, n2): the O(n^2) step
        for l in range(order):
            s = slice(l * l, (l + 1) * (l + 1))
            yl = y[:, s] @ L[s]  # (V, 3): band l of the light seen along the lobe's axis
            out += (scale[l] * z[:, :, i, l]) * yl  # (V, C) broadcasts against (V, 3)
    return out.astype(np.float32)


def sh_rotation_relight(frames, local_transfer, light) -> np.ndarray:
    """The O(order**3) reference path: rotate each vertex's full local SH transfer (V, C, n^2) by its frame
    with the Ivanic matrices, then dot with the light.  For benchmarks and checks.

    Examples
    --------
    The full O(order**3) rotation agrees with the lobe path.

    >>> import numpy as np
    >>> from prtkit.lights import directional
    >>> from prtkit.relight import ldprt_transfer, relight_ldprt, sh_rotation_relight
    >>> from prtkit.sh import euler_yxz
    >>> frames = euler_yxz(40, -10, 5)[None]
    >>> axes, z = [[[0.0, 1.0, 0.0]]], [[[[1.0, 0.5, 0.2]]]]
    >>> local = ldprt_transfer(np.eye(3)[None], axes, z)
    >>> L = directional([0.3, 0.9, 0.3], order=3)
    >>> bool(np.allclose(sh_rotation_relight(frames, local, L), relight_ldprt(frames, axes, z, L), atol=1e-5))
    True
    """
    from ..sh import rotation_matrix
    from .diffuse import relight

    t = np.asarray(local_transfer, np.float64)
    order = order_of(t.shape[2])
    out = np.empty_like(t)
    for s in range(0, len(t), 4096):
        m = rotation_matrix(np.asarray(frames, np.float64)[s : s + 4096], order)
        out[s : s + 4096] = np.einsum("vij,vcj->vci", m, t[s : s + 4096])
    return relight(out.astype(np.float32), light)
