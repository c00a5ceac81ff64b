"""Reading back the viewer's file of a wavelet-shadow-fields scene (:mod:`.wavelet_fields_glb` writes it): the
``extras.prtkit_dynamic`` block with method ``"wavelet_fields"``, its fields, its sources (the lamps) and the meshes'
transfer rows, each checked, so that ``prtkit view`` refuses a malformed file in one line naming it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import sparse

from ...errors import InputError
from ...transfer.wavelet_field import WaveletOcclusionField
from ...transfer.wavelet_source_field import WaveletSourceField

METHOD = "wavelet_fields"


def _int(p: Path, value, what: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InputError(p, f"wavelet fields: {what} {value!r} is not an integer in {lo}..{hi}")
    return value


def _index(p: Path, value, what: str, count: int, name: str) -> int:
    """An index into the block's ``name`` list of ``count`` entries, or -1 (none)."""
    if isinstance(value, bool) or not isinstance(value, int) or not -1 <= value < count:
        raise InputError(
            p, f"wavelet fields: {what} {repr(value)[:32]} is not -1 or an index into the file's {count} {name}"
        )
    return value


def _floats(p: Path, value, what: str, count: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):  # OverflowError: a JSON integer beyond float64
        a = np.array([np.nan])
    if a.ndim != 1 or (count is not None and a.size != count) or not np.all(np.isfinite(a)):
        raise InputError(p, f"wavelet fields: {what} is not {count or 'a list of'} finite numbers")
    return a


def _integers(gltf, p: Path, value, what: str, count: int, cache: dict) -> np.ndarray:
    """:func:`_accessor` holding integers (a FLOAT accessor would be truncated into indices with exit 0)."""
    a = _accessor(gltf, p, value, what, count, cache)
    if a.dtype.kind not in "iu":
        raise InputError(p, f"wavelet fields: {what}: accessor {value} holds {a.dtype.name}, not integers")
    return a


def _accessor(gltf, p: Path, value, what: str, count: int, cache: dict) -> np.ndarray:
    from ...io.gltf import read_accessor

    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(gltf.accessors or []):
        raise InputError(p, f"wavelet fields: {what}: accessor {value!r} is not in the file")
    acc = gltf.accessors[value]
    if acc.type != "SCALAR" or acc.count != count:
        raise InputError(
            p, f"wavelet fields: {what}: accessor {value} holds {acc.count} {acc.type}, not {count} SCALAR"
        )
    a = read_accessor(gltf, p, value, cache)
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise InputError(p, f"wavelet fields: {what}: accessor {value} holds values that are not finite")
    return a


def _field(gltf, p: Path, d, what: str, n: int, cache: dict) -> WaveletOcclusionField:
    """One field entry (``what`` names it in errors: "field 2", "source 0 channel 1"), checked."""
    m = 6 * n * n
    if not isinstance(d, dict) or not isinstance(d.get("grid"), list) or len(d["grid"]) != 4:
        raise InputError(p, f"wavelet fields: {what} has no grid of 4 counts")
    s, t, q, k = (_int(p, x, f"{what} grid", 1, 1 << 16) for x in d["grid"])
    if s < 2 or t < 2 or k > m:
        raise InputError(p, f"wavelet fields: {what} grid {d['grid']} (at least 2 shells and 2 polar rows, K <= {m})")
    radii = _floats(p, d.get("radii"), f"{what} radii", s)
    if radii[0] <= 0 or np.any(np.diff(radii) <= 0):
        raise InputError(p, f"wavelet fields: {what} radii are not positive and increasing")
    center = _floats(p, d.get("center"), f"{what} center", 3)
    bound = d.get("bound")
    try:
        bad = isinstance(bound, bool) or not isinstance(bound, (int, float)) or not 0 < float(bound) < math.inf
    except OverflowError:  # a JSON integer beyond float64
        bad = True
    if bad or not isinstance(bound, (int, float)):  # (the second test for the type checker)
        raise InputError(p, f"wavelet fields: {what} bound {str(bound)[:32]} is not a positive number")
    count = s * t * q * k
    idx = _accessor(gltf, p, d.get("indices"), f"{what} indices", count, cache)
    val = _accessor(gltf, p, d.get("values"), f"{what} values", count, cache)
    if idx.dtype.kind not in "iu" or val.dtype.kind != "f":
        raise InputError(p, f"wavelet fields: {what}: indices must be integers and values floats")
    rows = idx.reshape(-1, k).astype(np.int64)
    if rows.size and (rows.min() < 0 or rows.max() >= m or (k > 1 and np.any(np.diff(rows, axis=1) <= 0))):
        raise InputError(p, f"wavelet fields: {what} indices are not ascending in 0..{m - 1} per sample")
    ind = rows.reshape(s, t, q, k).astype(np.int32)
    return WaveletOcclusionField(center, float(bound), radii, ind, val.reshape(s, t, q, k).astype(np.float32), n)


def _source(gltf, p: Path, d, j: int, n: int, cache: dict) -> WaveletSourceField:
    """Source ``j``: three channel fields of one grid, radii, centre and bound (the page poses them by one plan)."""
    chans = d.get("channels") if isinstance(d, dict) else None
    if not isinstance(chans, list) or len(chans) != 3:
        raise InputError(p, f"wavelet fields: source {j} has no 3 channels")
    got = [_field(gltf, p, c, f"source {j} channel {i}", n, cache) for i, c in enumerate(chans)]
    a = got[0]
    for c in got[1:]:
        same = c.indices.shape == a.indices.shape and np.array_equal(c.radii, a.radii)
        if not same or not np.array_equal(c.center, a.center) or c.bound != a.bound:
            raise InputError(p, f"wavelet fields: source {j}'s channels differ in grid, radii, centre or bound")
    return WaveletSourceField(got)


def read_wavelet_scene(
    path,
) -> tuple[dict, list[WaveletOcclusionField], list[sparse.csr_matrix], list[WaveletSourceField]]:
    """The ``extras.prtkit_dynamic`` block of a wavelet-fields scene, its distinct fields, each mesh's transfer
    rows (V, 6 N^2) (float64 of the stored float32) and its distinct sources (the lamps; [] for none), checked:
    InputError naming the file, in one line, for a malformed block (a size that is not a power of two, terms out
    of 1..6 N^2, a grid, radii or accessor that does not fit, indices out of range or not ascending, a source
    without 3 channels of one grid, a mesh's field or lamp out of range, a transfer of other vertices or
    columns).  A missing ``fields`` or ``sources`` list is an empty one (glTF writers drop empty lists: a scene
    where nothing casts or nothing emits), so a mesh naming a field or lamp of it is refused."""
    from ...io.gltf import load_gltf

    p = Path(path)
    gltf = load_gltf(p)
    info = (gltf.extras or {}).get("prtkit_dynamic") if isinstance(gltf.extras, dict) else None
    if not isinstance(info, dict) or info.get("method") != METHOD:
        raise InputError(p, f"not a dynamic scene with method {METHOD}")
    w = info.get("wavelet")
    if not isinstance(w, dict) or not isinstance(info.get("meshes"), list):
        raise InputError(p, "wavelet fields: the block has no wavelet block or meshes")
    # glTF writers (pygltflib, glTF-Transform) drop empty lists: no ``fields`` is a scene where nothing casts, no
    # ``sources`` one where nothing emits; a mesh that names a field or lamp is then refused below.
    for name in ("fields", "sources"):
        if not isinstance(w.get(name, []), list):
            raise InputError(p, f"wavelet fields: {name} is not a list")
    n = _int(p, w.get("size"), "size", 1, 64)
    if n & (n - 1):
        raise InputError(p, f"wavelet fields: size {n} is not a power of two")
    m = 6 * n * n
    _int(p, w.get("terms"), "terms", 1, m)
    _int(p, w.get("sub"), "sub", 1, 8)
    if w.get("weighting") != "area":
        raise InputError(p, f"wavelet fields: weighting {w.get('weighting')!r} is not area")
    cache: dict = {}
    fields = [_field(gltf, p, d, f"field {j}", n, cache) for j, d in enumerate(w.get("fields", []))]
    sources = [_source(gltf, p, d, j, n, cache) for j, d in enumerate(w.get("sources", []))]
    transfers = []
    for i, me in enumerate(info["meshes"]):
        if not isinstance(me, dict) or not isinstance(me.get("transfer"), dict):
            raise InputError(p, f"wavelet fields: mesh {i} has no transfer")
        v = _int(p, me.get("vertices"), f"mesh {i} vertices", 1, 1 << 26)
        _index(p, me.get("field", -1), f"mesh {i} field", len(fields), "fields")
        _index(p, me.get("lamp", -1), f"mesh {i} lamp", len(sources), "sources")
        tr = me["transfer"]
        ptr = _integers(gltf, p, tr.get("indptr"), f"mesh {i} transfer indptr", v + 1, cache).astype(np.int64)
        nnz = int(ptr[-1]) if ptr.size else 0
        if ptr[0] != 0 or np.any(np.diff(ptr) < 0) or np.any(np.diff(ptr) > m):
            raise InputError(p, f"wavelet fields: mesh {i} transfer indptr does not rise from 0 by at most {m}")
        cols = _integers(gltf, p, tr.get("columns"), f"mesh {i} transfer columns", nnz, cache).astype(np.int64)
        vals = _accessor(gltf, p, tr.get("values"), f"mesh {i} transfer values", nnz, cache)
        if cols.size and (cols.min() < 0 or cols.max() >= m):
            raise InputError(p, f"wavelet fields: mesh {i} transfer columns are not in 0..{m - 1}")
        transfers.append(sparse.csr_matrix((vals.astype(np.float64), cols, ptr), shape=(v, m)))
    return info, fields, transfers, sources


__all__ = ["METHOD", "read_wavelet_scene"]
