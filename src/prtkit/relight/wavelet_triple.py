"""Relighting a shadowed wavelet bake with any material: triple-product wavelet integrals (Ng, Ramamoorthi &
Hanrahan 2004; docs/wavelet.md, "Triple products").

Per vertex with normal n, seen along wo (toward the eye), the exit radiance is

    B = D (1/pi) int L V max(n.w, 0) dw  +  S int L(w) V(w) F(wo, w) dw,

with F = f max(n.w, 0) the lobe of :func:`prtkit.transfer.separable_brdf.parse_separable_lobe` in the
vertex's local frame.  The first term is the bake's own dot product (its transfer is that integrand, albedo 1);
the second is the triple product of three Haar vectors (:func:`prtkit.wavelet.triple.shared_triple_product`):

* L: the light's K terms (mean radiance per texel);
* V: the visibility.  A shadowed bake stores T_p = 1/pi int_p V max(n.w, 0) dw, not V: V_p is recovered as
  T_p / (U_p / pi), U_p the unshadowed integral of the texel (:func:`prtkit.transfer.wavelet.unshadowed_cubes`,
  the bake's closed form), i.e. the cosine-weighted visible fraction of texel p, clipped to [0, 1] (the
  quantisation can step past it) and 0 below the horizon, where F vanishes too;
* rho: F integrated over each texel by a sub x sub midpoint rule (exact sub-texel solid angles), carrying the
  texel solid angles (the cubature of :mod:`prtkit.wavelet.haar`).

V and rho are Haar-transformed per vertex and cut to their ``terms`` largest coefficients (unweighted), as the
light is by its weighting; with every term kept the product is the texel sum of L V rho exactly.  rho is
computed per vertex at relight time (it depends on n and wo), so a new material costs no re-bake.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from ..lights.wavelet import SparseLight
from ..transfer.merl import MerlLobe
from ..transfer.separable_brdf import Lobe
from ..transfer.tangent_frames import local_frames, to_local
from ..transfer.wavelet import SUB_UNSHADOWED, unshadowed_cubes
from ..wavelet import SparseTransfer, check_cube_size, cube_to_wavelet, supersample, wavelet_to_cube
from ..wavelet.triple import shared_triple_product
from .glossy import view_directions
from .wavelet import relight_wavelet

#: Vertices per block: the dense per-vertex cubes of a block (6 N^2 floats each) stay small.
BLOCK = 64


def top_terms(coeffs: np.ndarray, terms: int | None) -> sparse.csr_matrix:
    """CSR (B, M) of the ``terms`` largest |coefficients| of each row of ``coeffs`` (B, M) (ties: the lower
    index), zeros dropped; ``terms`` None keeps every non-zero.

    Examples
    --------
    >>> import numpy as np
    >>> top_terms(np.array([[0.1, -3.0, 2.0, 0.0]]), 2).toarray().tolist()
    [[0.0, -3.0, 2.0, 0.0]]
    """
    x = np.asarray(coeffs, dtype=np.float64)
    if terms is not None and terms < x.shape[1]:
        keep = np.argsort(-np.abs(x), axis=1, kind="stable")[:, :terms]
        mask = np.zeros(x.shape, bool)
        np.put_along_axis(mask, keep, True, axis=1)
        x = np.where(mask, x, 0.0)
    return sparse.csr_matrix(x)


def brdf_cubes(lobe: Lobe | MerlLobe, normals, view, size: int, sub: int = 2) -> np.ndarray:
    """rho (B, 6 N^2): int over texel p of F(wo, w) dw per vertex, F the lobe in each vertex's local frame
    (normal ``normals`` (B, 3), unit view direction ``view`` (B, 3) toward the eye), sub x sub midpoint rule.

    Examples
    --------
    A Lambertian-like check: the Phong lobe of exponent 0 is 1/(2 pi) over the hemisphere, so rho sums to 1.

    >>> import numpy as np
    >>> rho = brdf_cubes(Lobe("phong", 0.0), [[0.0, 1.0, 0.0]], [[0.0, 1.0, 0.0]], 8)
    >>> round(float(rho.sum()), 2)
    1.0
    """
    n = check_cube_size(size)
    dirs, omega = supersample(n, sub)
    d, w = dirs.reshape(-1, 3), omega.reshape(6 * n * n, sub * sub)
    nrm = np.asarray(normals, dtype=np.float64)
    frames = local_frames(nrm)
    wo = to_local(frames, np.asarray(view, dtype=np.float64))
    out = np.empty((nrm.shape[0], 6 * n * n))
    for v in range(nrm.shape[0]):  # one vertex at a time: its frame turns every texel direction
        wi = to_local(frames[v : v + 1], d[None])[0]
        f = lobe(wo[v : v + 1], wi)[0].reshape(6 * n * n, sub * sub)
        out[v] = (f * w).sum(axis=1)
    return out


def visibility_cubes(transfer_rows, normals, size: int) -> np.ndarray:
    """V (B, 6 N^2) in [0, 1] from a shadowed bake's Haar transfer rows (B, 6 N^2) of albedo 1 (module docstring).

    Examples
    --------
    The unshadowed transfer U / pi of a normal gives V = 1 above its horizon and 0 below.

    >>> import numpy as np
    >>> from prtkit.wavelet import cube_to_wavelet
    >>> u = unshadowed_cubes(np.array([[0.0, 1.0, 0.0]]), 4) / np.pi
    >>> v = visibility_cubes(cube_to_wavelet(u.reshape(1, 6, 4, 4)), [[0.0, 1.0, 0.0]], 4)
    >>> sorted(set(np.round(v, 6).ravel().tolist()))
    [0.0, 1.0]
    """
    n = check_cube_size(size)
    t = np.asarray(transfer_rows, dtype=np.float64)
    pixels = wavelet_to_cube(t, n).reshape(t.shape[0], -1)
    u = unshadowed_cubes(np.asarray(normals, dtype=np.float64), n, SUB_UNSHADOWED) / np.pi
    out: np.ndarray = np.clip(np.divide(pixels, u, out=np.zeros_like(pixels), where=u > 0), 0.0, 1.0)
    return out


def relight_triple(
    transfer: SparseTransfer,
    light: SparseLight,
    lobe: Lobe | MerlLobe,
    normals,
    positions,
    eye,
    diffuse,
    specular,
    *,
    terms: int | None = None,
    sub: int = 2,
) -> np.ndarray:
    """Exit radiance (V, 3) float32 toward ``eye`` (3,) of a shadowed wavelet transfer (V rows, one channel,
    albedo 1) under a K-term ``light`` for the material D diffuse + S ``lobe`` (module docstring).

    terms : the V and rho terms kept per vertex (default: all); diffuse, specular : D and S, 3 linear values.
    Vertices are relit in blocks of :data:`BLOCK`; each vertex's sums do not depend on the block.

    Examples
    --------
    A vertex with unoccluded transfer, a constant light 1 and the Phong lobe of exponent 0 (1/(2 pi) on the
    hemisphere): S int F = S, plus D (1/pi) int cos = D.

    >>> import numpy as np
    >>> from prtkit.lights import cube_light
    >>> from prtkit.wavelet import sparse_from_dense
    >>> nrm = np.array([[0.0, 1.0, 0.0]])
    >>> t = sparse_from_dense(cube_to_wavelet((unshadowed_cubes(nrm, 8) / np.pi).reshape(1, 6, 8, 8))[:, None], 32)
    >>> light = cube_light(np.ones((6, 8, 8, 3))).all_terms()
    >>> b = relight_triple(t, light, Lobe("phong", 0.0), nrm, [[0.0, 0, 0]], [0.0, 5, 0], (0.2,) * 3, (0.5,) * 3)
    >>> np.round(b.astype(float), 2).tolist()
    [[0.7, 0.7, 0.7]]
    """
    n = transfer.size
    if transfer.channels != 1:
        raise ValueError(f"transfer: expected one channel (albedo 1), got {transfer.channels}")
    if light.size != n:
        raise ValueError(f"light: cube size {light.size} does not match the transfer's {n}")
    m = 6 * n * n
    nrm = np.asarray(normals, dtype=np.float64)
    view = view_directions(positions, eye)
    nv = transfer.n_vertices
    cols = np.repeat(np.arange(m), np.diff(transfer.indptr))
    vals = transfer.values.astype(np.float64) * transfer.step[transfer.rows].astype(np.float64)
    rows = sparse.csr_matrix((vals, (transfer.rows.astype(np.int64), cols)), shape=(nv, m))
    dense_light = np.zeros((3, m))
    dense_light[:, light.indices] = light.values.T
    spec = np.zeros((nv, 3))
    for lo in range(0, nv, BLOCK):
        hi = min(nv, lo + BLOCK)
        vis = visibility_cubes(rows[lo:hi].toarray(), nrm[lo:hi], n)
        vhat = top_terms(cube_to_wavelet(vis.reshape(-1, 6, n, n)), terms)
        rhat = top_terms(cube_to_wavelet(brdf_cubes(lobe, nrm[lo:hi], view[lo:hi], n, sub).reshape(-1, 6, n, n)), terms)
        spec[lo:hi] = shared_triple_product(dense_light, vhat, rhat, n)
    diff = relight_wavelet(transfer, light, backend="numpy").astype(np.float64)
    d = np.asarray(diffuse, dtype=np.float64).reshape(1, 3)
    s = np.asarray(specular, dtype=np.float64).reshape(1, 3)
    return (d * diff + s * spec).astype(np.float32)


__all__ = ["BLOCK", "brdf_cubes", "relight_triple", "top_terms", "visibility_cubes"]
