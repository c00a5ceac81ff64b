"""Wavelet source radiance fields at receivers: the source's radiance cube looked up, rotated by resampling and
integrated with the blockers' visibility and the receiver's wavelet transfer (Zhou et al. 2005, section 4).

The per-frame half of :mod:`prtkit.transfer.wavelet_source_field`.  Each colour channel of a
:class:`~prtkit.transfer.wavelet_source_field.WaveletSourceField` is an occlusion field of radiance, so
:func:`~prtkit.relight.wavelet_field.posed_cubes` (trilinear, perspective-scaled look-up, rotation by
resampling, support-cone and horizon culls) gives its mean radiance per texel of the receiver's frame.  One
cull of the occlusion look-up is not taken: a source subtending under half a texel is still read (a small
bright lamp far away must not go dark).  Then per receiver and channel

    B_c = sum_q S_qc V_q T_q

over the texels q in order (the texel form of the Haar triple product, as
:func:`~prtkit.relight.wavelet_field.shade_visible`), V the other blockers' visibility and T the receiver's
transfer (albedo / pi x cosine integrated over each texel) in pixels.  The bytes do not depend on the CPU.

Example
-------
A white ball of radiance 1 straight above an upward receiver, 2 radii from its centre: the receiver sees a
cap of 30 degrees, irradiance pi sin^2 30 = pi / 4, so B = albedo / pi x pi / 4 = 0.25 for albedo 1.

>>> import numpy as np, trimesh
>>> from prtkit.transfer.wavelet_field import WaveletFieldOptions
>>> from prtkit.transfer.wavelet_source_field import bake_wavelet_source_field
>>> from prtkit import wavelet
>>> ball = trimesh.creation.icosphere(3, radius=0.5)
>>> opt = WaveletFieldOptions(16, 1536, shells=3, inner=1.5, outer=3.0, n_theta=5, n_phi=8)
>>> src = bake_wavelet_source_field(ball.vertices, ball.faces, np.ones((len(ball.faces), 3)), opt)
>>> d = wavelet.cube_directions(16).reshape(-1, 3)
>>> cosine = np.maximum(d[:, 1], 0) * wavelet.texel_solid_angles(16).ravel() / np.pi  # T of an upward receiver
>>> t_rows = wavelet.cube_to_wavelet(cosine.reshape(1, 6, 16, 16))
>>> b = shade_wavelet_source(t_rows, [[0.0, 0, 0]], [[0.0, 1, 0]], src, (np.eye(3), np.array([0.0, 1, 0]), 1.0))
>>> bool(np.allclose(b, 0.25, rtol=0.06))  # the look-up between shells, 5.6 degree texels
True
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from .. import wavelet
from ..transfer.wavelet_source_field import WaveletSourceField
from .wavelet_field import RESAMPLE_SUB, SHADE_CHUNK, posed_cubes, wavelet_visibility


def posed_radiance_cubes(
    field: WaveletSourceField, points, rotation, translation, scale: float = 1.0, normals=None, sub: int = RESAMPLE_SUB
) -> np.ndarray:
    """S (N, 6 N^2, 3): the mean radiance per texel of the receiver's frame arriving at ``points`` (N, 3) of it
    from the source whose point p sits at s R p + t there (R (3, 3) proper orthogonal, t (3,), s > 0); texels
    wholly below the horizon of ``normals`` (N, 3) (optional) are 0 (no cosine transfer there).

    >>> from prtkit.transfer.wavelet_field import WaveletOcclusionField
    >>> c = WaveletOcclusionField(np.zeros(3), 0.5, np.array([1.0, 2.0]), np.zeros((2, 3, 4, 1), np.int32),
    ...     np.zeros((2, 3, 4, 1), np.float32), 2)
    >>> posed_radiance_cubes(WaveletSourceField([c, c, c]), np.zeros((1, 3)), np.eye(3), [0.0, 1.5, 0]).shape
    (1, 24, 3)
    """
    chans = [
        posed_cubes(c, points, rotation, translation, scale, sub, cull=True, normals=normals, tiny=False)
        for c in field.channels
    ]
    return np.stack(chans, axis=-1)


def shade_wavelet_source(
    transfer, points, normals, field: WaveletSourceField, pose, blockers=(), chunk: int = SHADE_CHUNK
) -> np.ndarray:
    """Exit radiance (N, 3) at ``points`` (N, 3) (unit ``normals`` (N, 3) or None) of a receiver whose wavelet
    transfer is ``transfer`` (N, 6 N^2 Haar rows, dense or scipy sparse; white, the albedo multiplied after, or
    in it) lit by the source ``field`` posed by ``pose`` = (R, t, s) in the receiver's frame, shadowed by
    ``blockers`` [(WaveletOcclusionField, R, t, s)] posed there
    (:func:`~prtkit.relight.wavelet_field.wavelet_visibility`).  Every field of the transfer's cube size, else
    ValueError."""
    n = field.size
    m = 6 * n * n
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if np.shape(transfer) != (len(pts), m):
        raise ValueError(f"transfer: expected shape ({len(pts)}, {m}) (cube size {n}), got {np.shape(transfer)}")
    rot, trans, scale = pose
    csr = sparse.csr_matrix(transfer) if sparse.issparse(transfer) else None
    dense = None if csr is not None else np.asarray(transfer, dtype=np.float64)
    out = np.zeros((len(pts), 3))
    for lo in range(0, len(pts), chunk):
        hi = min(lo + chunk, len(pts))
        part = None if nrm is None else nrm[lo:hi]
        s = posed_radiance_cubes(field, pts[lo:hi], rot, trans, scale, part)  # (b, M, 3)
        if not s.any():
            continue
        t = csr[lo:hi].toarray() if csr is not None else dense[lo:hi]  # type: ignore[index]
        tv = wavelet.wavelet_to_cube(t, n).reshape(hi - lo, m)
        if len(blockers):
            tv = tv * wavelet_visibility(pts[lo:hi], list(blockers), n, normals=part)
        # over the texels: numpy's pairwise sum along the leading axis, the same on any CPU
        out[lo:hi] = np.add.reduce((s * tv[:, :, None]).transpose(1, 0, 2), axis=0)
    return out


__all__ = ["posed_radiance_cubes", "shade_wavelet_source"]
