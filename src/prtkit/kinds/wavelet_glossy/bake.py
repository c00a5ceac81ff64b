"""Baking a mesh for glossy all-frequency relighting: separable BRDF x Haar wavelets (docs/wavelet.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ...geometry.mesh import Mesh
from ...transfer import BakeOptions
from ...transfer.merl import MerlLobe
from ...transfer.options import DEFAULT_LOBE
from ...transfer.separable_brdf import DEFAULT_BRDF_TERMS, DEFAULT_RESOLUTION, Lobe, factor_brdf, parse_separable_lobe
from ...transfer.trace_kernels import preload
from ...transfer.wavelet import DEFAULT_BITS, DEFAULT_CUBE_SIZE, default_rays
from ...transfer.wavelet_glossy import bake_wavelet_glossy
from .model import WaveletGlossyBake

# The material when none is given is the SH glossy bake's (DEFAULT_LOBE, owned by transfer.options).
DEFAULT_DIFFUSE = 0.5
DEFAULT_SPECULAR = 0.5


def colour(value, name: str) -> tuple:
    """1 or 3 values in 0..1 -> 3 floats; else ParameterError naming ``name``."""
    a = np.asarray(value, dtype=float).reshape(-1)
    a = np.repeat(a, 3) if a.size == 1 else a
    if a.size != 3 or not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        raise ParameterError(name, f"expected 1 or 3 values in 0..1, got {value!r}")
    return tuple(float(x) for x in a)


def bake_wavelet_glossy_mesh(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    lobe: Lobe | MerlLobe | str = DEFAULT_LOBE,
    diffuse=DEFAULT_DIFFUSE,
    specular=DEFAULT_SPECULAR,
    brdf_terms: int = DEFAULT_BRDF_TERMS,
    brdf_resolution: int = DEFAULT_RESOLUTION,
    cube_size: int = DEFAULT_CUBE_SIZE,
    rays: int | None = None,
    bits: int = DEFAULT_BITS,
    blockers: Sequence[Mesh] = (),
    block_vertices: int | None = None,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
) -> WaveletGlossyBake:
    """Factor ``lobe`` into ``brdf_terms`` separable terms and bake ``mesh``'s glossy wavelet transfer rows.

    options : mode (unshadowed | shadowed), seed, threads, max_distance, device, quiet.  lobe : a
    :class:`~prtkit.transfer.separable_brdf.Lobe` or ``"phong:E"``, ``"blinn:E"``, ``"halfway:E"``,
    ``"ward:ALPHA"``, ``"merl:FILE"`` (a measured BRDF, :mod:`prtkit.transfer.merl`: it holds the whole
    reflectance, so pass diffuse=0, specular=1 or its colour); diffuse / specular : D and S (1 or 3 values in
    0..1; D = 0 drops the diffuse row).

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_glossy_mesh(quad, BakeOptions(mode="unshadowed", quiet=True), lobe="phong:8",
    ...                              brdf_terms=2, brdf_resolution=8, cube_size=4)
    >>> b.rows_per_vertex, b.transfer.n_vertices, b.meta["material"]["lobe"]
    (3, 12, 'phong')
    """
    opt = (options or BakeOptions()).check()
    if isinstance(cube_size, int):  # a lower bound of the bake's strata: numba's import then overlaps the SVD
        preload(mesh.n_vertices * 6 * cube_size * cube_size)
    lb = parse_separable_lobe(lobe) if isinstance(lobe, str) else lobe
    d, s = colour(diffuse, "diffuse"), colour(specular, "specular")
    brdf = factor_brdf(lb, brdf_terms, brdf_resolution)
    d0 = max(d) > 0
    result = bake_wavelet_glossy(
        mesh, brdf, cube_size, opt, rays=rays, bits=bits, blockers=list(blockers), diffuse_row=d0,
        block_vertices=block_vertices,
    )  # fmt: skip
    t = result.transfer
    meta: dict = {"cube_size": t.size, "bits": t.bits, "seed": opt.seed}
    meta["material"] = {"type": "separable", **lb.to_meta(), "diffuse": list(d), "specular": list(s)}
    meta["brdf"] = {"terms": brdf.terms, "resolution": brdf.resolution, "frobenius_error": brdf.frobenius_error()}
    meta["rays"] = 0 if opt.mode == "unshadowed" else (default_rays(t.size) if rays is None else int(rays))
    if source is not None:
        meta["source"] = Path(source).name
    meta["blockers"] = [Path(b).name for b in blocker_sources] if blocker_sources else [b.name for b in blockers]
    if opt.max_distance is not None:
        meta["max_distance"] = opt.max_distance
    bake = WaveletGlossyBake(mesh.positions, mesh.normals, mesh.faces, t, brdf, d, s, d0, opt.mode, meta)
    bake.stats = dict(result.stats)
    return bake
