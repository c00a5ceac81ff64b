"""The probe grid's ``.npz`` (docs/probes.md): written atomically and deterministically, read with every
member checked before it is read.

Members: ``format`` ("prtkit-probe-bake"), ``version``, ``basis`` ("sh"), ``convention``, ``grid_bounds``
(2, 3) float64, ``grid_counts`` (3,) int32, ``order``, ``rays``, ``mode``, ``far``, ``probe_transfer``
(P, n^2, n^2) float32, ``probe_positions`` and ``probe_requested`` (P, 3) float32, ``probe_valid`` and
``probe_moved`` (P,) bool, ``probe_back_fraction`` and ``probe_mean_distance`` (P,) float32,
``probe_depth`` (P, S*S, 2) float32, ``meta`` (JSON).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import InputError, PrtkitError
from ...io.atomic import atomic_path
from ...io.npz import NpzReader, deterministic_npz
from ...limits import check_limit
from ...transfer import ORDER
from ..common.members import SH_ONLY, WAVELET_ONLY, read_meta, read_numeric, refuse_foreign, require
from ..common.meta import BASIS_SH, CONVENTION
from .glb import is_probes_glb, load_probes_glb, save_probes_glb
from .model import ProbeBake, validate_probes

PROBES_FORMAT = "prtkit-probe-bake"
PROBES_VERSION = 1
_REQUIRED: tuple[str, ...] = ("grid_bounds", "grid_counts", "order", "rays", "mode", "far", "probe_transfer")
_REQUIRED += ("probe_positions", "probe_requested", "probe_valid", "probe_moved", "probe_back_fraction")
_REQUIRED += ("probe_mean_distance", "probe_depth")


def save_probes(path, bake: ProbeBake, scene=None) -> None:
    """Write a probe grid as .npz or .glb (by suffix), atomically; ``scene`` (a mesh) goes into a .glb only
    (:func:`prtkit.kinds.probes.glb.save_probes_glb`: the viewer draws it)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".glb":
        return save_probes_glb(path, bake, scene)
    return save_probes_npz(path, bake)


def save_probes_npz(path, bake: ProbeBake) -> None:
    """Write a probe grid as .npz, atomically; the same bake gives the same bytes."""
    if Path(path).suffix.lower() != ".npz":
        raise PrtkitError(f"{path}: a probe grid is written as .npz or .glb (docs/probes.md)")
    validate_probes(bake, path)
    arrays = {
        "format": np.array(PROBES_FORMAT),
        "version": np.array(PROBES_VERSION),
        "basis": np.array(BASIS_SH),
        "convention": np.array(CONVENTION),
        "grid_bounds": np.asarray(bake.bounds, np.float64),
        "grid_counts": np.array(bake.counts, np.int32),
        "order": np.array(bake.order),
        "rays": np.array(bake.rays),
        "mode": np.array(bake.mode),
        "far": np.array(float(bake.far)),
        "probe_transfer": bake.transfer.astype(np.float32),
        "probe_positions": bake.positions.astype(np.float32),
        "probe_requested": bake.requested.astype(np.float32),
        "probe_valid": bake.valid.astype(bool),
        "probe_moved": bake.moved.astype(bool),
        "probe_back_fraction": bake.back_fraction.astype(np.float32),
        "probe_mean_distance": bake.mean_distance.astype(np.float32),
        "probe_depth": bake.depth.astype(np.float32),
        "meta": np.array(json.dumps(bake.meta, sort_keys=True)),
    }
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def is_probes_file(path) -> bool:
    """Whether ``path`` is a probe grid: an .npz with a ``probe_transfer`` member (nothing is read) or a .glb
    with the ``PRTKIT_probe_transfer`` root extension; False for anything else or an unreadable file (the
    ordinary reader then says why)."""
    p = Path(path)
    if p.suffix.lower() == ".glb":
        return is_probes_glb(p)
    try:
        if not p.is_file() or p.suffix.lower() != ".npz":
            return False
        with NpzReader(p) as z:
            return "probe_transfer" in z
    except InputError:
        return False


def load_probes(path) -> ProbeBake:
    """Read a probe grid .npz or .glb (by suffix); one-line InputError naming the file when it is not a valid one."""
    p = Path(path)
    if p.suffix.lower() == ".glb":
        return load_probes_glb(p)
    with NpzReader(p) as z:
        require(z, p, _REQUIRED, "probe grid")
        refuse_foreign(z, p, SH_ONLY[:2] + WAVELET_ONLY, "SH or wavelet bake")
        order = int(z.read_scalar("order", "iu", "an integer"))
        rays = int(z.read_scalar("rays", "iu", "an integer"))
        mode = str(z.read_scalar("mode", "U", "a text"))
        far = float(z.read_scalar("far", "f", "a number"))
        if not ORDER.lo <= order <= ORDER.hi:
            raise InputError(p, f"order {order} is outside {ORDER.lo}..{ORDER.hi}")
        meta = read_meta(z, p)
        bounds = read_numeric(z, "grid_bounds", "f", p)
        counts = read_numeric(z, "grid_counts", "iu", p)
        if counts.shape != (3,) or bounds.shape != (2, 3) or counts.min() < 1:
            raise InputError(p, f"grid_counts (3,) >= 1 and grid_bounds (2, 3) expected, got {counts} {bounds.shape}")
        n = int(np.prod(counts.astype(np.int64)))
        check_limit("mesh_elements", n, "probes", p)
        n2 = order * order
        shape, _ = z.header("probe_transfer")
        if tuple(shape) != (n, n2, n2):
            raise InputError(p, f"'probe_transfer' has shape {tuple(shape)}, expected ({n}, {n2}, {n2})")
        arrays = {
            name: read_numeric(z, name, kinds, p, rows=n)
            for name, kinds in (
                ("probe_transfer", "f"),
                ("probe_positions", "f"),
                ("probe_requested", "f"),
                ("probe_valid", "b"),
                ("probe_moved", "b"),
                ("probe_back_fraction", "f"),
                ("probe_mean_distance", "f"),
                ("probe_depth", "f"),
            )
        }
    b = ProbeBake(
        bounds.astype(np.float64),
        tuple(int(c) for c in counts),  # type: ignore[arg-type]
        order,
        rays,
        mode,
        arrays["probe_transfer"].astype(np.float32),
        arrays["probe_positions"].astype(np.float64),
        arrays["probe_requested"].astype(np.float64),
        arrays["probe_valid"].astype(bool),
        arrays["probe_moved"].astype(bool),
        arrays["probe_back_fraction"].astype(np.float32),
        arrays["probe_mean_distance"].astype(np.float32),
        arrays["probe_depth"].astype(np.float32),
        far,
        meta,
    )
    return validate_probes(b, p)
