"""Relighting a probe grid: the incident SH per probe under a light, and its files (docs/probes.md).

The incident SH of probe p under the distant light L (n^2, 3) is L_in(p) = M_p L, one matrix-vector
product per probe and colour channel.  A probe light file holds it with what shading needs (the grid,
the positions, the validity and the depth maps): ``.npz`` (``format`` "prtkit-probe-light", ``incident``
(P, n^2, 3) float32 and the probe bake's grid and probe members) or ``.json`` (the grid and per probe its
position, validity, mean hit distance and incident SH rows).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError, ParameterError, PrtkitError
from ...io.atomic import atomic_path
from ...io.npz import deterministic_npz
from ...lights import load_environment, load_light, project_environment, rotate_light
from ...lights.wavelet import is_wavelet_light
from ...sh import order_of
from ..base import refuse_params
from ..common.meta import CONVENTION
from .model import ProbeBake

PROBE_LIGHT_FORMAT = "prtkit-probe-light"
LIGHT_SUFFIXES = (".npz", ".json")


def probe_light(path, order: int, rotate=None) -> np.ndarray:
    """An SH light (order**2, 3) from a light JSON of ``order`` or an environment map (projected at ``order``),
    optionally rotated (yaw, pitch, roll degrees or a 3x3 matrix); one-line InputError naming the file."""
    p = Path(path)
    if is_wavelet_light(p):
        raise InputError(p, "is a wavelet light; a probe grid needs a light JSON or an environment map")
    if p.suffix.lower() == ".json":
        light = load_light(p)
        n = order_of(light.shape[0])
        if n != order:
            raise InputError(
                p, f"light has order {n} but the probes have order {order}; re-project the light at order {order}"
            )
    else:
        if not p.exists():
            raise InputError(p, "no such file")
        light = project_environment(load_environment(p), order)
    return light if rotate is None else rotate_light(light, rotate)


def relight_probes(bake: ProbeBake, light) -> np.ndarray:
    """Incident SH (P, n^2, C) float32 of every probe under the SH light (n^2, C): M_p L."""
    n2 = bake.order * bake.order
    lt = np.asarray(light, dtype=np.float64)
    lt = lt[:, None] if lt.ndim == 1 else lt
    if lt.ndim != 2 or lt.shape[0] != n2 or not np.all(np.isfinite(lt)):
        raise ParameterError("light", f"expected finite SH coefficients ({n2}, C) for order {bake.order}")
    return np.matmul(bake.transfer.astype(np.float64), lt).astype(np.float32)


def relight(bake: ProbeBake, light, rotate=None, **params) -> np.ndarray:
    """The kind's relight: incident SH (P, n^2, 3) per probe (not exit radiance: a probe has no surface)
    under a light file or an environment map; ``rotate`` as every relight, the other parameters refused."""
    refuse_params("probe grid", "surface bakes", **params)
    return relight_probes(bake, probe_light(light, bake.order, rotate))


def save_probe_light(path, bake: ProbeBake, incident: np.ndarray, source: dict | None = None) -> None:
    """Write the incident SH of every probe as ``.npz`` or ``.json`` (by suffix), atomically."""
    p = Path(path)
    inc = np.asarray(incident, dtype=np.float32)
    if p.suffix.lower() not in LIGHT_SUFFIXES:
        raise PrtkitError(f"{p}: unknown probe light format {p.suffix!r} (use .npz or .json)")
    head = {
        "format": PROBE_LIGHT_FORMAT,
        "version": 1,
        "convention": CONVENTION,
        "order": bake.order,
        "grid_counts": list(bake.counts),
        "grid_bounds": [[float(x) for x in row] for row in np.asarray(bake.bounds)],
        "source": source or {},
    }
    if p.suffix.lower() == ".json":
        probes = [
            {
                "position": [float(x) for x in bake.positions[i]],
                "valid": bool(bake.valid[i]),
                "mean_distance": float(bake.mean_distance[i]),
                "sh": [[float(c) for c in row] for row in inc[i]],
            }
            for i in range(bake.n_probes)
        ]
        data = json.dumps({**head, "probes": probes}, indent=1).encode()
    else:
        arrays = {k: np.array(v) for k, v in head.items() if k != "source"}
        arrays.update(
            grid_counts=np.array(bake.counts, np.int32),
            grid_bounds=np.asarray(bake.bounds, np.float64),
            incident=inc,
            probe_positions=bake.positions.astype(np.float32),
            probe_valid=bake.valid.astype(bool),
            probe_mean_distance=bake.mean_distance.astype(np.float32),
            probe_depth=bake.depth.astype(np.float32),
            meta=np.array(json.dumps(source or {}, sort_keys=True)),
        )
        data = deterministic_npz(arrays)
    with atomic_path(p) as tmp:
        tmp.write_bytes(data)
