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
