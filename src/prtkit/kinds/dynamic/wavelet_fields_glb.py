"""The viewer's file of a scene shadowed by wavelet shadow fields: ``prtkit animate SCENE --shadows fields --basis
wavelet -o OUT.glb`` (docs/dynamic.md, "Wavelet shadow fields"; docs/viewer.md, "Dynamic scenes").

The page (viewer/src/kinds/dynamic/dynamic_wavelet_gpu.ts) shades every frame on the GPU what
:func:`prtkit.kinds.dynamic.wavelet_fields.shade_frame_wavelet` computes, plus what the scene's lamps add
(:func:`prtkit.kinds.dynamic.wavelet_sources.shade_frame_wavelet_sources`) and their glow, so the file holds the
scene of :func:`prtkit.kinds.dynamic.animate_glb.dynamic_scene_glb` (nodes, meshes, animation, albedo, the lamps'
``_selfLight``) with the block's ``method`` ``"wavelet_fields"`` and ``wavelet`` = {``size`` N, ``terms`` K (the
light's terms per receiver frame), ``weighting`` ``"area"``, ``sub`` (sub-texels per side of the resampling),
``fields``: each distinct :class:`~prtkit.transfer.wavelet_field.WaveletOcclusionField` once, ``indices`` (S T P K,
UNSIGNED_INT, ascending per sample into 6 N^2) and ``values`` (S T P K, FLOAT) accessors, ``grid`` [S, T, P, K],
``radii`` (S), ``center`` (3), ``bound``; ``sources``: each distinct
:class:`~prtkit.transfer.wavelet_source_field.WaveletSourceField` once, as ``{"channels": [R, G, B]}``, each channel
a field entry of radiance (the three of one grid, radii, centre and bound)}; each mesh names its ``field`` (-1: it
casts nothing), its ``lamp`` (the index into ``sources``; -1: it emits nothing; not ``source``, which names
the SH page's source fields) and its ``transfer``: the receiver's own diffuse wavelet
transfer (white, Haar, 6 N^2 columns per vertex) as CSR accessors ``indptr`` (V + 1, UNSIGNED_INT), ``columns``
(nnz, UNSIGNED_INT), ``values`` (nnz, FLOAT).  The page inverse-transforms the fields' and sources' sample cubes and
the transfer rows once at load, as :func:`prtkit.relight.wavelet_lookup.pixel_samples` does (float32 on the GPU: no
half floats, no 8-bit, so no storage error beyond float32 rounding).

An empty ``fields`` (nothing casts: lamps and a floor, open sheets) or ``sources`` (nothing emits) is written as
``[]`` but not relied on: pygltflib and glTF-Transform drop empty lists, and the readers (this one and the page's)
take a missing list as an empty one.

:func:`~.wavelet_glb_read.read_wavelet_scene` reads the block back (what ``prtkit view`` checks), refusing a
malformed one in one line naming the file.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from .animate_glb import dynamic_scene_glb
from .wavelet_glb_read import METHOD, read_wavelet_scene

#: Sub-texels per side of the page's resampling (prtkit.relight.wavelet_field.RESAMPLE_SUB).
SUB = 2


def _field_entry(b, f) -> dict:
    return {
        "indices": b.add(np.ascontiguousarray(f.indices, np.uint32).ravel(), "SCALAR", 5125, None),
        "values": b.add(np.ascontiguousarray(f.values, np.float32).ravel(), "SCALAR", 5126, None),
        "grid": [int(x) for x in f.indices.shape],
        "radii": np.asarray(f.radii, float).tolist(),
        "center": np.asarray(f.center, float).tolist(),
        "bound": float(f.bound),
    }


def _check_source(src, n: int) -> None:
    c0 = src.channels[0]
    for c in src.channels:
        if c.size != n:
            raise ValueError(f"sources: a field of cube size {c.size} in a scene of cube size {n}")
        same = c.indices.shape == c0.indices.shape and np.array_equal(c.radii, c0.radii)
        if not same or not np.array_equal(c.center, c0.center) or float(c.bound) != float(c0.bound):
            raise ValueError("sources: a source's three channels are not of one grid, radii, centre and bound")


def wavelet_scene_glb(prepared, ws, terms: int, sources=None, self_light=None) -> bytes:
    """The .glb bytes of ``prepared`` (:class:`~prtkit.kinds.dynamic.scene.PreparedScene`) shadowed by ``ws``
    (:func:`~prtkit.kinds.dynamic.wavelet_fields.prepare_wavelet_fields`), K = ``terms`` light terms, lit too by
    ``sources`` (:func:`~prtkit.kinds.dynamic.wavelet_sources.prepare_wavelet_sources`: one per object, None for one
    that emits nothing; None: no lamps) with their ``self_light`` (V, 3) (module docstring).  ValueError for lists
    not one per object, a source of another cube size or whose channels differ in grid.

    >>> import tempfile, trimesh
    >>> from pathlib import Path
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> from prtkit.kinds.dynamic.wavelet_fields import prepare_wavelet_fields
    >>> from prtkit.transfer.wavelet_field import WaveletFieldOptions
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
    ...     ws = prepare_wavelet_fields(ps, WaveletFieldOptions(2, 8, shells=2, n_theta=3, n_phi=4), cache=False)
    ...     _ = (Path(d) / "v.glb").write_bytes(wavelet_scene_glb(ps, ws, 6))
    ...     info, fields, rows, lamps = read_wavelet_scene(Path(d) / "v.glb")
    >>> info["method"], info["wavelet"]["size"], fields[0].indices.shape, rows[0].shape, lamps
    ('wavelet_fields', 2, (2, 3, 4, 8), (12, 24), [])
    """
    n = int(ws.size)
    count = len(prepared.objects)
    if len(ws.fields) != count or len(ws.transfers) != count:
        raise ValueError(f"ws: expected one field and transfer per object ({count})")
    if not 1 <= int(terms) <= 6 * n * n:
        raise ValueError(f"terms: expected 1..{6 * n * n}, got {terms}")
    if sources is not None and len(sources) != count:
        raise ValueError(f"sources: expected one per object ({count}), got {len(sources)}")
    lamps = [None] * count if sources is None else list(sources)
    for src in lamps:
        if src is not None:
            _check_source(src, n)

    def extend(b, first: list[int]) -> dict:
        index: dict[int, int] = {}
        lamp_index: dict[int, int] = {}
        defs: list[dict] = []
        lamp_defs: list[dict] = []
        meshes = []
        for k in first:
            f, src = ws.fields[k], lamps[k]
            if f is not None and id(f) not in index:
                index[id(f)] = len(defs)
                defs.append(_field_entry(b, f))
            if src is not None and id(src) not in lamp_index:
                lamp_index[id(src)] = len(lamp_defs)
                lamp_defs.append({"channels": [_field_entry(b, c) for c in src.channels]})
            t = sparse.csr_matrix(ws.transfers[k])
            t.sort_indices()
            meshes.append(
                {
                    "field": index[id(f)] if f is not None else -1,
                    "lamp": lamp_index[id(src)] if src is not None else -1,
                    "transfer": {
                        "indptr": b.add(t.indptr.astype(np.uint32), "SCALAR", 5125, None),
                        "columns": b.add(t.indices.astype(np.uint32), "SCALAR", 5125, None),
                        "values": b.add(t.data.astype(np.float32), "SCALAR", 5126, None),
                    },
                }
            )
        block = {"size": n, "terms": int(terms), "weighting": "area", "sub": SUB, "fields": defs, "sources": lamp_defs}
        return {"method": METHOD, "meshes": meshes, "wavelet": block}

    return dynamic_scene_glb(prepared, extend=extend, self_light=self_light)


__all__ = ["METHOD", "SUB", "read_wavelet_scene", "wavelet_scene_glb"]
