"""Write shared test vectors for the web viewer's JavaScript CPCA relighting (viewer/src/cpca.js).

    .venv/bin/python tools/make_cpca_vectors.py [-o viewer/tests/cpca_vectors.json]

Small random transfers compressed by :func:`prtkit.compress.compress_transfer` (1 and 3
channels, orders 2..4, 8, 16 and 32 bits, M = 0 (VQ), 1, 3, 5 and K = 1 (PCA) .. 4), each
with a random SH light and :meth:`CompressedTransfer.cluster_light`'s per-cluster products,
plus its labels and stored weights for the per-vertex texel layout.  The node test
viewer/tests/cpca.test.mjs compares clusterLight / clusterLightTexels / vertexTexels with
them to 1e-5 relative to the products' scale (tests/viewer/test_viewer.py regenerates the file in
a temporary folder first, so the comparison is always against the current Python code).
Deterministic: the same seed writes the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from prtkit.compress import compress_transfer

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "viewer" / "tests" / "cpca_vectors.json"
#: (channels, order, clusters, pca, bits)
CASES = [
    (3, 4, 4, 4, 8),
    (3, 4, 4, 4, 32),
    (3, 4, 3, 5, 16),
    (1, 3, 2, 3, 8),
    (1, 3, 4, 1, 32),
    (3, 2, 1, 3, 16),
    (3, 3, 4, 0, 8),
    (1, 4, 3, 0, 32),
    (3, 3, 2, 5, 32),
    (1, 2, 2, 2, 16),
]


def _list(a):
    return None if a is None else np.asarray(a).reshape(-1).tolist()


def build(seed: int = 0, n_vertices: int = 40) -> dict:
    rng = np.random.default_rng(seed)
    cases = []
    for channels, order, k, m, bits in CASES:
        n2 = order * order
        # Smooth-ish transfer around a few centres, so the clusters mean something.
        centres = rng.normal(size=(k, channels, n2))
        t = centres[rng.integers(0, k, n_vertices)] + 0.2 * rng.normal(size=(n_vertices, channels, n2))
        ct = compress_transfer(t.astype(np.float32), k, m, bits=bits, seed=seed)
        light = rng.normal(size=(n2, 3)).astype(np.float32)
        mean_l, basis_l = ct.cluster_light(light)
        cases.append(
            {
                "channels": channels,
                "order": order,
                "clusters": ct.n_clusters,
                "pca": ct.n_components,
                "bits": bits,
                "labels": ct.labels.tolist(),
                "weights": _list(ct.weights),
                "means": _list(ct.means),
                "bases": _list(ct.bases),
                "weight_scale": _list(ct.weight_scale),
                "mean_scale": _list(ct.mean_scale),
                "basis_scale": _list(ct.basis_scale),
                "light": light.tolist(),
                "mean_light": mean_l.tolist(),
                "basis_light": basis_l.tolist(),
            }
        )
    return {
        "description": "prtkit.compress.cpca.CompressedTransfer.cluster_light reference vectors for "
        "viewer/src/cpca.js (written by tools/make_cpca_vectors.py)",
        "layout": "means K*D, bases K*M*D, weights V*M stored values (row-major, D = C*order^2); scales "
        "weight_scale K*M, mean_scale K, basis_scale K or null for 32 bits; light rows k of RGB; "
        "mean_light (K, 3), basis_light (K, M, 3)",
        "seed": seed,
        "tolerance": 1e-5,
        "cases": cases,
    }


def main(argv=None) -> int:
    from _vectors import vectors_main

    return vectors_main(
        __doc__.splitlines()[0], DEFAULT_OUT, build, lambda doc: f"{len(doc['cases'])} compressed transfers", argv
    )


if __name__ == "__main__":
    raise SystemExit(main())
