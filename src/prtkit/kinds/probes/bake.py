"""Baking a probe grid in a scene: the grid from the bounds and the counts or the spacing, then the transfer."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ...geometry.mesh import Mesh, combine
from ...geometry.warp_raycast import make_ray_scene
from ...transfer import ORDER
from ...transfer.probes import DEPTH_SIZE, PROBE_MODES, PROBE_RAYS, grid_counts, probe_grid, probe_transfer
from ...transfer.probes_bounce import surface_light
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


@dataclass
class ProbeSetup:
    """What a probe bake of a scene needs before it traces (:func:`probe_setup`): the scene's triangles,
    the grid and its points, the arguments of :class:`prtkit.transfer.probes.ProbeJob` and the metadata."""

    meshes: list
    positions: np.ndarray
    faces: np.ndarray
    bounds: np.ndarray
    counts: tuple[int, int, int]
    points: np.ndarray
    job_args: dict
    surface_args: dict | None
    meta: dict


def probe_setup(
    mesh: Mesh,
    counts="auto",
    *,
    bounds=None,
    spacing: float | None = None,
    order: int = ORDER.default,
    rays: int = PROBE_RAYS.default,
    seed: int = 0,
    mode: str = "shadowed",
    bounces: int = 1,
    albedo=None,
    surface_rays: int | None = None,
    blockers: Sequence[Mesh] = (),
    max_shift: float | None = None,
    max_distance: float | None = None,
    depth_size: int = DEPTH_SIZE.default,
    threads: int | None = None,
    block_rays: int | None = None,
    device: str = "cpu",
    quiet: bool = True,
    source: str | None = None,
) -> ProbeSetup:
    """The grid, its points and the tracer's arguments of :func:`bake_probes` (same arguments)."""
    if mode not in PROBE_MODES:
        raise ParameterError("mode", f"probes bake {', '.join(PROBE_MODES)} only, got {mode!r}")
    meshes = [mesh, *blockers]
    positions, faces, _ = combine(meshes)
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
    job_args = {"order": order, "rays": rays, "seed": seed, "mode": mode, "far": far, "max_shift": max_shift,
                "depth_size": depth_size, "max_distance": max_distance, "threads": threads, "quiet": quiet}  # fmt: skip
    if block_rays is not None:
        job_args["block_rays"] = block_rays
    meta: dict = {
        "seed": int(seed),
        "max_shift": None if math.isinf(max_shift) else float(max_shift),
        "blockers": [b.name for b in blockers],
    }
    surface_args = None
    if mode == "interreflected":
        surface_rays = rays if surface_rays is None else surface_rays
        surface_args = {"order": order, "bounces": bounces, "rays": surface_rays, "seed": seed, "albedo": albedo,
                        "max_distance": max_distance, "threads": threads, "device": device, "quiet": quiet}  # fmt: skip
        meta.update(bounces=int(bounces), surface_rays=int(surface_rays))
        if albedo is not None:
            meta["albedo"] = np.asarray(albedo, float).reshape(-1).tolist()
    elif albedo is not None or surface_rays is not None:
        raise ParameterError(
            "albedo" if albedo is not None else "surface_rays", "applies to interreflected probes only"
        )
    if source is not None:
        meta["source"] = Path(source).name
    if device != "cpu":
        meta["tracer"] = device
    if max_distance is not None:
        meta["max_distance"] = float(max_distance)
    return ProbeSetup(meshes, positions, faces, np.stack([lo, hi]), c, points, job_args, surface_args, meta)


def probe_bake_of(setup: ProbeSetup, res) -> ProbeBake:
    """The :class:`ProbeBake` of a setup and its :class:`prtkit.transfer.probes.ProbeTransfer`."""
    return ProbeBake(setup.bounds, setup.counts, res.order, res.rays, res.mode, res.transfer, res.positions,
                     res.requested, res.valid, res.moved, res.back_fraction, res.mean_distance, res.depth, res.far,
                     dict(setup.meta))  # fmt: skip


def bake_probes(mesh: Mesh, counts="auto", **kwargs) -> ProbeBake:
    """Bake a probe grid over ``bounds`` ((lo, hi); default the scene's box) in ``mesh`` (and ``blockers``).

    Keywords: bounds, spacing, order, rays, seed, mode ("shadowed" or "interreflected"), bounces (reflections
    of the surfaces' light, >= 1; interreflected), albedo (one value or RGB overriding the meshes' colours;
    interreflected, grey: its luminance), surface_rays (cosine rays per scene vertex of the surface bake,
    default ``rays``), blockers, max_shift, max_distance, depth_size, threads, block_rays, device, quiet,
    source.  A probe inside geometry may move up to ``max_shift`` (default: half the smallest cell side)
    before it is flagged invalid.  ``counts``, ``spacing``: :func:`grid_of`.  Timings are in ``bake.stats``.

    Examples
    --------
    A probe over a white floor: shadowed it sees the sky only, interreflected also the floor's light.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.kinds.probes import bake_probes
    >>> corners = np.array([[-8.0, 0, 8], [8, 0, 8], [0, 0, -8]])
    >>> floor = Mesh(corners, np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> kw = dict(bounds=((-0.5, 0.5, -0.5), (0.5, 1.5, 0.5)), order=2, rays=512)
    >>> sky = bake_probes(floor, (1, 1, 1), **kw)
    >>> lit = bake_probes(floor, (1, 1, 1), mode="interreflected", bounces=1, surface_rays=16, **kw)
    >>> bool(lit.transfer[0, 0, 0] > sky.transfer[0, 0, 0]), lit.mode, lit.meta["bounces"]
    (True, 'interreflected', 1)
    """
    setup = probe_setup(mesh, counts, **kwargs)
    device = kwargs.get("device", "cpu")
    t0 = time.perf_counter()
    surface = None if setup.surface_args is None else surface_light(setup.meshes, **setup.surface_args)
    scene = make_ray_scene(setup.positions, setup.faces, device)
    res = probe_transfer(scene, setup.points, surface=surface, **setup.job_args)
    bake = probe_bake_of(setup, res)
    bake.stats = {**res.stats, "bake_seconds": time.perf_counter() - t0}
    return bake
