"""What every dynamic-scene shader shares: a clip's :class:`Frames`, each object's rigid pose at a time, the loop
over a clip's frames, and the read of a field cache that warns and re-bakes when the file is not sound.

One copy each for the sphere-set, SH-field, wavelet-field and source-field paths (:mod:`.scene`, :mod:`.fields`,
:mod:`.wavelet_fields`, :mod:`.sources`, :mod:`.wavelet_sources`).  ``prepared`` is a
:class:`~prtkit.kinds.dynamic.scene.PreparedScene` (its ``scene`` and ``objects``; not imported here, which
:mod:`.scene` imports).

Example
-------
>>> import numpy as np
>>> out = shade_frames([0.0, 0.5], lambda t: (np.full((2, 3), t), np.zeros((2, 3))), np.array([[0, 1, 1]]))
>>> out.radiance[:, 0, 0].tolist(), out.faces.tolist()
([0.0, 0.5], [[0, 1, 1]])
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...progress import progress
from ...relight.dynamic import rigid_parts


@dataclass
class Frames:
    """radiance (F, V, 3) and world positions (F, V, 3) of all vertices in node order, times (F,) seconds."""

    radiance: np.ndarray
    positions: np.ndarray
    times: np.ndarray
    faces: np.ndarray


def object_poses(prepared, t: float, world=None) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Each object's (R (3, 3), t (3,), s) at time ``t`` in node order: its node's world matrix as rotation, translation
    and uniform scale; InputError naming the scene for a node whose matrix is not such a similarity.  ``world``:
    the frame's world matrices when the caller has them already (``prepared.scene.world_matrices(t)``)."""
    world = prepared.scene.world_matrices(t) if world is None else world
    placed = []
    for o in prepared.objects:
        try:
            placed.append(rigid_parts(world[o.node]))
        except ValueError as exc:
            raise InputError(prepared.scene.path, f"node {o.node}: {exc}") from None
    return placed


def scene_faces(prepared) -> np.ndarray:
    """(F, 3): every object's triangles in node order, as indices into the scene's vertices in that order."""
    faces, base = [], 0
    for o in prepared.objects:
        faces.append(o.mesh.faces + base)
        base += o.mesh.n_vertices
    return np.vstack(faces) if faces else np.zeros((0, 3), np.int64)


def shade_frames(times, shade: Callable[[float], tuple[np.ndarray, np.ndarray]], faces, quiet: bool = True) -> Frames:
    """:class:`Frames` of ``shade(t) -> (radiance (V, 3), positions (V, 3))`` at every
    time of ``times`` (F,), with a progress bar on a terminal."""
    ts = np.asarray(times, dtype=float).ravel()
    rad, pos = [], []
    with progress(len(ts), "shade frames", unit="frame", quiet=quiet) as bar:
        for t in ts:
            r, q = shade(float(t))
            rad.append(r)
            pos.append(q)
            bar.update(1)
    return Frames(np.stack(rad), np.stack(pos), ts, np.asarray(faces))


def added_radiance(times, n_vertices: int, shade: Callable[[float], np.ndarray], label: str, quiet: bool = True):
    """(F, V, 3): ``shade(t) -> (V, 3)`` at every time of ``times`` (what local sources add to a clip's frames)."""
    ts = np.asarray(times, dtype=float).ravel()
    out = np.zeros((len(ts), n_vertices, 3))
    with progress(len(ts), label, unit="frame", quiet=quiet) as bar:
        for k, t in enumerate(ts):
            out[k] = shade(float(t))
            bar.update(1)
    return out


def read_cache(p: Path, read: Callable[[Path], dict], other: type[Exception], what: str) -> dict:
    """``read(p)``, or {}: silently when there is no file or it is ``other`` (another version: its keys differ
    anyway), with one line of warning naming the file and ``what`` is baked again when it is there but not sound."""
    if not p.exists() and not p.is_symlink():
        return {}
    try:
        return read(p)
    except other:
        return {}
    except InputError as exc:
        line = " ".join(str(exc).splitlines())
        print(f"prtkit: warning: {line}; baking the {what} again", file=sys.stderr)
        return {}


__all__ = ["Frames", "added_radiance", "object_poses", "read_cache", "scene_faces", "shade_frames"]
