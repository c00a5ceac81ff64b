"""The compressed form of a bake: a Bake whose transfer is held as CPCA (Sloan, Hall, Hart & Snyder 2003).

A compressed Bake keeps only its baked mode; ``bake.compressed`` is what files
store and what relighting and rendering use; ``bake.transfer`` is its
decompression, for code that wants plain vectors (docs/compression.md).
"""

from __future__ import annotations

from ...compress import ITERATIONS, compress_transfer
from .model import Bake


def compress_bake(
    bake: Bake,
    clusters: int,
    pca: int,
    *,
    bits: int = 32,
    iterations: int = ITERATIONS,
    seed: int = 0,
    on_iteration=None,
) -> Bake:
    """The CPCA-compressed form of ``bake`` (``clusters`` K, ``pca`` M vectors per cluster, ``bits`` 8|16|32).

    Its ``meta["compression"]`` records the parameters; the other metadata are the bake's.

    Examples
    --------
    One cluster and as many PCA vectors as values per vertex reproduce the transfer; the parameters go in ``meta``.

    >>> import numpy as np
    >>> t = np.random.default_rng(0).random((6, 1, 4)).astype(np.float32)
    >>> b = Bake(np.zeros((6, 3)), np.tile([0, 0, 1.0], (6, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> c = compress_bake(b, clusters=1, pca=4)
    >>> c.meta["compression"]["clusters"], bool(np.allclose(c.transfer, t, atol=1e-5))
    (1, True)
    >>> compress_bake(b, clusters=7, pca=1)
    Traceback (most recent call last):
    ...
    ValueError: clusters: must be 1..6 (the bake's vertices), got 7
    """
    if bake.compressed is not None:
        raise ValueError("bake: is already compressed; compress the original bake")
    if not 1 <= clusters <= bake.n_vertices:
        raise ValueError(f"clusters: must be 1..{bake.n_vertices} (the bake's vertices), got {clusters}")
    d = bake.transfer[0].size
    if not 0 <= pca <= d:
        raise ValueError(f"pca: must be 0..{d} (the transfer's values per vertex), got {pca}")
    ct = compress_transfer(
        bake.transfer, clusters, pca, bits=bits, iterations=iterations, seed=seed, on_iteration=on_iteration
    )
    meta = dict(
        bake.meta,
        compression={
            "method": "cpca",
            "clusters": ct.n_clusters,
            "pca": ct.n_components,
            "bits": ct.bits,
            "iterations": ct.info["iterations"],
            "seed": seed,
        },
    )
    dense = ct.decompress()
    return Bake(
        bake.positions,
        bake.normals,
        bake.faces,
        dense,
        bake.order,
        bake.mode,
        {bake.mode: dense},
        meta,
        bake.convention,
        ct,
    )
