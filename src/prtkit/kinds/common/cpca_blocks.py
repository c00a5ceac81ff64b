"""The CPCA-compressed form inside bake files: ``cpca_*`` members of an .npz, accessors of a .glb.

Layout in docs/compression.md and docs/format-bake.md.  Reading checks every
array against the others (:func:`prtkit.compress.validate_compressed`) before
a bake is built from it.
"""

from __future__ import annotations

import base64
import binascii

import numpy as np

from ...compress import CompressedTransfer, validate_compressed
from ...errors import InputError
from ...io.gltf import read_accessor
from ...limits import check_limit

_CPCA_FIELDS = ("labels", "weights", "means", "bases", "weight_scale", "mean_scale", "basis_scale")


def cpca_arrays(ct: CompressedTransfer) -> dict:
    """The ``compression``/``cpca_*`` members of a compressed .npz bake.

    Examples
    --------
    >>> from prtkit.compress import compress_transfer
    >>> ct = compress_transfer(np.random.default_rng(0).random((6, 1, 4)).astype(np.float32), 2, 1, bits=8)
    >>> m = cpca_arrays(ct)
    >>> str(m["compression"]), int(m["cpca_bits"]), m["cpca_shape"].tolist(), m["cpca_labels"].shape
    ('cpca', 8, [1, 4], (6,))
    """
    out = {"compression": np.array("cpca"), "cpca_bits": np.array(ct.bits), "cpca_shape": np.array(ct.shape)}
    for f in _CPCA_FIELDS:
        v = getattr(ct, f)
        if v is not None:
            out[f"cpca_{f}"] = v
    return out


def cpca_from_arrays(d: dict, p) -> CompressedTransfer:
    """The compressed transfer held by .npz members ``d`` of file ``p``; InputError if incomplete.

    Examples
    --------
    The members read back as the same compressed transfer; one missing is named:

    >>> from prtkit.compress import compress_transfer
    >>> ct = compress_transfer(np.random.default_rng(0).random((6, 1, 4)).astype(np.float32), 2, 1, bits=8)
    >>> back = cpca_from_arrays(cpca_arrays(ct), "b.npz")
    >>> bool(np.array_equal(back.decompress(), ct.decompress()))
    True
    >>> cpca_from_arrays({}, "b.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.npz: compressed bake is missing cpca_labels
    """
    try:
        ct = CompressedTransfer(
            labels=d["cpca_labels"],
            weights=d["cpca_weights"],
            means=d["cpca_means"],
            bases=d["cpca_bases"],
            shape=tuple(int(x) for x in d["cpca_shape"]),
            bits=int(d["cpca_bits"]),
            weight_scale=d.get("cpca_weight_scale"),
            mean_scale=d.get("cpca_mean_scale"),
            basis_scale=d.get("cpca_basis_scale"),
        )
    except KeyError as exc:
        raise InputError(p, f"compressed bake is missing {exc.args[0]}") from None
    return validate_compressed(ct, p)


def attribute(raw_attrs: dict, name: str, p, tools: str = "") -> int:
    """The accessor of attribute ``name`` of the bake's primitive, matched without regard to case.

    prtkit writes lowercase names (``_prt0``, the names three.js exposes); files
    written before used uppercase (``_PRT0``) and keep loading.  InputError
    naming the attribute when it is missing (``tools``: who is known to strip it).

    Examples
    --------
    >>> attribute({"_PRT0": 4, "POSITION": 0}, "_prt0", "b.glb")
    4
    >>> attribute({"POSITION": 0}, "_cpca_cluster", "b.glb")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.glb: attribute _cpca_cluster named in extras.prtkit is missing
    """
    if name in raw_attrs:
        return raw_attrs[name]
    folded = {k.lower(): v for k, v in raw_attrs.items()}
    if isinstance(name, str) and name.lower() in folded:
        return folded[name.lower()]
    raise InputError(p, f"attribute {name} named in extras.prtkit is missing{tools}")


_GLB_INT = {np.dtype(np.int8): 5120, np.dtype(np.int16): 5122, np.dtype(np.float32): 5126}
_GLB_DTYPE: dict[int, type[np.number]] = {5120: np.int8, 5122: np.int16, 5126: np.float32}
#: How a .glb stores 8/16-bit CPCA weights: "float" (the stored integers as FLOAT, the default: Blender,
#: three.js and gltf-transform keep them exactly) or "normalized" (signed normalized BYTE / SHORT, smaller;
#: Blender's importer drops them).
GLB_WEIGHTS = ("float", "normalized")
# Who is known to lose prtkit's compressed data, for the messages naming what is missing.
STRIPPERS = (
    " (a glTF tool dropped it: Blender's importer (5.0) keeps FLOAT custom attributes and drops signed "
    "BYTE/SHORT ones, which `prtkit compress --glb-weights normalized` writes; "
    "older prtkit files kept the cluster tables in accessors nothing references, "
    "which gltf-transform prune removes and its other commands renumber)"
)


def _table_blob(a: np.ndarray) -> dict:
    """A cluster table for extras: componentType, count and the little-endian bytes in base64."""
    a = np.ascontiguousarray(a.reshape(-1))
    return {"componentType": _GLB_INT[a.dtype], "count": int(a.size), "base64": base64.b64encode(a.tobytes()).decode()}


def _read_table(ref, gltf, p, cache, what: str) -> np.ndarray:
    """A cluster table: an extras blob (this layout) or, in files written before, an accessor index."""
    if isinstance(ref, dict):
        ctype, count, data = ref["componentType"], ref["count"], ref.get("base64", "")  # pygltflib drops ""
        if ctype not in _GLB_DTYPE or isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError(what)
        if not isinstance(data, str):
            raise TypeError(what)
        dtype = np.dtype(_GLB_DTYPE[int(ctype)]).newbyteorder("<")
        check_limit("array_bytes", count * 8, f"cluster table {what}", p)
        try:
            raw = base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError):
            raise InputError(p, f"cluster table {what} is not valid base64") from None
        if len(raw) != count * dtype.itemsize:
            raise InputError(p, f"cluster table {what} holds {len(raw)} bytes, its count says {count * dtype.itemsize}")
        return np.frombuffer(raw, dtype).astype(dtype.newbyteorder("="))
    try:
        return read_accessor(gltf, p, ref, cache)
    except InputError as exc:
        raise InputError(p, f"cluster table {what}: {exc.problem}{STRIPPERS}") from None


def glb_add_cpca(ct: CompressedTransfer, add, attrs: dict, g, weights: str = "float") -> dict:
    """Write CPCA data into a glb (docs/compression.md): the cluster and weight attributes, the tables in extras.

    Weights are VEC4 attributes.  ``weights="float"`` (default): FLOAT, holding the stored value itself (for
    8/16 bits the integer q, exact in float32).  ``"normalized"``: 8/16-bit weights as normalized BYTE / SHORT
    (value q / qmax, q recovered as round(value * qmax)), half or a quarter of the size, but Blender's
    importer drops signed integer attributes (docs/blender.md).  The cluster index is a FLOAT VEC4 (k, 0, 0,
    0): with every custom attribute VEC4, Blender 5.0's importer, which pairs custom attributes with their
    arrays in ``set`` order, imports the file under any hash seed.  The cluster tables are per cluster, not
    per vertex, so they go in ``extras`` as base64 blobs, which tools carry along (no accessor that nothing
    references: the validator reports no UNUSED_OBJECT and gltf-transform prune has nothing to remove).

    Examples
    --------
    The cluster index and each VEC4 of weights become attributes; the cluster tables go in the returned extras:

    >>> import pygltflib as g
    >>> from prtkit.compress import compress_transfer
    >>> ct = compress_transfer(np.random.default_rng(0).random((6, 1, 4)).astype(np.float32), 2, 3)
    >>> attrs = {}
    >>> info = glb_add_cpca(ct, lambda a, *args, **kw: a.shape, attrs, g)
    >>> sorted(attrs.values()), info["clusters"], info["pca"]
    ([(6, 4), (6, 4)], 2, 3)
    """
    if weights not in GLB_WEIGHTS:
        raise ValueError(f"weights: must be one of {GLB_WEIGHTS}, got {weights!r}")
    m = ct.n_components
    labels = np.zeros((ct.n_vertices, 4), np.float32)
    labels[:, 0] = ct.labels
    attrs["_prtcluster"] = add(labels, "VEC4", g.FLOAT, g.ARRAY_BUFFER)
    w = ct.weights
    pad = (-m) % 4
    if pad:
        w = np.hstack([w, np.zeros((len(w), pad), w.dtype)])
    normalized = weights == "normalized" and ct.bits != 32
    if not normalized:
        w = w.astype(np.float32)
    ctype = _GLB_INT[w.dtype]
    names = []
    for i in range(w.shape[1] // 4):
        names.append(f"_prtw{i}")
        col = np.ascontiguousarray(w[:, 4 * i : 4 * i + 4])
        attrs[names[-1]] = add(col, "VEC4", ctype, g.ARRAY_BUFFER, normalized=normalized)
    out = {
        "method": "cpca",
        "clusters": ct.n_clusters,
        "pca": m,
        "bits": ct.bits,
        "shape": list(ct.shape),
        "cluster_attribute": "_prtcluster",
        "weight_attributes": names,
        "layout": (
            "cluster_attribute: FLOAT VEC4 (cluster, 0, 0, 0) (SCALAR in older files); weights: the stored "
            "value (the integer q for 8/16 bits) as FLOAT, or q = round(attribute value * (2^(bits-1) - 1)) "
            "for normalized BYTE/SHORT attributes; means (K*D) and bases (K*M*D) row-major, scales: base64 "
            "little-endian blobs of componentType; value = stored * scale"
        ),
    }
    for key in ("means", "bases"):
        out[key] = _table_blob(getattr(ct, key))
    for key in ("weight_scale", "mean_scale", "basis_scale"):
        a = getattr(ct, key)
        if a is not None:
            out[key] = _table_blob(a.astype(np.float32))
    return out


#: Draco quantises a generic attribute over its range (glTF-Transform: 12 bits, a step of 254/4095 for 8-bit
#: weights): integers come back within step/2 and are rounded when that is provably below a half.
DRACO_INTEGER_SLACK = 0.1


def _draco_integers(values: np.ndarray, p, name: str) -> np.ndarray:
    """Integers stored as FLOAT and quantised by Draco, rounded back; InputError naming Draco when its step
    was too coarse to tell them apart (every value must lie within DRACO_INTEGER_SLACK of an integer)."""
    v = np.asarray(values, np.float64)
    if v.size and not np.max(np.abs(v - np.round(v))) <= DRACO_INTEGER_SLACK:
        raise InputError(
            p,
            f"attribute {name} was quantised by KHR_draco_mesh_compression too coarsely to recover its integers "
            "(compress it with more bits for generic attributes, or without Draco)",
        )
    return np.round(v)


def glb_read_cpca(info: dict, gltf, p, cache, raw_attrs, n_vertices) -> CompressedTransfer:
    """The compressed transfer described by ``extras.prtkit.compression`` of a .glb bake.

    Examples
    --------
    A compressed bake's .glb holds its CPCA form as written:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from prtkit.io.gltf import load_gltf
    >>> from prtkit.kinds.sh.compressed import compress_bake
    >>> from prtkit.kinds.sh.glb import save_glb
    >>> from prtkit.kinds.sh.model import Bake
    >>> t = np.random.default_rng(0).random((6, 1, 4)).astype(np.float32)
    >>> b = compress_bake(Bake(np.zeros((6, 3)), np.tile([0, 0, 1.0], (6, 1)), np.array([[0, 1, 2]]), t, 2, "x"), 2, 2)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_glb(Path(d) / "c.glb", b)
    ...     gltf = load_gltf(Path(d) / "c.glb")
    ...     prim = gltf.meshes[0].primitives[0]
    ...     attrs = {k: v for k, v in vars(prim.attributes).items() if v is not None}
    ...     ct = glb_read_cpca(gltf.meshes[0].extras["prtkit"]["compression"], gltf, Path(d) / "c.glb", {}, attrs, 6)
    >>> bool(np.array_equal(ct.labels, b.compressed.labels)), bool(np.allclose(ct.decompress(), b.transfer))
    (True, True)
    """
    try:
        k, m, bits, shape = int(info["clusters"]), int(info["pca"]), int(info["bits"]), tuple(info["shape"])
        d = int(np.prod(shape))
        labels = read_accessor(gltf, p, attribute(raw_attrs, info["cluster_attribute"], p, STRIPPERS), cache)
        labels = labels[:, 0] if labels.ndim == 2 else labels  # VEC4 (k, 0, 0, 0); SCALAR in older files
        draco = "KHR_draco_mesh_compression" in (gltf.extensionsUsed or [])
        if draco:
            labels = _draco_integers(labels, p, info["cluster_attribute"])
        dtype = np.float32 if bits == 32 else (np.int8 if bits == 8 else np.int16)
        cols = []
        for a in info.get("weight_attributes") or []:
            idx = attribute(raw_attrs, a, p, STRIPPERS)
            col = np.atleast_2d(read_accessor(gltf, p, idx, cache))
            if bits != 32 and gltf.accessors[idx].normalized is True:
                col = np.round(col * (2 ** (bits - 1) - 1))  # normalized q / qmax back to the integer q
            elif bits != 32 and draco:
                col = _draco_integers(col, p, a)
            elif bits != 32 and not np.all((col == np.round(col)) & (np.abs(col) <= 2 ** (bits - 1) - 1)):
                raise InputError(p, f"weight attribute {a} holds values that are not {bits}-bit integers")
            cols.append(col)
        weights = (np.hstack(cols)[:, :m] if cols else np.zeros((n_vertices, 0))).astype(dtype)
        means = _read_table(info["means"], gltf, p, cache, "means").reshape(k, d).astype(dtype)
        bases = _read_table(info["bases"], gltf, p, cache, "bases").reshape(k, m, d).astype(dtype)
        scales = {
            key: _read_table(info[key], gltf, p, cache, key).astype(np.float32)
            for key in ("weight_scale", "mean_scale", "basis_scale")
            if key in info
        }
        if "weight_scale" in scales:
            scales["weight_scale"] = scales["weight_scale"].reshape(k, m)
    except (KeyError, ValueError, TypeError, IndexError, OverflowError) as exc:
        raise InputError(p, f"compressed transfer block is incomplete or inconsistent ({type(exc).__name__})") from None
    if np.any(labels != np.round(labels)):
        raise InputError(p, "cluster attribute holds non-integer values")
    ct = CompressedTransfer(
        np.round(labels).astype(np.int64),
        weights,
        means,
        bases,
        shape,
        bits,
        weight_scale=scales.get("weight_scale"),
        mean_scale=scales.get("mean_scale"),
        basis_scale=scales.get("basis_scale"),
    )
    return validate_compressed(ct, p)


def decompress_checked(ct: CompressedTransfer, p) -> np.ndarray:
    """``ct.decompress()`` of a bake read from file ``p``, with its size checked first.

    The result is (V, *shape) float32: V and the shape come from the file, so
    their product is checked against the ``array_bytes`` limit before it is
    allocated (decompress itself works in chunks of vertices).

    Examples
    --------
    >>> from prtkit.compress import compress_transfer
    >>> t = np.random.default_rng(0).random((6, 1, 4)).astype(np.float32)
    >>> bool(np.allclose(decompress_checked(compress_transfer(t, 1, 4), "b.npz"), t, atol=1e-5))
    True
    """
    n, d = ct.n_vertices, int(np.prod(ct.shape))
    check_limit("array_bytes", n * d * 4, f"decompressed transfer ({n:,} vertices x {d:,})", p)
    return ct.decompress()
