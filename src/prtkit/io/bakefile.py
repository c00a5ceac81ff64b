"""Bake files: ``.npz`` and ``.glb`` holding per-vertex PRT transfer (docs/format-bake.md).

Both formats hold the mesh (positions, normals, faces), the transfer of the
baked mode (V, C, order**2) float32 -- or, for a glossy bake, transfer
matrices (V, C, order**2, order**2) with ``meta["material"]`` (docs/glossy.md) --
and the metadata; optional extra
transfer sets (e.g. the shadowed set of an interreflected bake) ride along
under their mode names.  Writes are atomic and byte-for-byte deterministic.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, PrtkitError
from .atomic import atomic_path

#: Names the SH convention of every prtkit file (docs/conventions.md).
CONVENTION = "prtkit-sh-v1"
FORMAT = "prtkit-bake"
VERSION = 1
BAKE_SUFFIXES = (".npz", ".glb")


@dataclass
class Bake:
    """A baked mesh.

    positions (V, 3), normals (V, 3), faces (F, 3) int, transfer (V, C, order**2)
    float32 for ``mode``; ``sets`` maps mode names to further (V, C, order**2)
    arrays (always including ``mode`` itself).  ``meta`` holds the rest
    (bounces, rays, seed, albedo source ...).  A glossy bake holds transfer
    matrices (V, C, order**2, order**2) instead and ``meta["material"]``
    (prtkit.transfer.glossy.GlossyMaterial.to_meta; docs/glossy.md).
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    transfer: np.ndarray
    order: int
    mode: str
    sets: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    convention: str = CONVENTION
    #: Set for a file written by ``prtkit compress``: the CPCA form, which relighting uses directly;
    #: ``transfer`` then holds its decompression (for renderers that want plain vectors).
    compressed: object | None = None

    @property
    def channels(self) -> int:
        return int(self.transfer.shape[1])

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    def transfer_set(self, name: str | None = None) -> np.ndarray:
        if name is None or name == self.mode:
            return self.transfer
        if name not in self.sets:
            raise PrtkitError(f"transfer set {name!r} is not in this bake (it holds: {', '.join(self.sets)})")
        return self.sets[name]


# ---------------------------------------------------------------------------
# validation


def is_matrix_bake(bake: Bake) -> bool:
    """True for glossy bakes: transfer matrices (V, C, n^2, n^2) with ``meta["material"]`` (docs/glossy.md)."""
    mat = (bake.meta or {}).get("material")
    return np.ndim(bake.transfer) == 4 or (isinstance(mat, dict) and mat.get("type") == "glossy")


def validate(bake: Bake, path="bake") -> Bake:
    """Check shapes and values; raise InputError naming ``path``."""
    v = bake.positions.shape[0] if bake.positions.ndim == 2 else -1
    if bake.positions.ndim != 2 or bake.positions.shape[1] != 3 or v == 0:
        raise InputError(path, f"positions must be (V, 3), got {bake.positions.shape}")
    if bake.normals.shape != bake.positions.shape:
        raise InputError(path, f"normals {bake.normals.shape} do not match positions {bake.positions.shape}")
    if bake.faces.ndim != 2 or bake.faces.shape[1] != 3:
        raise InputError(path, f"faces must be (F, 3), got {bake.faces.shape}")
    if bake.faces.size and (bake.faces.min() < 0 or bake.faces.max() >= v):
        raise InputError(path, "face index out of range")
    if not isinstance(bake.order, (int, np.integer)) or not 1 <= bake.order <= 32:
        raise InputError(path, f"order must be 1..32, got {bake.order!r}")
    glossy = is_matrix_bake(bake)
    if glossy:
        from ..transfer.glossy import GlossyMaterial

        try:
            GlossyMaterial.from_meta(bake.meta.get("material"))
        except ValueError as exc:
            raise InputError(path, f"matrix transfer needs a glossy material in meta: {exc}") from None
    n2 = bake.order**2
    for name, t in {bake.mode: bake.transfer, **bake.sets}.items():
        if glossy:
            if t.ndim != 4 or t.shape[0] != v or t.shape[1] not in (1, 3) or t.shape[2:] != (n2, n2):
                raise InputError(
                    path, f"transfer set {name!r} has shape {t.shape}, expected matrices ({v}, 1|3, {n2}, {n2})"
                )
        elif t.ndim != 3 or t.shape[0] != v or t.shape[1] not in (1, 3) or t.shape[2] != n2:
            raise InputError(path, f"transfer set {name!r} has shape {t.shape}, expected ({v}, 1|3, {n2})")
        if not np.all(np.isfinite(t)):
            raise InputError(path, f"transfer set {name!r} contains NaN or Inf")
    if bake.convention != CONVENTION:
        raise InputError(path, f"unknown SH convention {bake.convention!r} (expected {CONVENTION!r})")
    return bake


# ---------------------------------------------------------------------------
# npz


def _deterministic_npz(arrays: dict[str, np.ndarray]) -> bytes:
    # numpy.savez stamps the current time into the zip; a fixed date keeps output bytes reproducible.
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asanyarray(arr), allow_pickle=False)
            zf.writestr(info, b.getvalue())
    return buf.getvalue()


def save_npz(path, bake: Bake) -> None:
    validate(bake, path)
    arrays = {
        "format": np.array(FORMAT),
        "version": np.array(VERSION),
        "convention": np.array(bake.convention),
        "positions": bake.positions.astype(np.float32),
        "normals": bake.normals.astype(np.float32),
        "faces": bake.faces.astype(np.uint32),
        "transfer": bake.transfer.astype(np.float32),
        "order": np.array(bake.order),
        "mode": np.array(bake.mode),
        "meta": np.array(json.dumps(bake.meta, sort_keys=True)),
    }
    for key in ("bounces", "rays", "seed"):
        if key in bake.meta:
            arrays[key] = np.array(bake.meta[key])
    if bake.compressed is not None:
        del arrays["transfer"]
        arrays.update(_cpca_arrays(bake.compressed))
    else:
        for name, t in bake.sets.items():
            if name != bake.mode:
                arrays[f"transfer_{name}"] = t.astype(np.float32)
    data = _deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def load_npz(path) -> Bake:
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(p, f"cannot read bake file ({type(exc).__name__})") from None
    compressed = None
    if "cpca_labels" in d:
        compressed = _cpca_from_arrays(d, p)
        d["transfer"] = compressed.decompress()
    missing = [k for k in ("positions", "normals", "faces", "transfer", "order", "mode") if k not in d]
    if missing:
        raise InputError(p, f"not a prtkit bake: missing {', '.join(missing)}")
    try:
        meta = json.loads(str(d["meta"])) if "meta" in d else {}
    except json.JSONDecodeError:
        raise InputError(p, "metadata is not valid JSON") from None
    for key in ("bounces", "rays", "seed"):
        if key in d:
            meta.setdefault(key, int(d[key]))
    mode = str(d["mode"])
    sets = {k[len("transfer_") :]: d[k] for k in d if k.startswith("transfer_")}
    sets[mode] = d["transfer"]
    bake = Bake(
        d["positions"].astype(np.float64),
        d["normals"].astype(np.float64),
        d["faces"].astype(np.int64),
        d["transfer"].astype(np.float32),
        int(d["order"]),
        mode,
        sets,
        meta,
        str(d["convention"]) if "convention" in d else "unknown",
        compressed,
    )
    if compressed is not None and compressed.n_vertices != bake.n_vertices:
        raise InputError(p, f"compressed transfer has {compressed.n_vertices} vertices, the mesh {bake.n_vertices}")
    return validate(bake, p)


_CPCA_FIELDS = ("labels", "weights", "means", "bases", "weight_scale", "mean_scale", "basis_scale")


def _cpca_arrays(ct) -> dict:
    out = {"compression": np.array("cpca"), "cpca_bits": np.array(ct.bits), "cpca_shape": np.array(ct.shape)}
    for f in _CPCA_FIELDS:
        v = getattr(ct, f)
        if v is not None:
            out[f"cpca_{f}"] = v
    return out


def _cpca_from_arrays(d: dict, p):
    from ..compress.cpca import CompressedTransfer, validate_compressed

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


# ---------------------------------------------------------------------------
# glb


def _attr_names(set_name: str | None, count: int) -> list[str]:
    stem = "_PRT" if set_name is None else f"_PRT_{set_name.upper()}_"
    return [f"{stem}{i}" for i in range(count)]


def _pack_vec4(t: np.ndarray) -> np.ndarray:
    """(V, C, n2) -> (V, 4k) channel-major, zero padded."""
    v = t.shape[0]
    flat = t.reshape(v, -1).astype(np.float32)
    pad = (-flat.shape[1]) % 4
    return np.hstack([flat, np.zeros((v, pad), np.float32)]) if pad else flat


def save_glb(path, bake: Bake, colors: np.ndarray | None = None) -> None:
    """Write the mesh with transfer as custom VEC4 vertex attributes (docs/format-bake.md).

    ``colors`` (V, 3) in [0, 1], linear, becomes COLOR_0 (used by relight).
    """
    import pygltflib as g

    validate(bake, path)
    blob = bytearray()
    views, accessors = [], []

    def add(arr: np.ndarray, kind: str, ctype: int, target: int | None, minmax=False):
        arr = np.ascontiguousarray(arr)
        while len(blob) % 4:
            blob.append(0)
        off = len(blob)
        blob.extend(arr.tobytes())
        views.append(g.BufferView(buffer=0, byteOffset=off, byteLength=arr.nbytes, target=target))
        acc = g.Accessor(bufferView=len(views) - 1, componentType=ctype, count=arr.shape[0], type=kind)
        if minmax:
            acc.min = [float(x) for x in arr.min(0)]
            acc.max = [float(x) for x in arr.max(0)]
        accessors.append(acc)
        return len(accessors) - 1

    attrs = {
        "POSITION": add(bake.positions.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": add(bake.normals.astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    if colors is not None:
        attrs["COLOR_0"] = add(np.clip(colors, 0, 1).astype(np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER)
    sets_meta = {}
    compression = None
    if bake.compressed is not None:
        compression = _glb_add_cpca(bake.compressed, add, attrs, g)
    for name in ([] if compression else [bake.mode]) + [s for s in bake.sets if s != bake.mode]:
        packed = _pack_vec4(bake.transfer_set(name))
        names = _attr_names(None if name == bake.mode else name, packed.shape[1] // 4)
        for i, an in enumerate(names):
            attrs[an] = add(packed[:, 4 * i : 4 * i + 4], "VEC4", g.FLOAT, g.ARRAY_BUFFER)
        sets_meta[name] = names
    indices = add(bake.faces.astype(np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    extras = {
        "prtkit": {
            "format": FORMAT,
            "version": VERSION,
            "convention": bake.convention,
            "order": int(bake.order),
            "channels": bake.channels,
            "mode": bake.mode,
            "sets": sets_meta,
            "layout": (
                "per vertex: channel-major, then matrix row i, then column j (SH indices k=l(l+1)+m), "
                "packed 4 per VEC4 attribute, zero padded"
            )
            if is_matrix_bake(bake)
            else "per vertex: channel-major, then SH index k=l(l+1)+m, packed 4 per VEC4 attribute, zero padded",
            "meta": bake.meta,
        }
    }
    if compression:
        extras["prtkit"]["compression"] = compression
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit"),
        scene=0,
        scenes=[g.Scene(nodes=[0])],
        nodes=[g.Node(mesh=0, name="prtkit")],
        meshes=[
            g.Mesh(
                name="prtkit",
                primitives=[g.Primitive(attributes=g.Attributes(**{}), indices=indices, mode=4)],
                extras=extras,
            )
        ],
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
    )
    prim = gltf.meshes[0].primitives[0]
    for k, v in attrs.items():
        setattr(prim.attributes, k, v)
    gltf.set_binary_blob(bytes(blob))
    data = b"".join(gltf.save_to_bytes())
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def load_glb(path) -> Bake:
    import pygltflib as g

    from ..geometry.mesh import _read_accessor

    p = Path(path)
    try:
        gltf = g.GLTF2().load(str(p))
    except Exception as exc:
        raise InputError(p, f"cannot read glTF ({type(exc).__name__})") from None
    if gltf is None or not gltf.meshes:
        raise InputError(p, "glTF holds no mesh")
    mesh = gltf.meshes[0]
    info = (mesh.extras or {}).get("prtkit") if isinstance(mesh.extras, dict) else None
    if not info:
        raise InputError(p, "not a prtkit bake (no extras.prtkit block on its mesh)")
    try:
        # pygltflib drops empty dicts on writing, so a compressed bake with no extra sets has no "sets".
        order, channels, mode = int(info["order"]), int(info["channels"]), str(info["mode"])
        sets_meta = info.get("sets") or {}
    except (KeyError, TypeError, ValueError):
        raise InputError(p, "extras.prtkit is incomplete (needs order, channels, mode, sets)") from None
    prim = mesh.primitives[0]
    cache: dict = {}
    attrs = prim.attributes
    raw_attrs = {k: v for k, v in vars(attrs).items() if v is not None}
    if "POSITION" not in raw_attrs or prim.indices is None:
        raise InputError(p, "mesh primitive needs POSITION and indices")
    pos = _read_accessor(gltf, p, attrs.POSITION, cache)
    nrm = _read_accessor(gltf, p, attrs.NORMAL, cache) if attrs.NORMAL is not None else None
    faces = _read_accessor(gltf, p, prim.indices, cache).astype(np.int64).reshape(-1, 3)
    n2 = order * order
    meta = dict(info.get("meta") or {})
    per = n2 * n2 if isinstance(meta.get("material"), dict) and meta["material"].get("type") == "glossy" else n2
    shape = (channels, n2, n2) if per != n2 else (channels, n2)
    sets = {}
    compressed = None
    if isinstance(info.get("compression"), dict):
        compressed = _glb_read_cpca(info["compression"], gltf, p, cache, raw_attrs, len(pos))
        sets[mode] = compressed.decompress()
    for name, names in sets_meta.items():
        cols = []
        for an in names:
            if an not in raw_attrs:
                raise InputError(p, f"attribute {an} named in extras.prtkit is missing")
            cols.append(_read_accessor(gltf, p, raw_attrs[an], cache))
        flat = np.hstack(cols) if cols else np.zeros((len(pos), 0))
        if flat.shape[1] < channels * per:
            raise InputError(
                p, f"transfer set {name!r} has {flat.shape[1]} values per vertex, expected {channels * per}"
            )
        sets[name] = flat[:, : channels * per].reshape((len(pos),) + shape).astype(np.float32)
    if mode not in sets:
        raise InputError(p, f"mode {mode!r} has no attributes")
    if nrm is None:
        from ..geometry.mesh import angle_weighted_normals

        nrm = angle_weighted_normals(pos, faces)
    bake = Bake(
        pos, nrm, faces, sets[mode], order, mode, sets, meta, str(info.get("convention", "unknown")), compressed
    )
    return validate(bake, p)


_GLB_INT = {np.dtype(np.int8): 5120, np.dtype(np.int16): 5122, np.dtype(np.float32): 5126}


def _glb_add_cpca(ct, add, attrs, g) -> dict:
    """Write CPCA data into a glb: per-vertex attributes and cluster tables (docs/compression.md)."""
    m = ct.n_components
    attrs["_PRTCLUSTER"] = add(ct.labels.astype(np.float32).reshape(-1, 1), "SCALAR", g.FLOAT, g.ARRAY_BUFFER)
    w = ct.weights
    pad = (-m) % 4
    if pad:
        w = np.hstack([w, np.zeros((len(w), pad), w.dtype)])
    ctype = _GLB_INT[w.dtype]
    names = []
    for i in range(w.shape[1] // 4):
        names.append(f"_PRTW{i}")
        attrs[names[-1]] = add(np.ascontiguousarray(w[:, 4 * i : 4 * i + 4]), "VEC4", ctype, g.ARRAY_BUFFER)
    out = {
        "method": "cpca",
        "clusters": ct.n_clusters,
        "pca": m,
        "bits": ct.bits,
        "shape": list(ct.shape),
        "cluster_attribute": "_PRTCLUSTER",
        "weight_attributes": names,
        "layout": "means (K*D) and bases (K*M*D) as SCALAR accessors, row-major; value = stored * scale",
    }
    for key in ("means", "bases"):
        a = getattr(ct, key)
        out[key] = add(np.ascontiguousarray(a.reshape(-1, 1)), "SCALAR", _GLB_INT[a.dtype], None)
    for key in ("weight_scale", "mean_scale", "basis_scale"):
        a = getattr(ct, key)
        if a is not None:
            out[key] = add(np.ascontiguousarray(a.astype(np.float32).reshape(-1, 1)), "SCALAR", g.FLOAT, None)
    return out


def _glb_read_cpca(info: dict, gltf, p, cache, raw_attrs, n_vertices):
    from ..compress.cpca import CompressedTransfer, validate_compressed
    from ..geometry.mesh import _read_accessor

    try:
        k, m, bits, shape = int(info["clusters"]), int(info["pca"]), int(info["bits"]), tuple(info["shape"])
        d = int(np.prod(shape))
        labels = _read_accessor(gltf, p, raw_attrs[info["cluster_attribute"]], cache)
        cols = [np.atleast_2d(_read_accessor(gltf, p, raw_attrs[a], cache)) for a in info["weight_attributes"]]
        dtype = np.float32 if bits == 32 else (np.int8 if bits == 8 else np.int16)
        weights = (np.hstack(cols)[:, :m] if cols else np.zeros((n_vertices, 0))).astype(dtype)
        means = _read_accessor(gltf, p, info["means"], cache).reshape(k, d).astype(dtype)
        bases = _read_accessor(gltf, p, info["bases"], cache).reshape(k, m, d).astype(dtype)
        scales = {
            key: _read_accessor(gltf, p, info[key], cache).astype(np.float32)
            for key in ("weight_scale", "mean_scale", "basis_scale")
            if key in info
        }
        if "weight_scale" in scales:
            scales["weight_scale"] = scales["weight_scale"].reshape(k, m)
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise InputError(p, f"compressed transfer block is incomplete or inconsistent ({type(exc).__name__})") from None
    if np.any(labels != np.round(labels)):
        raise InputError(p, "cluster attribute holds non-integer values")
    ct = CompressedTransfer(np.round(labels).astype(np.int64), weights, means, bases, shape, bits, **scales)
    return validate_compressed(ct, p)


# ---------------------------------------------------------------------------


def save_bake(path, bake: Bake) -> None:
    """Write ``bake`` as .npz or .glb (by suffix), atomically."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        save_npz(path, bake)
    elif suffix == ".glb":
        save_glb(path, bake)
    else:
        raise PrtkitError(f"{path}: unknown bake format {suffix!r} (use .npz or .glb)")


def load_bake(path) -> Bake:
    """Read a bake written by :func:`save_bake`; InputError naming the file otherwise."""
    p = Path(path)
    if not p.is_file():
        raise InputError(p, "no such file")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return load_npz(p)
    if suffix == ".glb":
        return load_glb(p)
    raise InputError(p, f"unknown bake format {suffix!r} (expected .npz or .glb)")
