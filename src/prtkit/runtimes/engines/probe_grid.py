"""A relit probe grid for three.js: one ``LightProbe``-compatible ``SphericalHarmonics3`` per probe
(docs/probes.md, "three.js").

Each probe's incident SH goes through :func:`prtkit.runtimes.engines.three_coefficients` (the map fitted to
three.js r187's own ``getIrradianceAt``, glTF's frame, which three.js keeps), so that
``new THREE.SphericalHarmonics3().fromArray(probe.sh).getIrradianceAt(n)`` is prtkit's irradiance E at that
probe (``probe_irradiance``) and a ``MeshStandardMaterial`` lit by a ``LightProbe`` holding it reflects
albedo E / pi.  Order 3 (9 coefficients): an order-4 grid loses nothing of E (A_3 = 0); order >= 5 drops
bands >= 3 (``dropped_bands``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ...io.atomic import atomic_path
from ...kinds.probes import ProbeBake
from .exports import dropped_bands, three_coefficients

THREE_FORMAT = "prtkit-probe-grid-three"
#: What ``prtkit relight`` writes the three.js form to.
THREE_SUFFIX = ".three.json"


def three_probe_grid(bake: ProbeBake, incident, source: dict | None = None) -> dict[str, Any]:
    """The JSON object of the three.js form: the grid and, per probe, ``position``, ``valid`` and ``sh``
    (``SphericalHarmonics3.toArray()``: 27 numbers, coefficient k's r, g, b at 3k .. 3k + 2).

    A constant incident radiance 1 at each probe: ``sh[0]`` is 2 sqrt(pi), so three's getIrradianceAt gives pi:

    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.probes import bake_probes
    >>> from prtkit.lights import constant
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> bake = bake_probes(tri, (2, 1, 1), bounds=((0, 0.1, -1), (1, 1, 0)), order=2, rays=16)
    >>> g = three_probe_grid(bake, np.stack([constant(1.0, order=2)] * 2))
    >>> g["grid_counts"], len(g["probes"]), len(g["probes"][0]["sh"]), round(g["probes"][1]["sh"][0] * 0.886227, 5)
    ([2, 1, 1], 2, 27, 3.14159)
    """
    inc = np.asarray(incident, dtype=np.float64)
    probes = [
        {
            "position": [float(v) for v in bake.positions[p]],
            "valid": bool(bake.valid[p]),
            "sh": [float(v) + 0.0 for v in three_coefficients(inc[p]).ravel()],
        }
        for p in range(bake.n_probes)
    ]
    lo, hi = np.asarray(bake.bounds, np.float64)
    return {
        "format": THREE_FORMAT,
        "version": 1,
        "frame": "three.js world = glTF: right-handed, +Y up",
        "sh": "THREE.SphericalHarmonics3.toArray() (r187 basis, radiance); getIrradianceAt(n) = irradiance E",
        "use": "new THREE.LightProbe(new THREE.SphericalHarmonics3().fromArray(probe.sh))",
        "dropped_bands": dropped_bands(inc[0]) if len(inc) else 0,
        "grid_bounds": [[float(v) for v in lo], [float(v) for v in hi]],
        "grid_counts": [int(c) for c in bake.counts],
        "cell": [float(v) for v in bake.cell()],
        "index": "p = (i * NY + j) * NZ + k, probe (i, j, k) asked for at lo + (i + 0.5, j + 0.5, k + 0.5) * cell",
        "interpolation": "trilinear in g = (x - lo) / cell - 0.5 (clamped), weight 0 for invalid probes, "
        "renormalised; blend the 27 numbers",
        "source": source or {},
        "probes": probes,
    }


def save_three_probe_grid(path, bake: ProbeBake, incident, source: dict | None = None) -> None:
    """Write :func:`three_probe_grid` to ``path`` (JSON), atomically.

    >>> import os, tempfile
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.probes import bake_probes
    >>> from prtkit.lights import constant
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> bake = bake_probes(tri, (1, 1, 1), bounds=((0, 0.1, -1), (1, 1, 0)), order=2, rays=16)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_three_probe_grid(os.path.join(d, "g.three.json"), bake, constant(1.0, order=2)[None])
    ...     doc = json.loads(open(os.path.join(d, "g.three.json")).read())
    >>> doc["format"], doc["version"], doc["dropped_bands"]
    ('prtkit-probe-grid-three', 1, 0)
    """
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(json.dumps(three_probe_grid(bake, incident, source), indent=1) + "\n")


__all__ = ["THREE_FORMAT", "THREE_SUFFIX", "three_probe_grid", "save_three_probe_grid"]
