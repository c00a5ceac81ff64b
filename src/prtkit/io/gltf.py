"""glTF 2.0 binary data: reading accessors and building the buffer of a .glb (shared by meshes and bakes).

Reading follows the glTF 2.0 specification (sections 3.6 buffers, 3.7
accessors): little-endian components, byteStride for interleaved views,
normalized integers mapped to floats.  The files are untrusted
(docs/limits.md): every index is checked against the array it points into,
every size against the bytes actually present and against the limits before
an array is made, and a buffer's ``uri`` is read only when it is a ``data:``
URI or a relative path to a regular file inside the glTF's own folder
(:func:`resolve_uri`), so a glTF cannot make prtkit read ``/etc/passwd``,
``../secret`` or a device.
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import stat
import struct
import warnings
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import numpy as np

from ..errors import InputError
from ..limits import check_limit
from .glb_lazy import FileRegion, file_identity, load_glb_lazy
from .meshopt import MESHOPT_FILTERS, MESHOPT_MODES, decode_meshopt

_COMPONENT: dict[int, type[np.number[Any]]] = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
# A URI with a scheme (file:, http:, C:) is not a path relative to the glTF.
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
#: Elements an accessor is converted at a time (read_accessor): a few MB of temporaries.
_SLICE_ROWS = 1 << 16


def _show(text: str) -> str:
    """A URI as it may appear in a one-line message: quoted, escaped, at most 80 characters."""
    return repr(text if len(text) <= 80 else text[:77] + "...")


def gltf_index(p: Path, value, items, what: str) -> int:
    """``value`` as an index into the list ``items`` (None: empty); InputError naming ``p`` otherwise.

    Refuses non-integers, booleans and negative numbers: Python would wrap ``-1`` to the last item.
    """
    n = len(items) if isinstance(items, list) else 0
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
        raise InputError(p, f"{what} {value!r} does not exist (the file has {n})")
    return value


def _count(p: Path, value, what: str, default: int | None = None) -> int:
    """A non-negative integer field (byteOffset, byteLength, count) or ``default`` when absent."""
    if value is None and default is not None:
        return default
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(p, f"{what} must be a non-negative integer, got {value!r}")
    return value


def resolve_uri(p: Path, uri, what: str) -> Path:
    """The file named by relative URI ``uri`` of glTF file ``p``, if prtkit may read it.

    ``uri`` is percent-decoded first (glTF URIs are URI-references).  Refused
    with an InputError naming ``p``: a URI with a scheme (``file:``,
    ``http:``), an absolute path, a NUL byte, and a path that after resolving
    ``..`` and every symlink lies outside the folder of ``p``.  An existing
    target must be a regular file (no device, FIFO or socket).  ``what``
    names the referrer in messages, e.g. ``"buffer 0"``.

    Examples
    --------
    URIs are percent-decoded; one that climbs out of the glTF's folder is refused.

    >>> from pathlib import Path
    >>> from prtkit.io.gltf import resolve_uri
    >>> resolve_uri(Path("m.gltf"), "my%20mesh.bin", "buffer 0").name
    'my mesh.bin'
    >>> resolve_uri(Path("m.gltf"), "../secret.bin", "buffer 0")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: m.gltf: buffer 0 uri '../secret.bin' points outside the glTF's folder
    """
    if not isinstance(uri, str) or not uri:
        raise InputError(p, f"{what} has an invalid uri {uri!r}")
    if _SCHEME.match(uri):
        raise InputError(p, f"{what} uri {_show(uri)} is not a relative path (only files beside the glTF are read)")
    path = unquote(uri)
    if "\x00" in path:
        raise InputError(p, f"{what} uri {_show(uri)} contains a NUL byte")
    if path.startswith(("/", "\\")) or _SCHEME.match(path):
        raise InputError(p, f"{what} uri {_show(uri)} is an absolute path (only files beside the glTF are read)")
    try:
        base = p.parent.resolve()
        target = (base / path).resolve()  # follows every symlink on the way
    except (OSError, RuntimeError):  # a symlink loop
        raise InputError(p, f"{what} uri {_show(uri)} cannot be resolved") from None
    if base not in target.parents:
        raise InputError(p, f"{what} uri {_show(uri)} points outside the glTF's folder")
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise InputError(p, f"{what} uri {_show(uri)} cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(p, f"{what} uri {_show(uri)} is not a regular file")
    return target


def _read_uri_file(p: Path, uri: str, what: str, length: int | None, lazy: bool = False) -> Any:
    """The first ``length`` bytes (all when None) of the file :func:`resolve_uri` allows; ``lazy``: a
    :class:`FileRegion` of them, read on demand, refused if the file is another or changed by then."""
    target = resolve_uri(p, uri, what)
    # O_NOFOLLOW and fstat: the file checked above is the file read, even if it is swapped meanwhile;
    # O_NONBLOCK: a FIFO swapped in cannot make the open hang.
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(target, flags)
    except FileNotFoundError:
        raise InputError(p, f"{what} file {_show(uri)} not found") from None
    except OSError as exc:
        raise InputError(p, f"{what} file {_show(uri)} cannot be read ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise InputError(p, f"{what} uri {_show(uri)} is not a regular file")
        size = st.st_size if length is None else min(length, st.st_size)
        check_limit("array_bytes", size, f"{what} file {_show(uri)}", p)
        if lazy:
            return FileRegion(Path(target), 0, size, file_identity(st))
        return f.read(size)


def _data_uri(p: Path, uri: str, what: str) -> bytes:
    """The bytes of a ``data:[<type>];base64,<data>`` URI (RFC 2397; glTF embeds buffers in base64)."""
    head, comma, body = uri.partition(",")
    if not comma:
        raise InputError(p, f"{what} has a data: URI without a comma")
    if not head.endswith(";base64"):
        raise InputError(p, f"{what} has a data: URI that is not base64")
    try:
        return base64.b64decode(body, validate=True)
    except (binascii.Error, ValueError):
        raise InputError(p, f"{what} has a data: URI with invalid base64") from None


def buffer_bytes(gltf, p: Path, index: int, cache: dict) -> Any:
    """Bytes of buffer ``index`` of ``gltf`` (read from file ``p``): the GLB chunk, a data: URI or a file
    inside the folder of ``p`` (:func:`resolve_uri`); memoised in ``cache``.  The BIN chunk of a .glb loaded
    with ``load_gltf(p, lazy=True)`` comes as a :class:`FileRegion` (``len`` and slices, read on demand).
    InputError naming ``p`` when the buffer does not exist, is missing, truncated, over the limits or outside
    the folder."""
    gltf_index(p, index, gltf.buffers, "buffer")
    if index in cache:
        return cache[index]
    what = f"buffer {index}"
    buf = gltf.buffers[index]
    length = None if buf.byteLength is None else _count(p, buf.byteLength, f"{what} byteLength")
    if length is not None:
        check_limit("array_bytes", length, what, p)
    if buf.uri is None:
        # only buffer 0 may be the GLB's BIN chunk; a lazily loaded one (load_gltf(lazy=True)) stays in the file
        lazy = getattr(gltf, "_prtkit_bin", None)  # a FileRegion, empty (len 0, falsy) for an empty BIN chunk
        data = (lazy if lazy is not None else gltf.binary_blob()) if index == 0 else None
        if data is None:
            raise InputError(p, f"{what} has no data")
    elif isinstance(buf.uri, str) and buf.uri.startswith("data:"):
        data = _data_uri(p, buf.uri, what)
    else:
        data = _read_uri_file(p, buf.uri, what, length, lazy=getattr(gltf, "_prtkit_lazy", False))
    if length is not None and len(data) < length:
        raise InputError(p, f"{what} is truncated ({len(data)} of {length} bytes)")
    cache[index] = data
    return data


def view_bytes(gltf, p: Path, view_index: int, cache: dict) -> tuple[Any, int, int, int | None]:
    """(buffer bytes, byte offset, byte length, byte stride or None) of bufferView ``view_index``,
    checked to lie inside its buffer.  A view compressed with EXT_meshopt_compression comes decoded
    (:func:`_meshopt_view`)."""
    gltf_index(p, view_index, gltf.bufferViews, "bufferView")
    view = gltf.bufferViews[view_index]
    what = f"bufferView {view_index}"
    off = _count(p, view.byteOffset, f"{what} byteOffset", default=0)
    length = _count(p, view.byteLength, f"{what} byteLength")
    stride = None if view.byteStride in (None, 0) else _count(p, view.byteStride, f"{what} byteStride")
    ext = _extension(view, _MESHOPT)
    if ext is not None:
        return _meshopt_view(gltf, p, view_index, ext, length, cache), 0, length, stride
    data = buffer_bytes(gltf, p, view.buffer, cache)
    if off + length > len(data):
        raise InputError(p, f"{what} runs past the end of its buffer ({off}+{length} > {len(data)} bytes)")
    return data, off, length, stride


#: glTF extensions whose data prtkit decodes (KHR_draco_mesh_compression: primitives; EXT_meshopt_compression:
#: bufferViews).  Both are lossless for the bytes they hold; a tool that quantised the values first (Draco's own
#: quantisation, KHR_mesh_quantization) leaves them within its step.
_DRACO = "KHR_draco_mesh_compression"
_MESHOPT = "EXT_meshopt_compression"


def _extension(obj, name: str) -> Any:
    """``obj.extensions[name]`` of a glTF object, None when absent."""
    exts = getattr(obj, "extensions", None)
    return exts.get(name) if isinstance(exts, dict) else None


def _meshopt_view(gltf, p: Path, view_index: int, ext, length: int, cache: dict) -> bytes:
    """The ``length`` bytes of bufferView ``view_index``, decoded from its EXT_meshopt_compression data
    (the extension's buffer, mode and filter); the view's own buffer (a fallback) is not read."""
    key = ("meshopt", view_index)
    if key in cache:
        return cache[key]
    what = f"bufferView {view_index} ({_MESHOPT})"
    if not isinstance(ext, dict):
        raise InputError(p, f"{what} is malformed (not an object)")
    mode, filt = ext.get("mode"), ext.get("filter", "NONE")
    if mode not in MESHOPT_MODES or filt not in MESHOPT_FILTERS:
        raise InputError(p, f"{what} has unknown mode {mode!r} or filter {filt!r}")
    count = _count(p, ext.get("count"), f"{what} count")
    stride = _count(p, ext.get("byteStride"), f"{what} byteStride")
    if mode == "ATTRIBUTES":
        ok = 0 < stride <= 256 and stride % 4 == 0
        ok = ok and (filt != "OCTAHEDRAL" or stride in (4, 8)) and (filt != "QUATERNION" or stride == 8)
    else:
        ok = stride in (2, 4) and filt == "NONE" and (mode != "TRIANGLES" or count % 3 == 0)
    if not ok:
        raise InputError(p, f"{what}: byteStride {stride}, count {count} and filter {filt} do not fit mode {mode}")
    if count * stride != length:
        raise InputError(p, f"{what} decodes to {count * stride} bytes, but the bufferView holds {length}")
    check_limit("array_bytes", length, what, p)
    src = buffer_bytes(gltf, p, gltf_index(p, ext.get("buffer"), gltf.buffers, f"{what} buffer"), cache)
    off = _count(p, ext.get("byteOffset"), f"{what} byteOffset", default=0)
    n = _count(p, ext.get("byteLength"), f"{what} byteLength")
    if off + n > len(src):
        raise InputError(p, f"{what} runs past the end of its buffer ({off}+{n} > {len(src)} bytes)")
    raw = src.read(off, n) if isinstance(src, FileRegion) else bytes(src[off : off + n])
    cache[key] = out = decode_meshopt(p, what, raw, mode, filt, count, stride, length)
    return out


def _draco_source(gltf, p: Path, index: int, cache: dict) -> tuple[dict, str | None] | None:
    """(KHR_draco_mesh_compression extension, attribute name, None for the indices) of the Draco primitive
    whose data accessor ``index`` is, or None when it is a plain accessor (glTF's Draco extension, section
    "Conformance": the accessors of compressed attributes and indices take their data from the Draco stream)."""
    key = ("draco", "accessors")
    if key not in cache:
        found: dict[int, tuple[dict, str | None]] = {}
        for mi, mesh in enumerate(gltf.meshes or []):
            for prim in mesh.primitives if isinstance(mesh.primitives, list) else []:
                ext = _extension(prim, _DRACO)
                if ext is None:
                    continue
                if not isinstance(ext, dict) or not isinstance(ext.get("attributes"), dict):
                    raise InputError(p, f"mesh {mi}: a {_DRACO} extension has no attributes map")
                if isinstance(prim.indices, int) and not isinstance(prim.indices, bool):
                    found[prim.indices] = (ext, None)
                for name, acc in vars(prim.attributes).items() if prim.attributes is not None else ():
                    if name in ext["attributes"] and isinstance(acc, int) and not isinstance(acc, bool):
                        found[acc] = (ext, name)
        cache[key] = found
    return cache[key].get(index)


def _draco_values(gltf, p: Path, ext: dict, name: str | None, cache: dict) -> np.ndarray:
    """The decoded Draco values of attribute ``name`` (None: the triangle indices) of one primitive."""
    view = ext.get("bufferView")
    if view is None:
        raise InputError(p, f"a {_DRACO} extension has no bufferView")
    key = ("draco", view)
    if key not in cache:
        data, off, length, _ = view_bytes(gltf, p, view, cache)
        raw = data.read(off, length) if isinstance(data, FileRegion) else bytes(data[off : off + length])
        import DracoPy

        try:
            cache[key] = DracoPy.decode(raw)
        except Exception:  # DracoPy raises its own and ValueError/RuntimeError on a corrupt stream
            raise InputError(p, f"cannot decode the {_DRACO} data of bufferView {view}") from None
    dm = cache[key]
    if name is None:
        faces = getattr(dm, "faces", None)
        if faces is None:
            raise InputError(p, f"the {_DRACO} data of bufferView {view} is a point cloud, not triangles")
        return np.asarray(faces).reshape(-1)
    uid = ext["attributes"][name]
    att = dm.get_attribute_by_unique_id(uid) if isinstance(uid, int) and not isinstance(uid, bool) else None
    if att is None:
        raise InputError(p, f"{_DRACO}: attribute {name} (id {uid!r}) is not in the compressed data")
    return np.asarray(att["data"])


def _from_draco(gltf, p: Path, index: int, source, cache: dict, integers_as: Any) -> np.ndarray:
    """Accessor ``index`` (a Draco primitive's) as :func:`read_accessor` gives it, from the decoded stream."""
    acc = gltf.accessors[index]
    what = f"accessor {index}"
    dtype = np.dtype(_COMPONENT[acc.componentType])
    ncomp = _NCOMP[acc.type]
    count = _count(p, acc.count, f"{what} count")
    arr = _draco_values(gltf, p, source[0], source[1], cache)
    if arr.size != count * ncomp:
        raise InputError(p, f"{what}: the {_DRACO} data holds {arr.size} values, not {count} x {acc.type}")
    arr = arr.reshape(count, ncomp)
    if arr.dtype.kind in "iu":
        info = np.iinfo(dtype) if dtype.kind in "iu" else None
        if info is not None and arr.size and (arr.min() < info.min or arr.max() > info.max):
            raise InputError(p, f"{what}: the {_DRACO} data holds values outside its componentType")
        if acc.normalized is True and info is not None:
            arr = np.maximum(arr / float(info.max), -1.0)
        elif ncomp == 1:
            arr = arr.astype(integers_as if integers_as is not None else dtype)
    out = arr.astype(float) if arr.dtype.kind == "f" or ncomp > 1 else arr
    return out if ncomp > 1 else out[:, 0]


def read_accessor(gltf, p: Path, index: int, cache: dict, integers_as: Any = None) -> np.ndarray:
    """Accessor ``index`` of ``gltf`` (file ``p``) as an array.

    SCALAR gives (count,) in the component type (float64 when normalized),
    the other types (count, components) float64; normalized integers are
    mapped to [0, 1] or [-1, 1] (glTF 2.0 section 3.11); an accessor without
    a bufferView is zeros (section 3.6.2.4).  Raises InputError naming ``p``
    for an unknown index, componentType or type, a sparse accessor, elements
    that run past their bufferView, a stride smaller than an element, or a
    result over the ``array_bytes`` limit (checked before allocating).

    The values are converted slice by slice (``_SLICE_ROWS`` elements) into the result, so no whole-array
    temporary is made.  ``integers_as`` (e.g. ``np.int64``): an integer result comes in that dtype
    instead, with the values of ``.astype(integers_as)`` (float results are unchanged).

    Examples
    --------
    >>> import pygltflib as g
    >>> from prtkit.io.gltf import read_accessor
    >>> gl = g.GLTF2(accessors=[g.Accessor(componentType=5126, count=2, type="VEC3")])
    >>> read_accessor(gl, "m.glb", 0, {}).tolist()  # no bufferView: zeros (glTF 2.0 section 3.6.2.4)
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    """
    gltf_index(p, index, gltf.accessors, "accessor")
    acc = gltf.accessors[index]
    what = f"accessor {index}"
    ctype = acc.componentType
    if isinstance(ctype, bool) or ctype not in _COMPONENT:
        raise InputError(p, f"{what} has unknown componentType {ctype!r}")
    if not isinstance(acc.type, str) or acc.type not in _NCOMP:
        raise InputError(p, f"{what} has unknown or unsupported type {acc.type!r}")
    if acc.sparse is not None:
        raise InputError(p, f"{what} is sparse, which prtkit does not read")
    draco = _draco_source(gltf, p, index, cache)
    if draco is not None:
        check_limit("array_bytes", _count(p, acc.count, f"{what} count") * _NCOMP[acc.type] * 8, what, p)
        return _from_draco(gltf, p, index, draco, cache, integers_as)
    dtype = np.dtype(_COMPONENT[ctype]).newbyteorder("<")
    ncomp = _NCOMP[acc.type]
    count = _count(p, acc.count, f"{what} count")
    # The largest array made below is the float64 result: check it before anything is allocated.
    check_limit("array_bytes", count * ncomp * 8, f"{what} ({count:,} x {acc.type})", p)
    normalized = acc.normalized is True and np.issubdtype(dtype, np.integer)
    out_dtype = np.dtype(float) if normalized or ncomp > 1 else dtype
    if integers_as is not None and out_dtype.kind in "iu":
        out_dtype = np.dtype(integers_as)
    if acc.bufferView is None:
        return np.zeros((count, ncomp)) if ncomp > 1 else np.zeros(count, out_dtype)
    data, off, length, stride = view_bytes(gltf, p, acc.bufferView, cache)
    start = _count(p, acc.byteOffset, f"{what} byteOffset", default=0)
    item = dtype.itemsize * ncomp
    if stride is not None and stride < item:
        raise InputError(p, f"{what}: byteStride {stride} is smaller than one element ({item} bytes)")
    stride = stride or item
    need = start + stride * (count - 1) + item if count else start
    if need > length:
        raise InputError(p, f"{what} runs past the end of its bufferView ({need} > {length} bytes)")
    off += start
    out = np.empty((count, ncomp), out_dtype)
    for a in range(0, count, _SLICE_ROWS):
        b = min(count, a + _SLICE_ROWS)
        first, nbytes = off + a * stride, stride * (b - a - 1) + item
        buf, at = (data.read(first, nbytes), 0) if isinstance(data, FileRegion) else (data, first)
        raw = np.lib.stride_tricks.as_strided(
            np.frombuffer(buf, dtype=np.uint8, count=nbytes, offset=at), shape=(b - a, item), strides=(stride, 1)
        )
        arr = np.ascontiguousarray(raw).view(dtype).reshape(b - a, ncomp)
        if normalized:
            arr = np.maximum(arr / float(np.iinfo(dtype).max), -1.0)
        with np.errstate(invalid="ignore"):  # a signalling-NaN bit pattern: NaN is refused by the callers, not warned
            out[a:b] = arr
    return out if ncomp > 1 else out[:, 0]


def _json_length(p: Path) -> int:
    """Bytes of the JSON of glTF ``p``: the whole file for .gltf, the first chunk's length for .glb."""
    if p.suffix.lower() != ".glb":
        return p.stat().st_size
    with open(p, "rb") as f:
        head = f.read(20)
    if len(head) < 20 or head[:4] != b"glTF":
        raise InputError(p, "not a binary glTF (no glTF header)")
    return int(struct.unpack_from("<I", head, 12)[0])


def load_gltf(p: Path, lazy: bool = False):
    """A :class:`pygltflib.GLTF2` of file ``p`` (.gltf or .glb); InputError naming ``p`` if unreadable
    or its JSON is over the ``json_bytes`` limit.  Buffers are not read here (see :func:`buffer_bytes`).
    ``lazy``: a .glb's BIN chunk, and a .gltf's buffer files, are not read either: :func:`read_accessor`
    reads them from their files in slices."""
    import pygltflib

    from .gltf_json import FastGLTF2  # here: the Blender add-on imports prtkit.geometry without pygltflib

    try:
        size = _json_length(p)
    except OSError as exc:
        raise InputError(p, f"cannot read glTF ({exc.strerror})") from None
    check_limit("json_bytes", size, "glTF JSON", p)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pygltflib warns on stderr about unknown chunks and versions
            if lazy and p.suffix.lower() == ".glb":
                gltf = load_glb_lazy(FastGLTF2, p)
            else:
                gltf = FastGLTF2().load(str(p))
    except InputError:  # the lazy reader's own refusals (JSON over the limit, not a regular file) name the problem
        raise
    except Exception as exc:  # pygltflib raises anything from json, struct and dataclass errors
        raise InputError(p, f"cannot read glTF ({type(exc).__name__})") from None
    if not isinstance(gltf, pygltflib.GLTF2):
        raise InputError(p, "cannot read glTF")
    gltf._prtkit_lazy = lazy  # type: ignore[attr-defined]  # buffer_bytes: buffer files as FileRegions
    for image_index, image in enumerate(gltf.images or []):
        # prtkit reads no textures, but an image URI is held to the same rule as a buffer's.
        uri = getattr(image, "uri", None)
        if uri is not None and not (isinstance(uri, str) and uri.startswith("data:")):
            resolve_uri(p, uri, f"image {image_index}")
    return gltf
