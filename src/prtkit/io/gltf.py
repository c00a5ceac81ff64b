"""glTF 2.0 binary data: reading accessors and building the buffer of a .glb (shared by meshes and bakes).

Reading follows the glTF 2.0 specification (sections 3.6 buffers, 3.7
accessors): little-endian components, byteStride for interleaved views,
normalized integers mapped to floats.  Sizes are checked against the bytes
actually present before any array is made.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

_COMPONENT: dict[int, type[np.number[Any]]] = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def buffer_bytes(gltf, p: Path, index: int, cache: dict) -> bytes:
    """Bytes of buffer ``index`` of ``gltf`` (read from file ``p``): the GLB chunk, a data: URI or a file
    beside ``p``; memoised in ``cache``.  InputError naming ``p`` when missing or truncated."""
    if index in cache:
        return cache[index]
    buf = gltf.buffers[index]
    if buf.uri is None:
        data = gltf.binary_blob()
        if data is None:
            raise InputError(p, f"buffer {index} has no data")
    elif buf.uri.startswith("data:"):
        data = base64.b64decode(buf.uri.split(",", 1)[1])
    else:
        f = p.parent / buf.uri
        if not f.is_file():
            raise InputError(p, f"buffer file {buf.uri} not found")
        data = f.read_bytes()
    if len(data) < (buf.byteLength or 0):
        raise InputError(p, f"buffer {index} is truncated ({len(data)} of {buf.byteLength} bytes)")
    cache[index] = data
    return data


def view_bytes(gltf, p: Path, view_index: int, cache: dict) -> tuple[bytes, int, int | None]:
    """(buffer bytes, byte offset, byte stride or None) of bufferView ``view_index``."""
    view = gltf.bufferViews[view_index]
    data = buffer_bytes(gltf, p, view.buffer, cache)
    off = view.byteOffset or 0
    if off + view.byteLength > len(data):
        raise InputError(p, f"bufferView {view_index} runs past the end of its buffer")
    return data, off, view.byteStride


def read_accessor(gltf, p: Path, index: int, cache: dict) -> np.ndarray:
    """Accessor ``index`` as an array: (count,) for SCALAR, else (count, components) float64;
    normalized integers are mapped to [0, 1] or [-1, 1] (glTF 2.0 section 3.11)."""
    acc = gltf.accessors[index]
    dtype = np.dtype(_COMPONENT[acc.componentType]).newbyteorder("<")
    ncomp = _NCOMP[acc.type]
    if acc.sparse is not None:
        raise InputError(p, f"accessor {index} is sparse, which prtkit does not read")
    if acc.bufferView is None:
        return np.zeros((acc.count, ncomp))
    data, off, stride = view_bytes(gltf, p, acc.bufferView, cache)
    off += acc.byteOffset or 0
    item = dtype.itemsize * ncomp
    stride = stride or item
    need = off + stride * (acc.count - 1) + item if acc.count else off
    if need > len(data):
        raise InputError(p, f"accessor {index} runs past the end of its buffer")
    raw = np.lib.stride_tricks.as_strided(
        np.frombuffer(data, dtype=np.uint8, count=len(data) - off, offset=off),
        shape=(acc.count, item),
        strides=(stride, 1),
    )
    arr = np.ascontiguousarray(raw).view(dtype).reshape(acc.count, ncomp)
    if acc.normalized and np.issubdtype(dtype, np.integer):
        arr = np.maximum(arr / float(np.iinfo(dtype).max), -1.0)
    return arr.astype(float) if ncomp > 1 else arr[:, 0]


def load_gltf(p: Path):
    """A :class:`pygltflib.GLTF2` of file ``p`` (.gltf or .glb); InputError naming ``p`` if unreadable."""
    import pygltflib

    try:
        gltf = pygltflib.GLTF2().load(str(p))
    except Exception as exc:  # pygltflib raises anything from json, struct and dataclass errors
        raise InputError(p, f"cannot read glTF ({type(exc).__name__})") from None
    if gltf is None:
        raise InputError(p, "cannot read glTF")
    return gltf


class GlbBuilder:
    """Collects arrays into one binary buffer with a bufferView and an accessor each (4-byte aligned).

    ``add`` returns the accessor index; :meth:`finish` puts the views,
    accessors and the buffer into a :class:`pygltflib.GLTF2`.
    """

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list = []
        self.accessors: list = []

    def add(self, arr: np.ndarray, kind: str, ctype: int, target: int | None, minmax: bool = False) -> int:
        import pygltflib as g

        arr = np.ascontiguousarray(arr)
        while len(self.blob) % 4:
            self.blob.append(0)
        off = len(self.blob)
        self.blob.extend(arr.tobytes())
        self.views.append(g.BufferView(buffer=0, byteOffset=off, byteLength=arr.nbytes, target=target))
        acc = g.Accessor(bufferView=len(self.views) - 1, componentType=ctype, count=arr.shape[0], type=kind)
        if minmax:
            acc.min = [float(x) for x in arr.min(0)]
            acc.max = [float(x) for x in arr.max(0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def finish(self, gltf) -> bytes:
        """Attach the buffer to ``gltf`` and return the .glb bytes."""
        import pygltflib as g

        gltf.accessors, gltf.bufferViews = self.accessors, self.views
        gltf.buffers = [g.Buffer(byteLength=len(self.blob))]
        gltf.set_binary_blob(bytes(self.blob))
        return b"".join(gltf.save_to_bytes())
