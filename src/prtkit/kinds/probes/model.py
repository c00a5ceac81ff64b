"""The probe-grid bake: incident-radiance transfer at the cells of a box (docs/probes.md).

A :class:`ProbeBake` holds a grid of NX x NY x NZ probes over ``bounds`` (probe (i, j, k) at the centre of
cell (i, j, k), row (i * NY + j) * NZ + k), and per probe its transfer matrix M (n^2, n^2) from the distant
light's SH to its incident SH (:mod:`prtkit.transfer.probes`), where it was baked and where it was asked
for (a probe inside geometry is moved out, or flagged invalid), and what interpolation reads against leaks:
its validity, the mean distance to the nearest hit and an octahedral map of the mean and mean square of
those distances.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...transfer import ORDER
from ...transfer.probes import PROBE_MODES, probe_grid


@dataclass
class ProbeBake:
    """A probe grid (see the module docstring; P = NX * NY * NZ probes, order n, depth maps S x S)."""

    bounds: np.ndarray  # (2, 3): lo, hi
    counts: tuple[int, int, int]
    order: int
    rays: int
    mode: str
    transfer: np.ndarray  # (P, n^2, n^2) float32
    positions: np.ndarray  # (P, 3) where baked
    requested: np.ndarray  # (P, 3) the grid's points
    valid: np.ndarray  # (P,) bool
    moved: np.ndarray  # (P,) bool
    back_fraction: np.ndarray  # (P,) float32
    mean_distance: np.ndarray  # (P,) float32
    depth: np.ndarray  # (P, S*S, 2) float32: mean, mean square of the hit distance per octahedral texel
    far: float
    meta: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict, repr=False, compare=False)

    kind = "probes"

    @property
    def n_probes(self) -> int:
        return int(self.transfer.shape[0])

    @property
    def depth_size(self) -> int:
        return int(round(np.sqrt(self.depth.shape[1])))

    def cell(self) -> np.ndarray:
        """(3,) the size of one grid cell."""
        return (self.bounds[1] - self.bounds[0]) / np.asarray(self.counts, np.float64)


def validate_probes(b: ProbeBake, path="bake") -> ProbeBake:
    """Check shapes and ranges; InputError naming ``path``."""
    counts = tuple(int(c) for c in b.counts)
    if len(counts) != 3 or min(counts) < 1:
        raise InputError(path, f"grid_counts must be three counts >= 1, got {b.counts!r}")
    p = counts[0] * counts[1] * counts[2]
    bounds = np.asarray(b.bounds, np.float64)
    if bounds.shape != (2, 3) or not np.all(np.isfinite(bounds)) or np.any(bounds[1] < bounds[0]):
        raise InputError(path, "grid_bounds must be finite (2, 3) lo, hi with hi >= lo")
    if not ORDER.lo <= b.order <= ORDER.hi or b.mode not in PROBE_MODES or b.rays < 1:
        raise InputError(path, f"order {b.order}, mode {b.mode!r} or rays {b.rays} out of range")
    n2 = b.order * b.order
    if b.transfer.shape != (p, n2, n2):
        raise InputError(path, f"probe_transfer must be ({p}, {n2}, {n2}) for a {counts} grid, got {b.transfer.shape}")
    for name, a, shape in (
        ("probe_positions", b.positions, (p, 3)),
        ("probe_requested", b.requested, (p, 3)),
        ("probe_valid", b.valid, (p,)),
        ("probe_moved", b.moved, (p,)),
        ("probe_back_fraction", b.back_fraction, (p,)),
        ("probe_mean_distance", b.mean_distance, (p,)),
    ):
        if a.shape != shape:
            raise InputError(path, f"{name} must be {shape}, got {a.shape}")
    s2 = b.depth.shape[1] if b.depth.ndim == 3 else 0
    if b.depth.shape != (p, s2, 2) or s2 < 1 or round(np.sqrt(s2)) ** 2 != s2:
        raise InputError(path, f"probe_depth must be ({p}, S*S, 2), got {b.depth.shape}")
    for name, a in (("probe_transfer", b.transfer), ("probe_positions", b.positions), ("probe_depth", b.depth)):
        if not np.all(np.isfinite(a)):
            raise InputError(path, f"{name} contain NaN or Inf")
    if not (b.far > 0 and np.isfinite(b.far)):
        raise InputError(path, f"far must be > 0, got {b.far!r}")
    if not isinstance(b.meta, dict):
        raise InputError(path, "metadata must be a JSON object")
    b.counts = counts  # type: ignore[assignment]
    return b


def grid_points(b: ProbeBake) -> np.ndarray:
    """The grid's points (P, 3) (where the probes were asked for)."""
    return probe_grid(b.bounds, b.counts)


def probes_summary(b: ProbeBake) -> dict:
    """What ``prtkit info`` reports of a probe grid."""
    return {
        "kind": "PRT probe grid",
        "probes": b.n_probes,
        "grid": list(b.counts),
        "bounds": [float(x) for x in np.asarray(b.bounds).ravel()],
        "order": b.order,
        "rays": b.rays,
        "mode": b.mode,
        "valid_probes": int(b.valid.sum()),
        "moved_probes": int(b.moved.sum()),
        "invalid_probes": int((~b.valid).sum()),
        "depth_size": b.depth_size,
        "far": b.far,
        **{k: v for k, v in b.meta.items()},
    }
