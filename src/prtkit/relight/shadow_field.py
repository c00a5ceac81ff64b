"""Shadow-field lookup: blockers' occlusion at receiver points, rotated and combined (Zhou et al. 2005).

The per-frame half of precomputed shadow fields (:mod:`prtkit.transfer.shadow_field` bakes them):

* :func:`field_occlusion`: an object's occlusion O(p) (n^2,) at points p of its own frame, trilinear
  in (shell, polar angle, azimuth) of the baked grid -- linear in the shell index, i.e. in log r for
  the geometric shells.  Two choices make the interpolated quantity vary slowly (prtkit's, not the
  paper's): each sample's SH is taken in the frame F(u) that carries +Y to its direction u from the
  centre (seen from c + r u the occlusion gathers about -u, so a sphere's field is one constant cap
  there), and it is weighted by r^2 (a distant object's solid angle falls as 1 / r^2).  So what is
  interpolated is r^2 O(F(u) w), turned back by the query direction's own F and divided by r^2.  Inside
  the first shell the first shell's value is taken; beyond the last, the last shell's times
  (r_S / r)^2, continuous at r_S.  Measured on a sphere between the samples (relative rms, order 4):
  0.26 / 0.095 / 0.011 for 4 x 5 x 8 / 6 x 9 x 16 / 12 x 17 x 32 (shells x theta x phi), against
  0.62 / 0.22 / 0.032 interpolating the object-frame SH as it is.
* :func:`posed_occlusion`: the same for a blocker placed in the receiver's frame by x = s R p + t:
  looked up at p = R^T (x - t) / s, and its SH rotated by R (the rotated function is O(R^T w),
  :func:`prtkit.sh.rotation_matrix`), as Zhou et al. section 4.1 rotate the OOF to the global frame.
* :func:`field_visibility`: the receiver's visibility V = prod_j (1 - O_j) as the chain of SH triple
  products truncated to the order at each step (Zhou et al. eq. 4; the product chain of the sphere-set
  path, ``exact=True``, :func:`prtkit.sh.sphere_visibility_product`).  For one blocker V = 1 - O.

The exit radiance is then :func:`prtkit.relight.dynamic.shade_shadowed` (T . (V * L)), as for spheres.

Example
-------
>>> import numpy as np, trimesh
>>> from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field
>>> ball = trimesh.creation.icosphere(2, radius=0.5)
>>> f = bake_occlusion_field(ball.vertices, ball.faces, FieldOptions(order=2, shells=8, rays=256))
>>> v = field_visibility(np.array([[0.0, -1.0, 0.0]]), [(f, np.eye(3), np.zeros(3), 1.0)], 2)
>>> v.shape
(1, 4)
>>> bool(abs(v[0, 0] / np.sqrt(4 * np.pi) - (1 + np.sqrt(0.75)) / 2) < 0.01)  # 1 - cap of asin(1/2)
True
"""

from __future__ import annotations

import numpy as np

from ..sh import gaunt_tensor, rotate_euler_yxy, rotation_matrix
from ..transfer.shadow_field import OcclusionField


def frame_angles(cos_t, sin_t, cos_p, sin_p) -> tuple[np.ndarray, np.ndarray]:
    """Euler angles (alpha, beta) of F = Ry(alpha) Rx(beta), which carries +Y to (sin t cos p, cos t, sin t sin p).

    The +X direction (t = 90 degrees, p = 0) is reached by alpha = beta = 90 degrees:

    >>> [round(float(a), 6) for a in frame_angles(0.0, 1.0, 1.0, 0.0)], round(np.pi / 2, 6)
    ([1.570796, 1.570796], 1.570796)
    """
    return np.pi / 2 - np.arctan2(sin_p, cos_p), np.arctan2(sin_t, cos_t)


def local_table(field: OcclusionField) -> np.ndarray:
    """The field's coefficients (S, T, P, n^2) float64, each seen in its sample direction's frame F (``r^2 O(F w)``).

    What is interpolated: seen from p = c + r u, the occlusion gathers about -u, so in the frame F that
    carries +Y to u it changes slowly with u (a sphere's is the same cap at every direction), where the
    object-frame coefficients turn with u; r^2 O changes slowly with r.  Computed once per field and kept
    on it (``field.local``).

    A field whose coefficients fall as 1 / r^2 is a constant table (r^2 O):

    >>> from prtkit.transfer.shadow_field import OcclusionField
    >>> r = np.array([1.0, 2.0])
    >>> c = np.tile((1 / r**2)[:, None, None, None], (1, 3, 4, 1)).astype(np.float32)
    >>> f = OcclusionField(np.zeros(3), 1.0, r, c)
    >>> local_table(f).shape, bool(np.allclose(local_table(f), 1.0))
    ((2, 3, 4, 1), True)
    """
    if field.local is None:
        s_count, t_count, p_count, n2 = field.coeffs.shape
        th = np.pi * np.arange(t_count) / (t_count - 1)
        ph = 2.0 * np.pi * np.arange(p_count) / p_count
        alpha, beta = frame_angles(np.cos(th)[:, None], np.sin(th)[:, None], np.cos(ph)[None], np.sin(ph)[None])
        rows = field.coeffs.astype(np.float64).reshape(s_count, t_count * p_count, n2)
        a = np.tile(np.broadcast_to(alpha, (t_count, p_count)).ravel(), s_count)
        b = np.tile(np.broadcast_to(beta, (t_count, p_count)).ravel(), s_count)
        # O(F w) is O rotated by F^T = Ry(0) Rx(-beta) Ry(-alpha).
        local = rotate_euler_yxy(rows.reshape(-1, n2), np.zeros_like(a), -b, -a).reshape(field.coeffs.shape)
        field.local = local * (np.asarray(field.radii, dtype=np.float64) ** 2)[:, None, None, None]
    return field.local


def grid_coordinates(points, center, radii, n_theta: int, n_phi: int):
    """Where ``points`` (N, 3) fall in a field's sample grid (the look-up of every field kind: occlusion, wavelet,
    source): distances d (N,) from ``center`` and directions u (N, 3) (+Y at the centre), the radii (S,) float64,
    the shell cell (i0, fx) linear in log r (clamped inside the first shell), the polar cell (j0, fy) and the
    azimuth cell (k0, k1, fz) wrapping around.

    >>> d, u, r, (i0, fx), (j0, fy), (k0, k1, fz) = grid_coordinates([[0.0, 2.0, 0.0]], np.zeros(3), [1.0, 4.0], 3, 4)
    >>> d.tolist(), i0.tolist(), fx.tolist(), j0.tolist(), fy.tolist()  # log 2 is half way to log 4; the pole
    ([2.0], [0], [0.5], [0], [0.0])
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    t_count, p_count = n_theta, n_phi
    radii = np.asarray(radii, dtype=np.float64)
    s_count = len(radii)
    q = p - center
    d = np.sqrt((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2])
    safe = d > 0.0
    u = np.where(safe[:, None], q / np.where(safe, d, 1.0)[:, None], np.array([0.0, 1.0, 0.0]))
    x = np.interp(np.log(np.maximum(d, radii[0])), np.log(radii), np.arange(s_count, dtype=np.float64))
    i0 = np.minimum(np.floor(x).astype(np.int64), s_count - 2)
    fx = x - i0
    y = np.arccos(np.clip(u[:, 1], -1.0, 1.0)) / np.pi * (t_count - 1)
    j0 = np.minimum(np.floor(y).astype(np.int64), t_count - 2)
    fy = y - j0
    z = np.mod(np.arctan2(u[:, 2], u[:, 0]), 2.0 * np.pi) / (2.0 * np.pi) * p_count
    k0f = np.floor(z)
    fz = z - k0f
    k0 = k0f.astype(np.int64) % p_count
    k1 = (k0 + 1) % p_count
    return d, u, radii, (i0, fx), (j0, fy), (k0, k1, fz)


def field_occlusion(field: OcclusionField, points) -> np.ndarray:
    """O (N, n^2) float64: the SH of the directions ``field``'s object blocks, at ``points`` (N, 3) of its frame.

    A field falling as 1 / r^2 is looked up exactly between the shells and beyond the last:

    >>> from prtkit.transfer.shadow_field import OcclusionField
    >>> r = np.array([1.0, 2.0])
    >>> c = np.tile((1 / r**2)[:, None, None, None], (1, 3, 4, 1)).astype(np.float32)
    >>> f = OcclusionField(np.zeros(3), 1.0, r, c)
    >>> field_occlusion(f, [[1.5, 0, 0], [0, 0, 4.0]])[:, 0].round(6).tolist()  # 1 / 1.5^2, 1 / 4^2
    [0.444444, 0.0625]
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    coeffs = local_table(field)
    s_count, t_count, p_count, n2 = coeffs.shape
    d, u, radii, (i0, fx), (j0, fy), (k0, k1, fz) = grid_coordinates(p, field.center, field.radii, t_count, p_count)
    out = np.zeros((len(p), n2))
    for di, wi in ((0, 1.0 - fx), (1, fx)):
        for dj, wj in ((0, 1.0 - fy), (1, fy)):
            for kk, wk in ((k0, 1.0 - fz), (k1, fz)):
                out += (wi * wj * wk)[:, None] * coeffs[i0 + di, j0 + dj, kk]
    alpha, beta = frame_angles(u[:, 1], np.sqrt(u[:, 0] * u[:, 0] + u[:, 2] * u[:, 2]), u[:, 0], u[:, 2])
    out = rotate_euler_yxy(out, alpha, beta, np.zeros_like(alpha))  # back from the query's frame F
    out /= (np.maximum(d, radii[0]) ** 2)[:, None]  # the table holds r^2 O: see local_table
    return out


def posed_occlusion(field: OcclusionField, points, rotation, translation, scale: float = 1.0) -> np.ndarray:
    """O (N, n^2) at ``points`` (N, 3) of a frame in which the blocker's point p sits at s R p + t, in that frame.

    rotation R (3, 3) proper orthogonal, translation t (3,), scale s > 0 (a node's uniform scale).

    The same 1 / r^2 field moved to (5, 0, 0) and scaled by 2: a point 3 from it is 1.5 from the object's centre:

    >>> from prtkit.transfer.shadow_field import OcclusionField
    >>> r = np.array([1.0, 2.0])
    >>> c = np.tile((1 / r**2)[:, None, None, None], (1, 3, 4, 1)).astype(np.float32)
    >>> f = OcclusionField(np.zeros(3), 1.0, r, c)
    >>> posed_occlusion(f, [[5.0, 3, 0]], np.eye(3), [5.0, 0, 0], 2.0).round(6).tolist()
    [[0.444444]]
    """
    r = np.asarray(rotation, dtype=np.float64)
    local = (np.asarray(points, dtype=np.float64) - np.asarray(translation, dtype=np.float64)) @ r / float(scale)
    occ = field_occlusion(field, local)
    rotated: np.ndarray = occ @ rotation_matrix(r, field.order).T
    return rotated


def product_rows(a: np.ndarray, b: np.ndarray, order: int) -> np.ndarray:
    """Row-wise SH products (N, n^2) of a, b (N, n^2), truncated to ``order`` (one BLAS product with Gaunt).

    The constant function 1 (sqrt(4 pi) in c_0) times any b is b:

    >>> one = np.array([[np.sqrt(4 * np.pi), 0, 0, 0]])
    >>> b = np.array([[0.5, 0.1, -0.2, 0.3]])
    >>> bool(np.allclose(product_rows(one, b, 2), b))
    True
    """
    n2 = order * order
    g = gaunt_tensor(order, order, order).reshape(n2 * n2, n2)
    out: np.ndarray = (a[:, :, None] * b[:, None, :]).reshape(len(a), n2 * n2) @ g
    return out


def field_visibility(points, blockers, order: int, chunk: int = 8192) -> np.ndarray:
    """The visibility V (N, n^2) at ``points`` (N, 3) of the receiver's frame: prod_j (1 - O_j).

    blockers : [(field, R, t, s), ...], each blocker posed in the receiver's frame as in
    :func:`posed_occlusion`; every field of ``order``.  With no blockers, V = 1 (sqrt(4 pi) in c_0).

    >>> field_visibility(np.zeros((2, 3)), [], 2).round(6).tolist()  # no blockers: V = 1
    [[3.544908, 0.0, 0.0, 0.0], [3.544908, 0.0, 0.0, 0.0]]
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n2 = order * order
    for field, *_ in blockers:
        if field.order != order:
            raise ValueError(f"blockers: a field of order {field.order} among order {order}")
    one = np.zeros(n2)
    one[0] = np.sqrt(4.0 * np.pi)
    vis = np.tile(one, (len(pts), 1))
    for s in range(0, len(pts), chunk):
        e = min(s + chunk, len(pts))
        v = None
        for field, rot, trans, scale in blockers:
            g = one - posed_occlusion(field, pts[s:e], rot, trans, scale)
            v = g if v is None else product_rows(v, g, order)
        if v is not None:
            vis[s:e] = v
    return vis


__all__ = ["field_occlusion", "field_visibility", "grid_coordinates", "posed_occlusion", "product_rows"]
