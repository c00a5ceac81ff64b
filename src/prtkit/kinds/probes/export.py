"""A relit probe grid for engines: a JSON header and a little-endian binary buffer (docs/probes.md, "Engine layout").

``NAME.engine.json`` holds the grid (bounds, counts, cell, the probe index and point formulas), the SH
(order, channels, basis, the irradiance factors A_l), the depth maps' size and mapping, the interpolation's
constants and, per array, its byte range in ``NAME.engine.bin`` (``buffer.uri``), as glTF's buffers:

=================  =========  ================  =====================================================
array              type       shape             what
=================  =========  ================  =====================================================
``sh``             float32    (P, n^2, 3)       incident radiance SH per probe (prtkit-sh-v1, glTF frame)
``positions``      float32    (P, 3)            where each probe was baked (moved out of geometry)
``depth``          float32    (P, S*S, 2)       mean, mean square hit distance per octahedral texel
``mean_distance``  float32    (P,)              mean hit distance over all rays
``valid``          uint8      (P,)              1: the probe is used; 0: no weight (inside geometry)
=================  =========  ================  =====================================================

Each array starts at a multiple of 4 bytes; probe p = (i * NY + j) * NZ + k.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ... import sh
from ...errors import InputError, PrtkitError
from ...io.atomic import atomic_path
from ..common.meta import CONVENTION
from .model import ProbeBake

ENGINE_FORMAT = "prtkit-probe-grid"
#: What ``prtkit relight`` writes the engine layout to: the header's name ends so; the buffer's is ``.engine.bin``.
ENGINE_SUFFIX = ".engine.json"
BUFFER_SUFFIX = ".engine.bin"

_DTYPES: dict[str, np.dtype] = {"float32": np.dtype("<f4"), "uint8": np.dtype("u1")}

INTERPOLATION = {
    "grid": "g = (x - lo) / cell - 0.5, clamped to [0, counts - 1]; the 8 probes around g, trilinear weights",
    "validity": "weight *= valid",
    "chebyshev": "d = x - position, r = |d|; (mu, mu2) = depth[texel(d / r)]; if r > mu: "
    "weight *= (s2 / (s2 + (r - mu)^2))^3, s2 = max(mu2 - mu^2, (mu / 50)^2)",
    "wrap": "with a normal n: weight *= ((1 + n . (position - x) / r) / 2)^2 + 0.2",
    "normalise": "L(x) = sum w L_p / sum w (0 when every weight is 0)",
    "irradiance": "E(x, n) = sum_lm irradiance_factors[l] L_lm(x) y_lm(n); a diffuse surface reflects albedo E / pi",
}
DEPTH_MAPPING = (
    "octahedral about +Y: (u, v) = (x, z) / (|x| + |y| + |z|), the lower hemisphere (y < 0) folded as "
    "((1 - |v|) sign u, (1 - |u|) sign v); texel min(floor(((u, v) + 1) / 2 * S), S - 1), row-major v * S + u"
)


def engine_arrays(bake: ProbeBake, incident) -> dict[str, np.ndarray]:
    """The arrays of the binary buffer, in their order and types."""
    inc = np.asarray(incident, dtype=np.float32)
    n2 = bake.order * bake.order
    if inc.shape != (bake.n_probes, n2, 3):
        raise PrtkitError(f"incident: expected ({bake.n_probes}, {n2}, 3), got {inc.shape}")
    return {
        "sh": inc,
        "positions": bake.positions.astype(np.float32),
        "depth": bake.depth.astype(np.float32),
        "mean_distance": bake.mean_distance.astype(np.float32),
        "valid": bake.valid.astype(np.uint8),
    }


def engine_layout(bake: ProbeBake, incident, buffer_uri: str, source: dict | None = None) -> tuple[dict, bytes]:
    """The header (a JSON object) and the buffer's bytes of the engine layout (see the module docstring)."""
    arrays = engine_arrays(bake, incident)
    parts, views, offset = [], {}, 0
    for name, a in arrays.items():
        kind = "uint8" if a.dtype == np.uint8 else "float32"
        data = np.ascontiguousarray(a, dtype=_DTYPES[kind]).tobytes()
        views[name] = {"byteOffset": offset, "byteLength": len(data), "componentType": kind, "shape": list(a.shape)}
        pad = (-len(data)) % 4
        parts.append(data + b"\0" * pad)
        offset += len(data) + pad
    blob = b"".join(parts)
    lo, hi = (np.asarray(bake.bounds, np.float64)[i] for i in (0, 1))
    header = {
        "format": ENGINE_FORMAT,
        "version": 1,
        "convention": CONVENTION,
        "frame": "glTF: right-handed, +Y up, in the scene's units",
        "buffer": {"uri": buffer_uri, "byteLength": len(blob)},
        "grid": {
            "bounds": [[float(v) for v in lo], [float(v) for v in hi]],
            "counts": [int(c) for c in bake.counts],
            "cell": [float(v) for v in bake.cell()],
            "probes": bake.n_probes,
            "index": "p = (i * NY + j) * NZ + k",
            "point": "lo + (i + 0.5, j + 0.5, k + 0.5) * cell (where asked; positions: where baked)",
        },
        "sh": {
            "order": bake.order,
            "coefficients": bake.order * bake.order,
            "channels": 3,
            "quantity": "incident radiance (linear RGB)",
            "index": "l * (l + 1) + m (docs/conventions.md)",
            "irradiance_factors": [float(a) for a in sh.clamped_cosine(bake.order)],
        },
        "depth": {"size": bake.depth_size, "mapping": DEPTH_MAPPING, "far": float(bake.far)},
        "interpolation": INTERPOLATION,
        "arrays": views,
        "source": source or {},
    }
    return header, blob


def buffer_path(header_path) -> Path:
    """``NAME.engine.bin`` beside ``NAME.engine.json`` (any other name: its suffix replaced by ``.bin``)."""
    p = Path(header_path)
    if p.name.lower().endswith(ENGINE_SUFFIX):
        return p.with_name(p.name[: -len(ENGINE_SUFFIX)] + BUFFER_SUFFIX)
    return p.with_suffix(".bin")


def save_probe_engine(path, bake: ProbeBake, incident, source: dict | None = None) -> Path:
    """Write the header to ``path`` and the buffer beside it (:func:`buffer_path`), atomically; the buffer's path."""
    p = Path(path)
    bin_path = buffer_path(p)
    header, blob = engine_layout(bake, incident, bin_path.name, source)
    with atomic_path(bin_path) as tmp:
        tmp.write_bytes(blob)
    with atomic_path(p) as tmp:
        tmp.write_text(json.dumps(header, indent=1) + "\n")
    return bin_path


def load_probe_engine(path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read an engine layout back: its header and its arrays (InputError naming the file when broken)."""
    p = Path(path)
    try:
        header = json.loads(p.read_text())
        if header.get("format") != ENGINE_FORMAT:
            raise InputError(p, f"is not a {ENGINE_FORMAT} header")
        blob = (p.parent / header["buffer"]["uri"]).read_bytes()
        arrays = {}
        for name, v in header["arrays"].items():
            dtype = _DTYPES[v["componentType"]]
            start, length = int(v["byteOffset"]), int(v["byteLength"])
            if start < 0 or start + length > len(blob):
                raise InputError(p, f"array {name} lies outside its buffer")
            arrays[name] = np.frombuffer(blob[start : start + length], dtype).reshape(v["shape"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(p, f"cannot read the probe grid layout ({exc})") from None
    return header, arrays
