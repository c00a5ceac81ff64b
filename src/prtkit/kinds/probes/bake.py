"""Baking a probe grid in a scene: the grid from the bounds and the counts or the spacing, then the transfer."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ...geometry.mesh import Mesh, combine
from ...geometry.warp_raycast import make_ray_scene
from ...transfer import ORDER
from ...transfer.probes import DEPTH_SIZE, PROBE_RAYS, grid_counts, probe_grid, probe_transfer
from .model import ProbeBake

#: Probes along the longest side of the bounds for ``counts="auto"`` without a spacing.
AUTO_PROBES = 8


def grid_of(bounds, counts="auto", spacing: float | None = None) -> tuple[int, int, int]:
    """The counts (NX, NY, NZ): given, or ``"auto"``: cells of ``spacing`` (default: the longest side / 8)."""
    lo, hi = (np.asarray(b, np.float64) for b in bounds)
    if isinstance(counts, str):
        if counts != "auto":
            raise ParameterError("probes", f"expected 'auto' or NX,NY,NZ, got {counts!r}")
        if spacing is None:
            spacing = max(float((hi - lo).max()), 1e-12) / AUTO_PROBES
        return grid_counts((lo, hi), float(spacing))
    if spacing is not None:
        raise ParameterError("spacing", "applies to an automatic grid only (counts 'auto')")
    c = tuple(int(x) for x in counts)
    if len(c) != 3 or min(c) < 1:
        raise ParameterError("probes", f"expected three counts >= 1, got {counts!r}")
    return c  # type: ignore[return-value]


def bake_probes(
    mesh: Mesh,
    counts="auto",
    *,
    bounds=None,
    spacing: float | None = None,
    order: int = ORDER.default,
    rays: int = PROBE_RAYS.default,
    seed: int = 0,
    mode: str = "shadowed",
    blockers: Sequence[Mesh] = (),
    max_shift: float | None = None,
    max_distance: float | None = None,
    depth_size: int = DEPTH_SIZE.default,
    threads: int | None = None,
    block_rays: int | None = None,
    device: str = "cpu",
    quiet: bool = True,
    source: str | None = None,
) -> ProbeBake:
    """Bake a probe grid over ``bounds`` ((lo, hi); default the scene's box) in ``mesh`` (and ``blockers``).

    A probe inside geometry may move up to ``max_shift`` (default: half the smallest cell side) before it is
    flagged invalid.  ``counts``, ``spacing``: :func:`grid_of`.  Timings are in ``bake.stats``.
    """
    positions, faces, _ = combine([mesh, *blockers])
    if bounds is None:
        bounds = (positions.min(0), positions.max(0)) if len(positions) else (np.zeros(3), np.zeros(3))
    lo, hi = (np.asarray(b, np.float64).reshape(-1) for b in bounds)
    c = grid_of((lo, hi), counts, spacing)
    points = probe_grid((lo, hi), c)
    cell = (hi - lo) / np.asarray(c, np.float64)
    if max_shift is None:
        sides = cell[cell > 0]
        max_shift = 0.5 * float(sides.min()) if len(sides) else math.inf
    box = np.vstack([positions, lo[None], hi[None]])
    far = max(float(np.linalg.norm(box.max(0) - box.min(0))), 1e-6)
    t0 = time.perf_counter()
    scene = make_ray_scene(positions, faces, device)
    extra = {} if block_rays is None else {"block_rays": block_rays}
    res = probe_transfer(
        scene,
        points,
        order,
        rays,
        seed,
        mode,
        far=far,
        max_shift=max_shift,
        depth_size=depth_size,
        max_distance=max_distance,
        threads=threads,
        quiet=quiet,
        **extra,
    )
    meta: dict = {
        "seed": int(seed),
        "max_shift": None if math.isinf(max_shift) else float(max_shift),
        "blockers": [b.name for b in blockers],
    }
    if source is not None:
        meta["source"] = Path(source).name
    if max_distance is not None:
        meta["max_distance"] = float(max_distance)
    bake = ProbeBake(
        np.stack([lo, hi]),
        c,
        res.order,
        res.rays,
        res.mode,
        res.transfer,
        res.positions,
        res.requested,
        res.valid,
        res.moved,
        res.back_fraction,
        res.mean_distance,
        res.depth,
        res.far,
        meta,
    )
    bake.stats = {**res.stats, "bake_seconds": time.perf_counter() - t0}
    return bake
