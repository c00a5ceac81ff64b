"""EXT_meshopt_compression: decoding a bufferView's bytes with the meshoptimizer C library (its ``mode`` and
``filter``, glTF extension spec).  :func:`prtkit.io.gltf.view_bytes` checks the view and calls this."""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

from ..errors import InputError

MESHOPT = "EXT_meshopt_compression"
MESHOPT_MODES = {
    "ATTRIBUTES": "meshopt_decodeVertexBuffer",
    "TRIANGLES": "meshopt_decodeIndexBuffer",
    "INDICES": "meshopt_decodeIndexSequence",
}
MESHOPT_FILTERS = {
    "NONE": None,
    "OCTAHEDRAL": "meshopt_decodeFilterOct",
    "QUATERNION": "meshopt_decodeFilterQuat",
    "EXPONENTIAL": "meshopt_decodeFilterExp",
}


def _meshopt_lib(p: Path) -> Any:
    """The meshoptimizer C library (package ``meshoptimizer``) with the decoders' signatures set."""
    try:
        from meshoptimizer._loader import lib as shipped
    except Exception:  # not installed, or its library does not load
        raise InputError(p, f"uses {MESHOPT}, which needs the Python package meshoptimizer (not installed)") from None
    lib = ctypes.CDLL(shipped._name)  # own function objects: the package's signatures stay as they are
    vp, size = ctypes.c_void_p, ctypes.c_size_t
    for name in MESHOPT_MODES.values():
        getattr(lib, name).argtypes, getattr(lib, name).restype = [vp, size, size, vp, size], ctypes.c_int
    for fname in filter(None, MESHOPT_FILTERS.values()):
        getattr(lib, fname).argtypes, getattr(lib, fname).restype = [vp, size, size], None
    return lib


def decode_meshopt(p: Path, what: str, raw: bytes, mode: str, filt: str, count: int, stride: int, length: int) -> bytes:
    """The ``length`` decoded bytes of ``raw`` (``count`` elements of ``stride`` bytes, mode and filter checked by
    the caller); one-line InputError naming ``p`` and ``what`` for data the decoder refuses.

    Examples
    --------
    meshoptimizer's own encoder round-trips through the decoder; garbage is refused.

    >>> import numpy as np
    >>> import meshoptimizer
    >>> from pathlib import Path
    >>> from prtkit.io.meshopt import decode_meshopt
    >>> v = np.arange(12, dtype=np.float32).reshape(4, 3)
    >>> raw = meshoptimizer.encode_vertex_buffer(v)
    >>> out = decode_meshopt(Path("m.glb"), "bufferView 0", raw, "ATTRIBUTES", "NONE", 4, 12, 48)
    >>> np.frombuffer(out, np.float32).reshape(4, 3).tolist() == v.tolist()
    True
    >>> decode_meshopt(Path("m.glb"), "bufferView 0", bytes(8), "ATTRIBUTES", "NONE", 4, 12, 48)
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: m.glb: bufferView 0 cannot be decoded (corrupt or of a newer meshoptimizer version)
    """
    lib = _meshopt_lib(p)
    dst = ctypes.create_string_buffer(max(length, 1))
    if getattr(lib, MESHOPT_MODES[mode])(dst, count, stride, raw, len(raw)) != 0:
        raise InputError(p, f"{what} cannot be decoded (corrupt or of a newer meshoptimizer version)")
    fname = MESHOPT_FILTERS[filt]
    if fname is not None:
        getattr(lib, fname)(dst, count, stride)
    return dst.raw[:length]
