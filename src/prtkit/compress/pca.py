"""Principal component analysis of transfer vectors (the seed's chapter 4).

Two routes to the same subspace:

* ``method="eig"``: the covariance matrix C = (X - mean)^T (X - mean) / N and its
  eigendecomposition C u = lambda u, eigenvectors sorted by eigenvalue -- the
  derivation the seed walks through ("PCA(3)-(6)": the eigenvectors form an
  orthonormal matrix U, i.e. a rotation into the principal frame).
* ``method="svd"``: the SVD of the centred data, X - mean = U S V^T, whose right
  singular vectors are the same principal directions with lambda = S^2 / N;
  numerically better when D is large or the data nearly degenerate.

Each vector x (D,) is approximated by mean + sum_m w_m e_m with weights
w = E (x - mean); the discarded variance is the mean squared error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PCAResult:
    """mean (D,), components (M, D) orthonormal rows, explained_variance (M,) = eigenvalues,
    explained_ratio (M,) of the total variance, total_variance (float).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.compress import pca
    >>> x = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0], [2.0, 1.0]])
    >>> r = pca(x)
    >>> r.mean.tolist(), r.components.tolist()  # x spreads more than y
    ([1.0, 0.5], [[1.0, 0.0], [0.0, 1.0]])
    >>> bool(np.allclose(r.reconstruct(r.weights(x)), x))
    True
    """

    mean: np.ndarray
    components: np.ndarray
    explained_variance: np.ndarray
    explained_ratio: np.ndarray
    total_variance: float

    def weights(self, x) -> np.ndarray:
        """Coordinates (N, M) of x (N, D) in the principal frame.

        >>> r = PCAResult(np.array([1.0, 1.0]), np.array([[0.0, 1.0]]), np.ones(1), np.ones(1), 1.0)
        >>> r.weights([[5.0, 3.0], [1.0, -1.0]]).tolist()  # the y offsets from the mean
        [[2.0], [-2.0]]
        """
        return (np.asarray(x, dtype=float) - self.mean) @ self.components.T

    def reconstruct(self, w) -> np.ndarray:
        """Vectors (N, D) from weights (N, M).

        >>> r = PCAResult(np.array([1.0, 1.0]), np.array([[0.0, 1.0]]), np.ones(1), np.ones(1), 1.0)
        >>> r.reconstruct([[2.0], [0.0]]).tolist()
        [[1.0, 3.0], [1.0, 1.0]]
        """
        return self.mean + np.asarray(w, dtype=float) @ self.components


def _check_data(x, name="x") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"{name}: expected a non-empty 2-D array (N, D), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return a


def pca(x, n_components: int | None = None, method: str = "svd") -> PCAResult:
    """PCA of the rows of x (N, D); keeps ``n_components`` (default min(N, D)) directions.

    Components are sign-normalised (largest-magnitude entry positive) so the
    result is deterministic across methods and LAPACK builds.

    Examples
    --------
    The variances along x and y of this square grid are 1 and 1/4, and the two
    methods agree.

    >>> import numpy as np
    >>> from prtkit.compress import pca
    >>> x = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0], [2.0, 1.0]])
    >>> r = pca(x, method="eig")
    >>> np.round(r.explained_variance, 12).tolist(), np.round(r.explained_ratio, 12).tolist(), r.total_variance
    ([1.0, 0.25], [0.8, 0.2], 1.25)
    >>> bool(np.allclose(pca(x, 1, method="svd").components, r.components[:1]))
    True
    """
    a = _check_data(x)
    n, d = a.shape
    m = min(n, d) if n_components is None else int(n_components)
    if not 0 <= m <= d:
        raise ValueError(f"n_components: must be 0..{d}, got {n_components!r}")
    mean = a.mean(axis=0)
    c = a - mean
    total = float(np.sum(c * c) / n)
    if method == "eig":
        cov = c.T @ c / n
        vals, vecs = np.linalg.eigh(cov)
        order = np.argsort(vals)[::-1]
        vals, vecs = np.clip(vals[order], 0.0, None), vecs[:, order].T
    elif method == "svd":
        _, s, vt = np.linalg.svd(c, full_matrices=False)
        vals = s * s / n
        vecs = vt
        if vecs.shape[0] < m:  # fewer samples than components: pad with an orthonormal complement, to m rows
            # Only m columns (not an identity of d x d: 6.7 GiB for an order-10 RGB glossy matrix, d = 30,000);
            # Householder QR's first m columns depend on the first m columns alone, so this is the old complement.
            r = vecs.shape[0]
            q, _ = np.linalg.qr(np.vstack([vecs, np.eye(m - r, d)]).T)
            vecs = np.vstack([vecs, q.T[r:m]])
            vals = np.concatenate([vals, np.zeros(m - len(vals))])
    else:
        raise ValueError(f"method: unknown PCA method {method!r} (expected 'eig' or 'svd')")
    vecs = vecs[:m]
    vals = vals[:m]
    if m:
        flip = np.sign(vecs[np.arange(m), np.argmax(np.abs(vecs), axis=1)])
        vecs = vecs * np.where(flip == 0, 1.0, flip)[:, None]
    ratio = vals / total if total > 0 else np.zeros_like(vals)
    return PCAResult(mean, vecs, vals, ratio, total)
