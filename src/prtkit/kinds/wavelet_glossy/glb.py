"""The glossy wavelet bake's .glb (docs/format-bake.md, "Glossy wavelet bakes as .glb"): what the web viewer reads.

One node, one mesh, one primitive with POSITION, NORMAL, ``_prtkit_vertex`` and indices;
``meshes[0].extras.prtkit`` holds ``format`` ("prtkit-wavelet-glossy-bake"), ``version``, ``basis``
("wavelet_glossy"), ``mode``, ``meta``, ``transfer`` and ``brdf`` (the two extensions' names).  The primitive
carries two vendor extensions (in ``extensionsUsed``, not required: to any other reader a plain mesh):

* ``PRTKIT_wavelet_transfer``: the V R sparse rows exactly as a diffuse wavelet bake stores its transfer
  (:mod:`prtkit.kinds.wavelet.glb_transfer`) with ``channels`` = R and ``vertices`` = V, i.e. row
  v R + r (r = 0 the diffuse row when there is one, then the K BRDF terms) is "vertex v, channel r", so the
  rows follow the vertices through glTF tools by ``_prtkit_vertex`` as a wavelet bake's do;
* ``PRTKIT_wavelet_glossy``: ``rowsPerVertex`` R, ``diffuseRow``, ``brdfTerms`` K, ``brdfResolution`` M,
  ``diffuse`` and ``specular`` (3 linear values each), ``brdfSigma`` (every singular value, a JSON list) and the
  accessors ``brdfView`` and ``brdfLight`` (SCALAR FLOAT, K M M: the tables g_k and h_k of
  :class:`prtkit.transfer.separable_brdf.SeparableBRDF` on its paraboloid map, term-major, then rows t, then
  columns s); ``frameNormals`` (VEC3 FLOAT, V, numbered like ``_prtkit_vertex``): the normals the bake's frames
  were built from, exactly, so that a tool that quantises NORMAL (Draco, meshopt, quantize) does not turn them.

A compressed (CPCA) bake has no sparse rows: it is refused here in one line (view or relight its .npz).
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import cast

import numpy as np

from ...errors import InputError
from ...io.gltf import load_gltf, read_accessor
from ...transfer.separable_brdf import MAX_BRDF_TERMS, MAX_RESOLUTION, SeparableBRDF
from ...wavelet import BITS, SparseTransfer, check_cube_size
from ..wavelet.glb import json_int, load_bake_glb, read_bake_mesh, start_bake_glb, vertex_attribute, write_bake_glb
from ..wavelet.glb_transfer import (
    CONFIG_HINT,
    EXTENSION,
    VERTEX_ATTRIBUTE,
    add_transfer,
    follow_vertices,
    read_transfer,
    vertex_numbers,
)
from .model import (
    BASIS_WAVELET_GLOSSY,
    WAVELET_GLOSSY_FORMAT,
    WAVELET_GLOSSY_VERSION,
    WaveletGlossyBake,
    validate_wavelet_glossy,
)

GLOSSY_EXTENSION = "PRTKIT_wavelet_glossy"
_FLOAT = 5126


def save_wavelet_glossy_glb(path, bake: WaveletGlossyBake) -> None:
    """Write a glossy wavelet bake as .glb (layout in the module docstring), atomically and deterministically.

    A compressed bake is refused (InputError naming ``path``).

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh
    >>> from prtkit.transfer import BakeOptions
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_glossy_mesh(quad, BakeOptions(mode="unshadowed", quiet=True), brdf_terms=2,
    ...                              brdf_resolution=8, cube_size=4)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_glossy_glb(Path(d) / "g.glb", b)
    ...     back = load_wavelet_glossy_glb(Path(d) / "g.glb")
    >>> back.rows_per_vertex, bool(np.array_equal(back.transfer.values, b.transfer.values))
    (3, True)
    """
    import pygltflib as g

    validate_wavelet_glossy(bake, path)
    if bake.compressed is not None:
        raise InputError(path, "a compressed glossy wavelet bake has no sparse rows for a .glb: write it as .npz")
    t, b, r = bake.transfer, bake.brdf, bake.rows_per_vertex
    builder, attrs, indices = start_bake_glb(path, bake, t)
    add = builder.add
    # The V R rows as V vertices of R "channels": row = vertex * C + channel is exactly row v R + r, so the
    # wavelet kind's writer (and _prtkit_vertex, one number per mesh vertex) serves unchanged.
    as_channels = SimpleNamespace(
        size=t.size, bits=t.bits, channels=r, n_vertices=bake.n_vertices, nnz=t.nnz, indptr=t.indptr, rows=t.rows,
        values=t.values, step=t.step,
    )  # fmt: skip
    attrs[VERTEX_ATTRIBUTE], ext = add_transfer(builder, cast(SparseTransfer, as_channels))
    k, m = b.terms, b.resolution
    glossy = {
        "rowsPerVertex": r,
        "diffuseRow": bool(bake.diffuse_row),
        "brdfTerms": k,
        "brdfResolution": m,
        "diffuse": [float(x) for x in bake.diffuse],
        "specular": [float(x) for x in bake.specular],
        "brdfView": add(b.view_table.astype("<f4").reshape(-1, 1), "SCALAR", g.FLOAT, None),
        "brdfLight": add(b.light_table.astype("<f4").reshape(-1, 1), "SCALAR", g.FLOAT, None),
        "brdfSigma": [float(x) for x in b.sigma],
        # The frames (local_frames) have a seam at n.z = 0: a quantised NORMAL may cross it and turn the frame
        # half a turn about the normal, so the frames' own normals go where no tool quantises them.
        "frameNormals": add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, None),
    }
    meta = {**bake.meta, "basis": BASIS_WAVELET_GLOSSY, "cube_size": t.size, "bits": t.bits}
    info = {
        "format": WAVELET_GLOSSY_FORMAT,
        "version": WAVELET_GLOSSY_VERSION,
        "basis": BASIS_WAVELET_GLOSSY,
        "mode": bake.mode,
        "meta": meta,
        "transfer": EXTENSION,
        "brdf": GLOSSY_EXTENSION,
    }
    write_bake_glb(path, builder, attrs, indices, {EXTENSION: ext, GLOSSY_EXTENSION: glossy}, info)


def wavelet_glossy_glb_info(gltf) -> dict | None:
    """``meshes[0].extras.prtkit`` of a parsed glTF when it declares a glossy wavelet bake, else None."""
    mesh = (gltf.meshes or [None])[0]
    extras = getattr(mesh, "extras", None)
    info = extras.get("prtkit") if isinstance(extras, dict) else None
    if isinstance(info, dict) and (
        info.get("basis") == BASIS_WAVELET_GLOSSY or info.get("format") == WAVELET_GLOSSY_FORMAT
    ):
        return info
    return None


def is_wavelet_glossy_glb(path) -> bool:
    """True when the .glb declares a glossy wavelet bake (its JSON only is read)."""
    return wavelet_glossy_glb_info(load_gltf(Path(path))) is not None


def load_wavelet_glossy_glb(path) -> WaveletGlossyBake:
    """Read a glossy wavelet .glb of :func:`save_wavelet_glossy_glb`; one-line InputError naming the file otherwise."""
    return load_bake_glb(path, wavelet_glossy_glb_info, _read, "glossy wavelet", BASIS_WAVELET_GLOSSY)


def _colour(x, p: Path, name: str) -> tuple:
    if not isinstance(x, list) or len(x) != 3 or not all(isinstance(c, (int, float)) for c in x):
        raise InputError(p, f"{GLOSSY_EXTENSION}.{name}: expected 3 numbers")
    if not all(math.isfinite(c) and c >= 0 for c in x):
        raise InputError(p, f"{GLOSSY_EXTENSION}.{name}: expected 3 finite values >= 0, got {x}")
    return tuple(float(c) for c in x)


def _extensions(gltf, p: Path) -> tuple:
    prim = gltf.meshes[0].primitives[0]
    exts = prim.extensions if isinstance(prim.extensions, dict) else {}
    for name in (EXTENSION, GLOSSY_EXTENSION):
        if not isinstance(exts.get(name), dict):
            raise InputError(
                p, f"glossy wavelet data missing: the primitive has no {name} extension: a glTF tool without "
                f"prtkit's extensions dropped it ({CONFIG_HINT}); re-bake or use the .npz",
            )  # fmt: skip
    return prim, exts[EXTENSION], exts[GLOSSY_EXTENSION]


def _brdf(gltf, p: Path, ge: dict, cache: dict) -> SeparableBRDF:
    """The factored BRDF of extension ``ge``, each accessor checked before it is read."""
    k, m = json_int(ge["brdfTerms"]), json_int(ge["brdfResolution"])
    if not 1 <= k <= MAX_BRDF_TERMS or not 4 <= m <= MAX_RESOLUTION:
        raise InputError(p, f"{GLOSSY_EXTENSION}: brdfTerms {k} (1..{MAX_BRDF_TERMS}), brdfResolution {m} "
                            f"(4..{MAX_RESOLUTION})")  # fmt: skip
    tables = []
    for name in ("brdfView", "brdfLight"):
        index = json_int(ge[name])
        acc = gltf.accessors[index] if 0 <= index < len(gltf.accessors or []) else None
        if acc is None or acc.count != k * m * m or acc.type != "SCALAR" or acc.componentType != _FLOAT:
            got = "none" if acc is None else f"{acc.count} {acc.type} of componentType {acc.componentType}"
            raise InputError(p, f"{GLOSSY_EXTENSION}.{name}: accessor {index} holds {got}, expected {k * m * m} "
                                f"SCALAR of componentType {_FLOAT} (K M M)")  # fmt: skip
        tables.append(read_accessor(gltf, p, index, cache).astype(np.float32).reshape(k, m, m))
    sigma = ge["brdfSigma"]
    if not isinstance(sigma, list) or not k <= len(sigma) <= m * m:
        raise InputError(p, f"{GLOSSY_EXTENSION}.brdfSigma: expected a list of {k}..{m * m} singular values")
    if not all(isinstance(s, (int, float)) and not isinstance(s, bool) for s in sigma):
        raise InputError(p, f"{GLOSSY_EXTENSION}.brdfSigma: expected numbers")
    try:
        return SeparableBRDF(tables[0], tables[1], np.asarray(sigma, dtype=np.float64))
    except ValueError as exc:
        raise InputError(p, f"{GLOSSY_EXTENSION}: {exc}") from None


def _frame_normals(gltf, p: Path, index: int, v: int, cache: dict) -> np.ndarray:
    """The V normals (V, 3) the bake's frames were built from, numbered like ``_prtkit_vertex``."""
    acc = gltf.accessors[index] if 0 <= index < len(gltf.accessors or []) else None
    if acc is None or acc.count != v or acc.type != "VEC3" or acc.componentType != _FLOAT:
        got = "none" if acc is None else f"{acc.count} {acc.type} of componentType {acc.componentType}"
        raise InputError(p, f"{GLOSSY_EXTENSION}.frameNormals: accessor {index} holds {got}, expected {v} VEC3 "
                            f"of componentType {_FLOAT}")  # fmt: skip
    return read_accessor(gltf, p, index, cache)


def _read(gltf, p: Path, info: dict) -> WaveletGlossyBake:
    prim, ext, ge = _extensions(gltf, p)
    n, bits, rows_per = ext["cubeSize"], json_int(ext["bits"]), json_int(ext["channels"])
    mode, meta = info["mode"], info.get("meta") or {}
    try:
        n = check_cube_size(json_int(n))
    except ValueError as exc:
        raise InputError(p, f"{EXTENSION}.{exc}") from None
    if bits not in BITS or not isinstance(mode, str) or not mode or not isinstance(meta, dict):
        raise InputError(p, f"{EXTENSION}: bits {bits} (one of {BITS}), mode {mode!r}")
    d0, r = ge["diffuseRow"], json_int(ge["rowsPerVertex"])
    if not isinstance(d0, bool):
        raise TypeError(d0)
    brdf = _brdf(gltf, p, ge, {})
    if r != brdf.terms + int(d0) or rows_per != r:
        raise InputError(
            p, f"{GLOSSY_EXTENSION}.rowsPerVertex {r} and {EXTENSION}.channels {rows_per} must both be brdfTerms "
            f"{brdf.terms} + diffuseRow {int(d0)}",
        )  # fmt: skip
    diffuse, specular = _colour(ge["diffuse"], p, "diffuse"), _colour(ge["specular"], p, "specular")
    cache: dict = {}
    pos, nrm, idx, sim = read_bake_mesh(gltf, p, prim, "glossy wavelet", cache)
    v = json_int(ext["vertices"])
    # Read as V R rows of one channel (the reader's checks: counts, row indices, values), then matched to the
    # file's vertices: file vertex j gets rows ids[j] R + 0..R-1.
    t = read_transfer(gltf, p, {**ext, "vertices": v * r}, n, bits, 1, cache)
    raw_attrs, name = vertex_attribute(prim, ext)
    ids = vertex_numbers(gltf, p, raw_attrs, name, len(pos), v, cache)
    t = follow_vertices(t, (ids[:, None] * r + np.arange(r)[None, :]).reshape(-1), p)
    pos, nrm = (pos, nrm) if sim is None else sim.apply(pos, nrm)
    if "frameNormals" in ge:  # files before it: the frames from NORMAL
        nrm = _frame_normals(gltf, p, json_int(ge["frameNormals"]), v, cache)[ids]
    meta = {**meta, "basis": BASIS_WAVELET_GLOSSY, "cube_size": n, "bits": bits}
    bake = WaveletGlossyBake(
        pos.astype(np.float64), nrm.astype(np.float64), idx.astype(np.int64).reshape(-1, 3), t, brdf, diffuse,
        specular, d0, mode, meta,
    )  # fmt: skip
    return validate_wavelet_glossy(bake, p)


__all__ = [
    "GLOSSY_EXTENSION",
    "is_wavelet_glossy_glb",
    "load_wavelet_glossy_glb",
    "save_wavelet_glossy_glb",
    "wavelet_glossy_glb_info",
]
