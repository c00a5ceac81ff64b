"""Dynamic scenes with wavelet shadow fields lit by shaped local lights: wavelet source radiance fields
(Zhou et al. 2005, sections 3.2, 4 and 5, in Haar wavelets).

The ``--basis wavelet`` twin of :mod:`prtkit.kinds.dynamic.sources`: the same sources (every mesh node with an
emissive triangle, :func:`~prtkit.kinds.dynamic.sources.scene_emission`), each source's radiance field baked
once in its own frame on the wavelet occlusion fields' grid
(:func:`prtkit.transfer.wavelet_source_field.bake_wavelet_source_field`), one per distinct mesh and emission,
cached beside the scene in ``<scene>.wsources.npz``: the layout of the wavelet-field cache
(:mod:`.wavelet_field_cache`, read back by its checked reader), one entry per colour channel under
``<key>:<c>``, the key a hash of the mesh, its emission and sides, and the options.

:func:`shade_frame_wavelet_sources` is what the sources add to a frame of
:func:`~prtkit.kinds.dynamic.wavelet_fields.shade_frame_wavelet`: for each receiver and each source other than
itself, the source's radiance cube looked up at the receiver's vertices and resampled into its frame, times
the visibility of every *other* object's wavelet field, summed with the receiver's own wavelet transfer over
the texels (:func:`prtkit.relight.wavelet_source_field.shade_wavelet_source`), times the albedo.  Not included,
as for SH sources: a source lighting itself and the glow of its own surface.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ...relight.wavelet_source_field import shade_wavelet_source
from ...transfer.wavelet_field import WaveletFieldOptions
from ...transfer.wavelet_source_field import WaveletSourceField, bake_wavelet_source_field
from .clip import added_radiance, object_poses, read_cache
from .scene import PreparedScene
from .sources import cached_sources, source_key
from .wavelet_field_cache import SOURCES_SUFFIX, OtherVersion, load_wavelet_fields_cache, wavelet_fields_npz
from .wavelet_fields import WaveletScene
from .wavelet_params import SOURCE_SUB


def wavelet_sources_cache_path(path) -> Path:
    """``<scene>.wsources.npz`` beside the scene.

    >>> wavelet_sources_cache_path("/data/room.glb").as_posix()
    '/data/room.wsources.npz'
    """
    p = Path(path)
    return p.with_name(p.stem + SOURCES_SUFFIX)


def _load(p: Path) -> dict:
    read = read_cache(p, load_wavelet_fields_cache, OtherVersion, "wavelet source fields")
    return {k: f for k, (f, _) in read.items()}


def prepare_wavelet_sources(
    prepared: PreparedScene,
    options: WaveletFieldOptions,
    cache: bool = True,
    threads: int | None = None,
    quiet: bool = True,
    emission: list | None = None,
) -> list[WaveletSourceField | None]:
    """Each object's wavelet source radiance field in node order (None for an object that emits nothing).

    options : the sampling, as the scene's wavelet occlusion fields take it (the same cube size), with at least
    :data:`~prtkit.kinds.dynamic.wavelet_params.SOURCE_SUB` rays per texel side.  With ``cache``
    the fields are read from and written to :func:`wavelet_sources_cache_path`; ``prepared.stats["sources"]``
    says "hit", "miss", "not written" or "none".  emission : :func:`~prtkit.kinds.dynamic.sources.scene_emission`'s
    list when the caller has read it (None: read here).  InputError naming the scene for a bad emissive material.
    """
    opt = options.check()
    opt = dataclasses.replace(opt, sub=max(opt.sub, SOURCE_SUB))
    return cached_sources(
        prepared,
        key_of=lambda mesh, emission, sides: "wavelet:" + source_key(mesh, emission, sides, opt),  # type: ignore[arg-type]
        bake=lambda mesh, emission, sides: bake_wavelet_source_field(
            mesh.positions, mesh.faces, emission, opt, sides, threads=threads
        ),
        layout=(wavelet_sources_cache_path(prepared.scene.path), _load, wavelet_fields_npz),
        channels=(lambda f: f.channels, WaveletSourceField),
        cache=cache,
        label="bake wavelet source fields",
        quiet=quiet,
        emission=emission,
    )


def shade_frame_wavelet_sources(
    prepared: PreparedScene, ws: WaveletScene, sources: list[WaveletSourceField | None], t: float
) -> np.ndarray:
    """The radiance (V, 3) the scene's sources add at time ``t``, every vertex in node order, shadowed by the
    other objects' wavelet fields ``ws.fields``; ValueError when a list's length is not one per object or a
    source's cube size is not ``ws.size``."""
    n = len(prepared.objects)
    if len(sources) != n or len(ws.fields) != n:
        raise ValueError(f"sources, ws.fields: expected one per object ({n})")
    for src in sources:
        if src is not None and src.size != ws.size:
            raise ValueError(f"sources: a field of cube size {src.size} in a scene of cube size {ws.size}")
    placed = object_poses(prepared, t)
    out = []
    for i, (o, (rot, trans, scale)) in enumerate(zip(prepared.objects, placed)):
        pts = o.mesh.positions
        b = np.zeros((len(pts), 3))
        # Object k in receiver i's frame: x_i = R_i^T (R_k s_k p + t_k - t_i) / s_i.
        pose = [(rot.T @ r, (tk - trans) @ rot / scale, sk / scale) for r, tk, sk in placed]
        for j, src in enumerate(sources):
            if src is None or j == i:
                continue
            blockers = [(f, *pose[k]) for k, f in enumerate(ws.fields) if k not in (i, j) and f is not None]
            b += shade_wavelet_source(ws.transfers[i], pts, o.mesh.normals, src, pose[j], blockers)
        out.append(b if o.albedo is None else b * o.albedo)
    return np.vstack(out)


def animate_wavelet_sources(
    prepared: PreparedScene, ws: WaveletScene, sources: list[WaveletSourceField | None], times, quiet: bool = True
) -> np.ndarray:
    """The radiance (F, V, 3) the sources add at every time of ``times`` (F,), to add to the frames of
    :func:`~prtkit.kinds.dynamic.wavelet_fields.animate_wavelet_fields`.  Zeros, at no cost, without sources."""
    if all(s is None for s in sources):
        return np.zeros((np.size(times), prepared.n_vertices, 3))
    shade = lambda t: shade_frame_wavelet_sources(prepared, ws, sources, t)  # noqa: E731
    return added_radiance(times, prepared.n_vertices, shade, "shade wavelet source fields", quiet)


__all__ = [
    "animate_wavelet_sources",
    "prepare_wavelet_sources",
    "shade_frame_wavelet_sources",
    "wavelet_sources_cache_path",
]
