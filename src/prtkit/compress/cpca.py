"""Clustered PCA (CPCA) of transfer, and rendering straight from the compressed form.

Sloan, Hall, Hart & Snyder 2003, "Clustered Principal Components for
Precomputed Radiance Transfer", SIGGRAPH 2003:

* every vertex's transfer, flattened to x (D,) (D = C * n^2 for vectors,
  C * n^4 for matrices), is approximated in its cluster k as
  x ~ m_k + sum_{j<M} w_j e_kj  (section 3, eq. 2);
* clusters come from iterative CPCA (section 3.1): start from a k-means (VQ)
  clustering, then repeat {per-cluster PCA; reassign every point to the
  cluster whose affine M-dimensional subspace reconstructs it best} until
  the assignment stops changing;
* exit radiance needs no decompression (section 4, eq. 4): per cluster, dot the
  light with the mean and with each principal vector once, (M + 1) * K dot
  products per frame, then per vertex only M multiply-adds per colour:
  B = (m_k . L) + sum_j w_j (e_kj . L).

PCA alone is the special case K = 1 and VQ alone is M = 0, so one
representation covers all three (and Sloan's comparison at equal cost).

Quantisation (``bits`` 8 or 16) stores weights, means and principal vectors as
signed integers with per-cluster scales (weights: one scale per cluster and
component); the scales fold into the per-cluster light products, so the
per-vertex cost is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..lights.checks import check_light
from ..relight.kernels import cpca as cpca_relight
from ..sh import order_of
from .params import ITERATIONS
from .pca import _check_data, pca

BITS = (8, 16, 32)


@dataclass
class CompressedTransfer:
    """Transfer compressed by CPCA.

    labels (N,) cluster of each vertex; weights (N, M) (float32, or int8/int16
    with weight_scale (K, M)); means (K, D) and bases (K, M, D) (float32, or
    integers with mean_scale (K,), basis_scale (K,)); shape = (C, ...) of one
    vertex's transfer (e.g. (3, 25) or (3, 25, 25)).

    Examples
    --------
    With no principal vectors (M = 0, pure VQ) every vertex is its cluster mean,
    and relighting is the mean dotted with the light.

    >>> import numpy as np
    >>> from prtkit.compress import CompressedTransfer
    >>> ct = CompressedTransfer(
    ...     labels=np.array([0, 1, 1]), weights=np.zeros((3, 0), np.float32),
    ...     means=np.array([[1.0, 0, 0, 0], [0.5, 0, 0, 0]], np.float32), bases=np.zeros((2, 0, 4), np.float32),
    ...     shape=(1, 4))
    >>> ct.n_vertices, ct.n_clusters, ct.n_components, ct.dim
    (3, 2, 0, 4)
    >>> ct.decompress()[:, 0, 0].tolist()
    [1.0, 0.5, 0.5]
    >>> L = np.zeros((4, 3))
    >>> L[0] = 2.0
    >>> ct.relight(L)[:, 0].tolist()
    [2.0, 1.0, 1.0]
    """

    labels: np.ndarray
    weights: np.ndarray
    means: np.ndarray
    bases: np.ndarray
    shape: tuple
    bits: int = 32
    weight_scale: np.ndarray | None = None
    mean_scale: np.ndarray | None = None
    basis_scale: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def n_clusters(self) -> int:
        return int(self.means.shape[0])

    @property
    def n_components(self) -> int:
        return int(self.bases.shape[1])

    @property
    def n_vertices(self) -> int:
        return int(self.labels.shape[0])

    @property
    def dim(self) -> int:
        return int(self.means.shape[1])

    # -- float views of the cluster data (small: K x (M+1) x D)
    def cluster_means(self) -> np.ndarray:
        m = self.means.astype(np.float32)
        return m if self.mean_scale is None else m * self.mean_scale[:, None]

    def cluster_bases(self) -> np.ndarray:
        b = self.bases.astype(np.float32)
        return b if self.basis_scale is None else b * self.basis_scale[:, None, None]

    def vertex_weights(self) -> np.ndarray:
        w = self.weights.astype(np.float32)
        return w if self.weight_scale is None else w * self.weight_scale[self.labels]

    def decompress(self, chunk: int = 4096) -> np.ndarray:
        """Reconstructed transfer (N, *shape) float32 (for checks; rendering does not need it).

        Vertices are reconstructed ``chunk`` at a time, so the per-vertex gather of
        bases (N x M x D) never exists whole: memory is the output plus one chunk.
        """
        n, d = self.n_vertices, int(np.prod(self.shape))
        means, bases, weights = self.cluster_means(), self.cluster_bases(), self.vertex_weights()
        out = np.empty((n, d), np.float32)
        for s in range(0, n, chunk):
            lab = self.labels[s : s + chunk]
            out[s : s + chunk] = means[lab] + np.einsum("nm,nmd->nd", weights[s : s + chunk], bases[lab])
        return out.reshape((n,) + tuple(self.shape))

    def cluster_light(self, light) -> tuple[np.ndarray, np.ndarray]:
        """Per-cluster light products: mean (K, 3) and principal vectors (K, M, 3), scales folded in.

        For vector transfer (C, n^2) and light (n^2, 3): the exit-radiance
        contribution of a unit weight.  This is the per-frame work of Sloan
        2003 eq. 4, done once per cluster rather than per vertex.
        """
        c, n2 = self.shape[0], self.shape[-1]
        if len(self.shape) != 2:
            raise ValueError("cluster_light: only vector transfer (C, n^2) is relit this way; matrices need a view")
        L = check_light(light, order_of(n2))

        def dot(v):  # v (..., C*n2) -> (..., 3), summed over k = 0..n2-1 in float64 in that order
            # (elementwise products and sums, not BLAS: the same bits on any CPU, and the kernel's too)
            lead = v.shape[:-1]
            v = np.ascontiguousarray(v.reshape(-1, c, n2).transpose(2, 1, 0), np.float64)  # (n2, C, rows)
            L64 = L.astype(np.float64)[:, :, None]  # (n2, 3, 1): long inner loops, broadcast over C = 1
            acc = v[0] * L64[0]
            for k in range(1, n2):
                acc += v[k] * L64[k]
            return acc.T.reshape(lead + (3,))

        both = dot(np.concatenate([self.cluster_means()[:, None], self.cluster_bases()], axis=1))  # one pass
        mean_l, basis_l = both[:, 0], both[:, 1:]
        if self.weight_scale is not None:
            basis_l = basis_l * self.weight_scale[:, :, None]
        return mean_l.astype(np.float32), basis_l.astype(np.float32)

    def _cluster_order(self):
        # Vertices grouped by cluster (computed once; the data is fixed while the light changes every frame),
        # so each cluster is one small contiguous product instead of a per-vertex gather of its vectors.
        key = (self.labels.ctypes.data, self.labels.shape, self.weights.ctypes.data)
        if getattr(self, "_order_key", None) != key:
            perm = np.argsort(self.labels, kind="stable")
            counts = np.bincount(self.labels, minlength=self.n_clusters)
            self._order = (
                perm,
                np.argsort(perm),
                np.concatenate([[0], np.cumsum(counts)]),
                np.ascontiguousarray(self.weights[perm], dtype=np.float32),
            )
            self._order_key = key
        return self._order

    def relight(self, light, cluster_order: bool = False) -> np.ndarray:
        """Exit radiance (N, 3) straight from the compressed form: M multiply-adds per colour per vertex.

        Rows are in the mesh's vertex order, or with ``cluster_order=True`` grouped by cluster
        (vertex ``cluster_permutation()[i]`` in row i) -- the order a renderer that sorts its
        vertex buffer by cluster uses (Sloan 2003 section 5), which skips the final reorder.

        Pure VQ (M = 0): cluster k's mean is e_k, so a vertex's radiance is light row k:

        >>> ct = CompressedTransfer(np.array([1, 0, 1]), np.zeros((3, 0)), np.eye(2, 4), np.zeros((2, 0, 4)), (1, 4))
        >>> L = np.outer([1.0, 2.0, 0.0, 0.0], [1.0, 1.0, 1.0])
        >>> ct.relight(L)[:, 0].tolist(), ct.relight(L, cluster_order=True)[:, 0].tolist()
        ([2.0, 1.0, 2.0], [1.0, 2.0, 2.0])
        """
        mean_l, basis_l = self.cluster_light(light)
        if not cluster_order:  # one fused pass in mesh order: a label and M weights read per vertex
            return cpca_relight(self.labels, self.weights, mean_l, basis_l)
        _, inv, starts, w = self._cluster_order()
        sorted_out = np.empty((self.n_vertices, 3), np.float32)
        for k in np.flatnonzero(np.diff(starts)):
            a, b = starts[k], starts[k + 1]
            np.dot(w[a:b], basis_l[k], out=sorted_out[a:b])
            sorted_out[a:b] += mean_l[k]
        return sorted_out if cluster_order else sorted_out[inv]

    def cluster_permutation(self) -> np.ndarray:
        """Vertex indices grouped by cluster (stable): the row order of ``relight(..., cluster_order=True)``.

        >>> ct = CompressedTransfer(np.array([1, 0, 1]), np.zeros((3, 0)), np.eye(2, 4), np.zeros((2, 0, 4)), (1, 4))
        >>> ct.cluster_permutation().tolist()
        [1, 0, 2]
        """
        return self._cluster_order()[0]

    def nbytes(self) -> int:
        """Stored size in bytes: labels, weights, cluster data and scales."""
        label_bytes = 1 if self.n_clusters <= 256 else (2 if self.n_clusters <= 65536 else 4)
        n = self.n_vertices * label_bytes + self.weights.size * self.weights.itemsize
        n += self.means.size * self.means.itemsize + self.bases.size * self.bases.itemsize
        for s in (self.weight_scale, self.mean_scale, self.basis_scale):
            if s is not None:
                n += s.size * 4
        return int(n)


# ---------------------------------------------------------------------------


def _kmeans(x: np.ndarray, k: int, seed: int) -> np.ndarray:
    from sklearn.cluster import KMeans

    km = KMeans(n_clusters=k, n_init=1, random_state=seed, max_iter=100)
    return km.fit_predict(x).astype(np.int64)


def _fit_clusters(x, labels, k, m):
    d = x.shape[1]
    means = np.zeros((k, d))
    bases = np.zeros((k, m, d))
    for c in range(k):
        pts = x[labels == c]
        if len(pts) == 0:
            continue
        r = pca(pts, m, method="svd")
        means[c] = r.mean
        bases[c] = r.components
    return means, bases


def _errors(x, means, bases, chunk=8192):
    """Squared reconstruction error (N, K) of every point in every cluster's affine subspace."""
    k, m, d = bases.shape
    flat = bases.reshape(k * m, d)
    pm = np.einsum("kmd,kd->km", bases, means)  # projections of the means
    mm = np.sum(means * means, axis=1)
    out = np.empty((x.shape[0], k))
    for s in range(0, x.shape[0], chunk):
        xs = x[s : s + chunk]
        xx = np.sum(xs * xs, axis=1)[:, None]
        d2 = xx - 2 * xs @ means.T + mm[None]
        if m:
            px = (xs @ flat.T).reshape(-1, k, m) - pm[None]
            d2 = d2 - np.sum(px * px, axis=2)
        out[s : s + chunk] = np.maximum(d2, 0.0)
    return out


def cpca(x, n_clusters: int, n_components: int, *, iterations: int = ITERATIONS, seed: int = 0, on_iteration=None):
    """Iterative CPCA of rows x (N, D).  Returns (labels (N,), means (K, D), bases (K, M, D), weights (N, M), info).

    K = 1 gives PCA; M = 0 gives VQ (k-means).  Deterministic for a given seed.
    on_iteration : called with no arguments after each of the (at most ``iterations``) refits, e.g. a
    progress bar's update; the result does not depend on it.

    Examples
    --------
    K = 1 is plain PCA: data on a line through a point is one mean and one direction,
    with weights that reconstruct it exactly.

    >>> import numpy as np
    >>> from prtkit.compress import cpca
    >>> t = np.linspace(-1.0, 1.0, 5)[:, None]
    >>> x = np.array([1.0, 2.0, 3.0]) + t * np.array([0.0, 0.6, 0.8])
    >>> labels, means, bases, weights, info = cpca(x, 1, 1)
    >>> labels.tolist(), means.shape, bases.shape, weights.shape
    ([0, 0, 0, 0, 0], (1, 3), (1, 1, 3), (5, 1))
    >>> bool(np.allclose(means[0] + weights @ bases[0], x)), bool(np.allclose(abs(bases[0, 0]), [0.0, 0.6, 0.8]))
    (True, True)
    """
    a = _check_data(x)
    n, d = a.shape
    k, m = int(n_clusters), int(n_components)
    if not 1 <= k <= n:
        raise ValueError(f"clusters: must be 1..{n} (the number of vertices), got {n_clusters!r}")
    if not 0 <= m <= d:
        raise ValueError(f"pca: must be 0..{d} (the transfer's length), got {n_components!r}")
    labels = _kmeans(a, k, seed) if k > 1 else np.zeros(n, np.int64)
    k = int(labels.max()) + 1
    history = []
    for _ in range(max(1, iterations)):
        means, bases = _fit_clusters(a, labels, k, m)
        if on_iteration is not None:
            on_iteration()
        if k == 1:
            err = _errors(a, means, bases)[:, 0]
            history.append(float(err.mean()))
            break
        e = _errors(a, means, bases)
        new = np.argmin(e, axis=1)
        err = e[np.arange(n), new]
        # An emptied cluster is re-seeded with the worst-reconstructed points (keeps K clusters busy).
        counts = np.bincount(new, minlength=k)
        for c in np.flatnonzero(counts == 0):
            worst = np.argsort(err)[::-1][: max(1, m + 1)]
            new[worst] = c
            err[worst] = 0.0
        history.append(float(e[np.arange(n), np.argmin(e, axis=1)].mean()))
        if np.array_equal(new, labels):
            break
        labels = new
    means, bases = _fit_clusters(a, labels, k, m)
    weights = np.einsum("nd,nmd->nm", a - means[labels], bases[labels]) if m else np.zeros((n, 0))
    info = {"iterations": len(history), "mse_history": history}
    return labels, means, bases, weights, info


def _quantise(v: np.ndarray, scale: np.ndarray, bits: int) -> np.ndarray:
    qmax = 2 ** (bits - 1) - 1
    dtype = np.int8 if bits == 8 else np.int16
    safe = np.where(scale > 0, scale, 1.0)
    return np.clip(np.round(v / safe * qmax), -qmax, qmax).astype(dtype)


def compress_transfer(
    transfer,
    clusters: int,
    pca_components: int,
    *,
    bits: int = 32,
    iterations: int = ITERATIONS,
    seed: int = 0,
    on_iteration=None,
) -> CompressedTransfer:
    """Compress transfer (N, C, ...) with CPCA; ``bits`` 32 (float), 16 or 8 (quantised).
    ``on_iteration``: see :func:`cpca`.

    Quantisation: a value v with scale s is stored as round(v / s * (2^(b-1) - 1));
    the error of each value is at most s / (2 (2^(b-1) - 1)).

    Examples
    --------
    Transfer that lies in two clusters of 2-dimensional subspaces is reproduced exactly by K = 2, M = 2:

    >>> import numpy as np
    >>> from prtkit.compress import compress_transfer
    >>> rng = np.random.default_rng(0)
    >>> basis = rng.normal(size=(2, 2, 9))  # per cluster: 2 directions in a 9-dimensional space
    >>> w = rng.normal(size=(200, 2))
    >>> t = np.einsum("nm,nmd->nd", w, basis[np.arange(200) % 2]) + 10 * (np.arange(200) % 2)[:, None]
    >>> ct = compress_transfer(t.reshape(200, 1, 9), clusters=2, pca_components=2)
    >>> bool(np.allclose(ct.decompress().reshape(200, 9), t, atol=1e-4))
    True
    """
    t = np.asarray(transfer)
    if t.ndim < 3:
        raise ValueError(f"transfer: expected (N, C, order**2) or (N, C, n2, n2), got shape {t.shape}")
    if bits not in BITS:
        raise ValueError(f"bits: must be one of {BITS}, got {bits!r}")
    n = t.shape[0]
    x = t.reshape(n, -1).astype(np.float64)
    from threadpoolctl import threadpool_limits

    # Many small per-cluster SVDs and matmuls: BLAS threads only spin here (measured 1.7x slower).
    with threadpool_limits(1, user_api="blas"):
        labels, means, bases, weights, info = cpca(
            x, clusters, pca_components, iterations=iterations, seed=seed, on_iteration=on_iteration
        )
    k, m = means.shape[0], bases.shape[1]
    lab_dtype = np.uint8 if k <= 256 else (np.uint16 if k <= 65536 else np.uint32)
    ct = CompressedTransfer(
        labels.astype(lab_dtype),
        weights.astype(np.float32),
        means.astype(np.float32),
        bases.astype(np.float32),
        tuple(t.shape[1:]),
        32,
        info=info,
    )
    if bits == 32:
        return ct
    qmax = 2 ** (bits - 1) - 1
    wscale = np.zeros((k, m), np.float32)
    if m:
        absw = np.abs(weights)
        for c in range(k):
            sel = labels == c
            if sel.any():
                wscale[c] = absw[sel].max(axis=0)
    wscale_v = wscale[labels] if m else np.zeros((n, 0))
    mscale = np.abs(means).max(axis=1).astype(np.float32)
    bscale = (np.abs(bases).reshape(k, -1).max(axis=1) if m else np.zeros(k)).astype(np.float32)
    ct.weights = _quantise(weights, wscale_v, bits) if m else np.zeros((n, 0), np.int8)
    ct.weight_scale = (wscale / qmax).astype(np.float32)
    ct.means = _quantise(means, mscale[:, None], bits)
    ct.mean_scale = (mscale / qmax).astype(np.float32)
    ct.bases = _quantise(bases, bscale[:, None, None], bits) if m else np.zeros((k, 0, x.shape[1]), np.int8)
    ct.basis_scale = (bscale / qmax).astype(np.float32)
    ct.bits = bits
    return ct


def validate_compressed(ct: CompressedTransfer, path="compressed") -> CompressedTransfer:
    """Reject out-of-range clusters or inconsistent shapes with an InputError naming ``path``.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.compress import CompressedTransfer, validate_compressed
    >>> ct = CompressedTransfer(np.array([0, 3]), np.zeros((2, 0)), np.zeros((1, 4)), np.zeros((1, 0, 4)), (1, 4))
    >>> validate_compressed(ct, "bake.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: bake.npz: cluster index out of range (labels 0..3, 1 clusters)
    """
    from ..errors import InputError

    k, m, d = ct.bases.shape if ct.bases.ndim == 3 else (-1, -1, -1)
    if ct.means.ndim != 2 or ct.means.shape[0] != k or ct.means.shape[1] != d or k < 1:
        raise InputError(path, f"cluster means {ct.means.shape} and bases {ct.bases.shape} do not agree")
    if int(np.prod(ct.shape)) != d:
        raise InputError(path, f"per-vertex shape {ct.shape} does not match the cluster vectors' length {d}")
    n = ct.labels.shape[0] if ct.labels.ndim == 1 else -1
    if n < 1 or ct.weights.shape != (n, m):
        raise InputError(path, f"weights {ct.weights.shape} do not match {n} vertices x {m} components")
    if ct.labels.size and (int(ct.labels.min()) < 0 or int(ct.labels.max()) >= k):
        raise InputError(
            path, f"cluster index out of range (labels {int(ct.labels.min())}..{int(ct.labels.max())}, {k} clusters)"
        )
    for name, s, want in (
        ("weight_scale", ct.weight_scale, (k, m)),
        ("mean_scale", ct.mean_scale, (k,)),
        ("basis_scale", ct.basis_scale, (k,)),
    ):
        if ct.bits != 32 and (s is None or s.shape != want):
            raise InputError(path, f"{name} missing or of the wrong shape for {ct.bits}-bit data")
    for name, a in (("weights", ct.weights), ("means", ct.means), ("bases", ct.bases)):
        if not np.all(np.isfinite(a)):
            raise InputError(path, f"{name} contain NaN or Inf")
    return ct
