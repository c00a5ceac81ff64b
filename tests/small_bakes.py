"""Tiny bakes built in code for the viewer tests (no ray casting): the octahedron and its random transfer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The unit octahedron: its six vertices (also its normals) and eight outward faces.
OCTAHEDRON_VERTICES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32)
OCTAHEDRON_FACES = np.array([[0, 2, 4], [4, 2, 1], [1, 2, 5], [5, 2, 0], [4, 3, 0], [1, 3, 4], [5, 3, 1], [0, 3, 5]])


def small_bake(path: Path, order: int = 3, channels: int = 3, sets=("unshadowed",)) -> Path:
    """A tiny octahedron bake written with prtkit's own save_glb: uniform(0, 0.3) transfer per set (seed 0,
    drawn in the order of ``sets``), the first set its mode."""
    from prtkit.kinds.sh.glb import save_glb
    from prtkit.kinds.sh.model import Bake

    v, f = OCTAHEDRON_VERTICES, OCTAHEDRON_FACES
    rng = np.random.default_rng(0)
    t = {s: rng.uniform(0, 0.3, (6, channels, order * order)).astype(np.float32) for s in sets}
    save_glb(path, Bake(v, v.copy(), f, t[sets[0]], order, sets[0], t, {"source": "octahedron"}))
    return path
