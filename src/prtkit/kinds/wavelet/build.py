"""Baking a mesh in the Haar-wavelet cube basis (Ng, Ramamoorthi & Hanrahan 2003; docs/wavelet.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...geometry.mesh import Mesh
from ...transfer import BakeOptions
from ...transfer.wavelet import DEFAULT_BITS, DEFAULT_CUBE_SIZE, bake_wavelet, default_rays
from .model import WaveletBake


def bake_wavelet_mesh(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    cube_size: int = DEFAULT_CUBE_SIZE,
    rays: int | None = None,
    bits: int = DEFAULT_BITS,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
) -> WaveletBake:
    """Bake ``mesh`` in the Haar-wavelet cube basis (docs/wavelet.md) and return the WaveletBake.

    options : mode (unshadowed | shadowed | interreflected), bounces, channels, seed, threads,
        max_distance, quiet (``order`` and ``rays`` are the SH baker's and not used).
    cube_size : N, a power of two; rays : rays per vertex (default 12 N^2); bits : 6, 7, 8, 16 or 32.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> b.transfer.n_coefficients, b.meta["basis"]
    (384, 'wavelet')
    """
    opt = (options or BakeOptions()).check()
    result = bake_wavelet(mesh, cube_size, opt, rays=rays, bits=bits, blockers=list(blockers), albedo=albedo)
    t = result.transfer
    meta: dict = {"basis": "wavelet", "cube_size": t.size, "bits": t.bits, "seed": opt.seed}
    meta["albedo"] = "override" if albedo is not None else ("mesh colours" if mesh.albedo is not None else "1")
    meta["bounces"] = opt.bounces if opt.mode == "interreflected" else 0
    meta["rays"] = 0 if opt.mode == "unshadowed" else (default_rays(t.size) if rays is None else int(rays))
    if source is not None:
        meta["source"] = Path(source).name
    meta["blockers"] = [Path(b).name for b in blocker_sources] if blocker_sources else [b.name for b in blockers]
    if opt.max_distance is not None:
        meta["max_distance"] = opt.max_distance
    bake = WaveletBake(mesh.positions, mesh.normals, mesh.faces, t, opt.mode, meta)
    bake.stats = dict(result.stats)
    return bake
