"""Relighting CPCA-compressed glossy transfer matrices (Sloan, Hall, Hart & Snyder 2003, section 4).

:func:`prtkit.compress.compress_transfer` flattens any per-vertex shape, so a
matrix bake (V, C, n^2, n^2) compresses as vectors of length C n^4: in
cluster k, M(x) ~ M_k0 + sum_j w_j(x) M_kj.  Because shading is linear in
M L, the per-frame work follows Sloan 2003 eq. 4 with matrices:

1. per cluster, the mean and each principal matrix times the light, once:
   u_k0 = M_k0 L, u_kj = M_kj L (K (P + 1) matrix-vector products, n^2 x 3 each);
2. per vertex, the transferred-radiance vector M(x) L = u_k0 + sum_j w_j u_kj
   (P multiply-adds per SH coefficient and colour);
3. per vertex, the lobe at R and the clamped cosine at n (prtkit.relight.shade).

These functions take a :class:`prtkit.compress.cpca.CompressedTransfer`
whose per-vertex ``shape`` is (C, n^2, n^2); quantisation scales are folded
into the per-cluster products, as for vectors.
"""

from __future__ import annotations

import numpy as np

from ..lights.checks import check_light
from ..relight.glossy import shade, view_directions
from ..sh import order_of

__all__ = ["cluster_incident", "incident_radiance_compressed", "relight_compressed"]


def _matrix_shape(ct) -> tuple[int, int]:
    shape = tuple(ct.shape)
    if len(shape) != 3 or shape[0] not in (1, 3) or shape[1] != shape[2]:
        raise ValueError(f"compressed transfer: expected per-vertex matrices (C, n^2, n^2), got shape {shape}")
    return shape[0], shape[1]


def _times_light(m: np.ndarray, L: np.ndarray, c: int) -> np.ndarray:
    """m (..., C, n2, n2) times L (n2, 3) -> (..., 3, n2): colour k uses channel k (or 0 if C = 1)."""
    if c == 1:
        out = m[..., 0, :, :] @ L  # (..., n2, 3)
        return np.swapaxes(out, -1, -2)
    return np.stack([m[..., k, :, :] @ L[:, k] for k in range(3)], axis=-2)


def cluster_incident(ct, light) -> tuple[np.ndarray, np.ndarray]:
    """Per-cluster transferred-radiance vectors: mean (K, 3, n^2) and principal (K, P, 3, n^2), float32.

    The weights' quantisation scales are folded into the principal ones, so a
    vertex's M L is ``mean[k] + sum_j weights[v, j] * principal[k, j]`` with the
    stored (possibly integer) weights.

    Examples
    --------
    Identity matrices in one cluster (no components): the mean times the light is the light.

    >>> import numpy as np
    >>> from prtkit.compress import compress_transfer
    >>> from prtkit.compress.matrix import cluster_incident
    >>> ct = compress_transfer(np.broadcast_to(np.eye(4), (3, 1, 4, 4)).copy(), clusters=1, pca_components=0)
    >>> L = np.arange(12.0).reshape(4, 3)
    >>> mean, principal = cluster_incident(ct, L)
    >>> mean.shape, principal.shape, bool(np.allclose(mean[0], L.T))
    ((1, 3, 4), (1, 0, 3, 4), True)
    """
    c, n2 = _matrix_shape(ct)
    L = check_light(light, order_of(n2))
    k, p = ct.n_clusters, ct.n_components
    mean = _times_light(ct.cluster_means().reshape(k, c, n2, n2), L, c)
    basis = _times_light(ct.cluster_bases().reshape(k, p, c, n2, n2), L, c)
    if ct.weight_scale is not None:
        basis = basis * ct.weight_scale[:, :, None, None]
    return mean.astype(np.float32), basis.astype(np.float32)


def incident_radiance_compressed(ct, light) -> np.ndarray:
    """M(x) L for every vertex (N, 3, n^2) float32, from the per-cluster products (no decompression).

    Examples
    --------
    It equals the incident radiance of the decompressed matrices.

    >>> import numpy as np
    >>> from prtkit.compress import compress_transfer
    >>> from prtkit.compress.matrix import incident_radiance_compressed
    >>> from prtkit.relight import incident_radiance
    >>> M = np.random.default_rng(0).random((8, 1, 4, 4))
    >>> ct = compress_transfer(M, clusters=2, pca_components=2)
    >>> L = np.random.default_rng(1).random((4, 3))
    >>> I = incident_radiance_compressed(ct, L)
    >>> I.shape, bool(np.allclose(I, incident_radiance(ct.decompress(), L), atol=1e-5))
    ((8, 3, 4), True)
    """
    mean, basis = cluster_incident(ct, light)
    k, p = basis.shape[:2]
    n2 = mean.shape[-1]
    perm = ct.cluster_permutation()
    counts = np.bincount(ct.labels, minlength=k)
    starts = np.concatenate([[0], np.cumsum(counts)])
    w = np.asarray(ct.weights, dtype=np.float32)[perm]
    flat_basis = basis.reshape(k, p, 3 * n2)
    out = np.empty((ct.n_vertices, 3 * n2), np.float32)
    for c in np.flatnonzero(counts):
        a, b = starts[c], starts[c + 1]
        if p:
            np.dot(w[a:b], flat_basis[c], out=out[a:b])
            out[a:b] += mean[c].reshape(-1)
        else:
            out[a:b] = mean[c].reshape(-1)
    res = np.empty_like(out)
    res[perm] = out
    return res.reshape(ct.n_vertices, 3, n2)


def relight_compressed(ct, light, normals, positions, eye, material) -> np.ndarray:
    """Exit radiance (N, 3) toward ``eye`` of compressed glossy matrices (equal, to float rounding, to
    :func:`prtkit.relight.relight_glossy` of ``ct.decompress()``).

    Examples
    --------
    Equal to :func:`prtkit.relight.relight_glossy` of the decompressed matrices.

    >>> import numpy as np
    >>> from prtkit.compress import compress_transfer
    >>> from prtkit.compress.matrix import relight_compressed
    >>> from prtkit.lights import directional
    >>> from prtkit.relight import relight_glossy
    >>> from prtkit.transfer.material import GlossyMaterial
    >>> M = np.random.default_rng(0).random((4, 1, 4, 4))
    >>> ct = compress_transfer(M, clusters=1, pca_components=1)
    >>> n, p, m = np.tile([0.0, 1.0, 0.0], (4, 1)), np.eye(4, 3), GlossyMaterial()
    >>> L = directional([0, 1, 0], order=2)
    >>> a = relight_compressed(ct, L, n, p, [0, 3, 3], m)
    >>> bool(np.allclose(a, relight_glossy(ct.decompress(), L, n, p, [0, 3, 3], m), atol=1e-5))
    True
    """
    return shade(incident_radiance_compressed(ct, light), normals, view_directions(positions, eye), material)
