"""Quantised dense transfer in a .glb: normalized 16- or 8-bit VEC4 attributes with a scale and offset per value.

A glossy bake stores C * order^4 floats per vertex (order 4, RGB: 768 floats, 192 VEC4 attributes, 87 MB for
the bunny as float32).  Written as normalized SHORT (or BYTE) attributes the file is half (or a quarter) of
that.  Per value index d of a set (channel-major, then matrix row, then column; or SH index for vectors),
the writer takes the range [lo_d, hi_d] over the vertices and stores

    offset_d = (hi_d + lo_d) / 2,   scale_d = (hi_d - lo_d) / 2,   q = round((x - offset_d) / scale_d * qmax)

(qmax = 2^(bits-1) - 1) as a normalized signed integer, which glTF readers (three.js, Blender, prtkit's
:func:`prtkit.io.gltf.read_accessor`) give back as n = max(q / qmax, -1) (glTF 2.0, section 3.11).  The value is

    x = offset_d + scale_d * n,     |x - x_stored| <= scale_d / (2 qmax)  (half a quantisation step)

the dequantisation of KHR_mesh_quantization, with the per-component scale and offset kept in
``extras.prtkit.quantization[set]`` (the extension itself covers POSITION, NORMAL, TEXCOORD and a node
transform, not custom attributes, and custom attributes may use any component type in core glTF, so the
file needs no extension and the Khronos validator accepts it).
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError

#: ``transfer_bits="auto"``: 16-bit attributes for glossy (matrix) sets whose float32 form exceeds this many bytes.
AUTO_QUANTIZE_BYTES = 16 * 2**20
#: The precisions a dense .glb set can be written in: 32 (float32), 16 or 8 (normalized integers).
TRANSFER_BITS = (32, 16, 8)

_LAYOUT = (
    "value = offset[d] + scale[d] * n, n = the normalized attribute value max(q / (2^(bits-1) - 1), -1), "
    "d = the value's index in the set (before the zero padding of the last VEC4)"
)


def resolve_transfer_bits(bits, n_vertices: int, values_per_vertex: int, matrix: bool) -> int:
    """The precision of a .glb's dense sets: 32, 16 or 8; ``"auto"`` (or None) gives 16 for a glossy bake
    of more than :data:`AUTO_QUANTIZE_BYTES` of float32 transfer, else 32 (small files stay exact).

    Examples
    --------
    >>> resolve_transfer_bits("auto", 100, 48, matrix=True), resolve_transfer_bits("auto", 10**6, 243, matrix=True)
    (32, 16)
    >>> resolve_transfer_bits(12, 3, 4, matrix=False)
    Traceback (most recent call last):
    ...
    ValueError: transfer bits must be 'auto', 32, 16 or 8, not 12
    """
    if bits is None or bits == "auto":
        big = n_vertices * values_per_vertex * 4 > AUTO_QUANTIZE_BYTES
        return 16 if matrix and big else 32
    if isinstance(bits, str) and bits.isdigit():
        bits = int(bits)
    if isinstance(bits, bool) or bits not in TRANSFER_BITS:
        raise ValueError(f"transfer bits must be 'auto', 32, 16 or 8, not {bits!r}")
    return int(bits)


def quantize_set(flat: np.ndarray, bits: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantise one set (V, D) to integers (V, D) int16/int8 with per-column ``scale`` and ``offset`` (D,) float32.

    The scale is rounded up to float32 so that every value lies within [offset - scale, offset + scale] and the
    error of :func:`dequantize_set` is at most half a step, scale / (2 qmax) (plus float32 rounding of the value).

    Examples
    --------
    The column's extremes map to -qmax and +qmax, its midpoint to 0.

    >>> q, scale, offset = quantize_set(np.array([[0.0], [1.0], [2.0]]), 8)
    >>> q[:, 0].tolist(), scale.tolist(), offset.tolist()
    ([-127, 0, 127], [1.0], [1.0])
    """
    x = np.asarray(flat, dtype=np.float64)
    qmax = 2 ** (bits - 1) - 1
    lo, hi = (x.min(0), x.max(0)) if len(x) else (np.zeros(x.shape[1]), np.zeros(x.shape[1]))
    offset = ((hi + lo) / 2).astype(np.float32)
    half = np.maximum(hi - offset, offset - lo)  # the float32 offset is not exactly the midpoint
    scale = half.astype(np.float32)
    scale = np.where(scale < half, np.nextafter(scale, np.float32(np.inf)), scale).astype(np.float32)
    safe = np.where(scale > 0, scale, 1.0).astype(np.float64)
    q = np.rint((x - offset) / safe * qmax)
    q = np.clip(q, -qmax, qmax).astype(np.int16 if bits == 16 else np.int8)
    return q, scale, offset


def dequantize_set(normalized: np.ndarray, scale: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(V, D) normalized values n in [-1, 1] (as a glTF reader gives them) -> offset + scale * n, float32.

    Examples
    --------
    The inverse of :func:`quantize_set` up to half a step, scale / (2 qmax):

    >>> x = np.random.default_rng(0).random((50, 3))
    >>> q, scale, offset = quantize_set(x, 16)
    >>> bool(np.all(np.abs(dequantize_set(q / 32767, scale, offset) - x) <= scale / (2 * 32767) + 1e-7))
    True
    """
    return (offset.astype(np.float64) + scale.astype(np.float64) * normalized).astype(np.float32)


def glb_add_quantized(flat: np.ndarray, bits: int, names: list[str], add, attrs: dict, g) -> dict:
    """Add set ``flat`` (V, D) as normalized VEC4 attributes ``names``; returns its ``quantization`` entry.

    Examples
    --------
    Six values per vertex take two VEC4 attributes (the last zero-padded):

    >>> import pygltflib as g
    >>> attrs = {}
    >>> entry = glb_add_quantized(np.ones((3, 6)), 16, ["_q0", "_q1"], lambda a, *args, **kw: a.shape, attrs, g)
    >>> attrs, entry["bits"], len(entry["scale"])
    ({'_q0': (3, 4), '_q1': (3, 4)}, 16, 6)
    """
    q, scale, offset = quantize_set(flat, bits)
    pad = (-q.shape[1]) % 4
    if pad:
        q = np.hstack([q, np.zeros((len(q), pad), q.dtype)])
    ctype = g.SHORT if bits == 16 else g.BYTE
    for i, an in enumerate(names):
        attrs[an] = add(np.ascontiguousarray(q[:, 4 * i : 4 * i + 4]), "VEC4", ctype, g.ARRAY_BUFFER, normalized=True)
    # The shortest decimal that rounds back to the float32 (readers round to float32): a third of the JSON.
    return {
        "bits": bits,
        "scale": [float(str(s)) for s in scale],
        "offset": [float(str(o)) for o in offset],
        "layout": _LAYOUT,
    }


def glb_read_quantized(entry, set_name: str, flat: np.ndarray, d: int, p) -> np.ndarray:
    """Dequantise the first ``d`` normalized columns of ``flat`` (V, >= d), set ``set_name``, with its
    ``quantization`` entry: (V, d) float32.

    The entry is untrusted: bits 8 or 16, ``scale`` and ``offset`` lists of D finite numbers (scale >= 0);
    InputError naming the file ``p`` otherwise.

    Examples
    --------
    >>> entry = {"bits": 8, "scale": [2.0], "offset": [1.0]}
    >>> glb_read_quantized(entry, "shadowed", np.array([[-1.0, 0.0], [1.0, 0.0]]), 1, "b.glb").ravel().tolist()
    [-1.0, 3.0]
    >>> glb_read_quantized({"bits": 12}, "shadowed", np.zeros((2, 4)), 1, "b.glb")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.glb: extras.prtkit.quantization['shadowed']: bits 12 (expected 8 or 16)
    """
    what = f"extras.prtkit.quantization[{set_name!r}]"
    if not isinstance(entry, dict):
        raise InputError(p, f"{what} must be an object")
    bits = entry.get("bits")
    if isinstance(bits, bool) or bits not in (8, 16):
        raise InputError(p, f"{what}: bits {bits!r} (expected 8 or 16)")
    arrays = []
    for key in ("scale", "offset"):
        v = entry.get(key)
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise InputError(p, f"{what}: {key} must be a list of numbers")
        a = np.asarray(v, dtype=np.float64)
        if not np.all(np.isfinite(a)) or abs(a).max(initial=0) > np.finfo(np.float32).max:
            raise InputError(p, f"{what}: {key} holds NaN, Inf or values beyond float32")
        arrays.append(a.astype(np.float32))
    scale, offset = arrays
    if len(scale) != d or len(offset) != d or d > flat.shape[1]:
        raise InputError(p, f"{what}: {len(scale)} scales and {len(offset)} offsets for {d} values per vertex")
    if np.any(scale < 0):
        raise InputError(p, f"{what}: a scale is negative")
    if not np.all(np.abs(flat[:, :d]) <= 1):
        raise InputError(p, f"{what}: the set's attributes are not normalized integers (values outside [-1, 1])")
    return dequantize_set(flat[:, :d], scale, offset)
