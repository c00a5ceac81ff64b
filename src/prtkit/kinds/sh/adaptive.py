"""Adaptive tessellation: refine a mesh where its transfer varies, bake only the new vertices.

The idea of D3DX's ``ComputeDirectLightingSHAdaptive`` (Direct3D 9 PRT
engine): per-vertex transfer is interpolated linearly across triangles, so a
shadow edge that falls inside a large triangle is lost.  :func:`bake_adaptive`
bakes the mesh, measures how much the transfer changes along every edge
(:func:`edge_variation`), bisects the edges that change more than a threshold
(conforming longest-edge bisection, :mod:`prtkit.geometry.subdivide`), bakes
the new vertices only, against the refined mesh and the blockers, and
repeats up to ``max_subdiv`` levels (docs/adaptive.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ...errors import ParameterError
from ...geometry.mesh import Mesh
from ...geometry.subdivide import edge_lengths, mesh_edges, refine_edges, refined_mesh
from ...limits import LIMITS, limit, memory_problem
from ...transfer import BakeOptions, bake_diffuse
from .build import bake_mesh
from .model import Bake
from .params import MAX_SUBDIV

#: Default ``min_edge``, relative to the bounding-box diagonal of the mesh.
MIN_EDGE_FRACTION = 1e-3
#: Working memory of one refinement level (:func:`level_bytes`), measured on icospheres refined everywhere
#: (peak resident memory): per face of the refined mesh (its edges, the split, the ray scene), per vertex,
#: and per value of a vertex (channels x coefficients: the transfer sets, their concatenation, the variation).
LEVEL_FACE_BYTES, LEVEL_VERTEX_BYTES, LEVEL_VALUE_BYTES = 300, 200, 24
#: What a refused level's message suggests, in API words (the CLI shows its flags).
FEWER_LEVELS = "raise threshold or min_edge, or lower max_subdiv"
#: Edges measured at a time by :func:`edge_variation`.
_EDGE_BLOCK = 1 << 16


def level_bytes(vertices: int, faces: int, options: BakeOptions) -> int:
    """Estimated peak bytes of a refinement level whose mesh has ``vertices`` and ``faces`` (see
    :data:`LEVEL_FACE_BYTES`).

    Examples
    --------
    Per face, per vertex and per value of a vertex (3 channels x 9 coefficients here):

    >>> level_bytes(100, 200, BakeOptions(order=3, channels=3)) == 200 * 300 + 100 * (200 + 24 * 27)
    True
    """
    values = options.channels * options.order**2
    return int(faces) * LEVEL_FACE_BYTES + int(vertices) * (LEVEL_VERTEX_BYTES + LEVEL_VALUE_BYTES * values)


def check_level(level: int, vertices: int, faces: int, options: BakeOptions) -> None:
    """ParameterError naming ``max_subdiv`` when refinement level ``level`` (a mesh of ``vertices`` and
    ``faces``) is over the limit ``mesh_elements`` (vertices, face indices) or its working memory
    (:func:`level_bytes`) over ``bake_bytes`` or what the address-space limit leaves (docs/limits.md).

    Examples
    --------
    >>> check_level(1, 1000, 2000, BakeOptions(order=3)) is None
    True
    >>> check_level(5, 10, 2**26, BakeOptions(order=3))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: max_subdiv: refinement level 5 (10 vertices, 67,108,864 faces) has 201,326,592 ...
    """
    what = f"refinement level {level} ({vertices:,} vertices, {faces:,} faces)"
    cap = limit("mesh_elements")
    if max(vertices, 3 * faces) > cap:
        _, var, _ = LIMITS["mesh_elements"]
        raise ParameterError(
            "max_subdiv",
            f"{what} has {max(vertices, 3 * faces):,} {'vertices' if vertices >= 3 * faces else 'face indices'}, "
            f"over the limit of {cap:,} elements (set {var} to allow more); {FEWER_LEVELS}",
        )
    problem = memory_problem(level_bytes(vertices, faces, options), what)
    if problem is not None:
        raise ParameterError("max_subdiv", f"{problem}; {FEWER_LEVELS}")


@dataclass
class AdaptiveLevel:
    """One refinement level: the mesh it measured and what it added.

    level : 0 for the input mesh; vertices, edges : of the mesh measured;
    max_variation : the largest :func:`edge_variation` over its edges;
    over_threshold : edges above the threshold; split : edges bisected (those
    over the threshold and at least ``min_edge`` long, plus the conformity
    closure); added : new vertices (= split).

    Examples
    --------
    >>> from dataclasses import asdict
    >>> asdict(AdaptiveLevel(0, 4, 5, 0.3, 2, 3, 3))["added"]
    3
    """

    level: int
    vertices: int
    edges: int
    max_variation: float
    over_threshold: int
    split: int
    added: int


def edge_variation(transfer: np.ndarray, edges: np.ndarray, scale: float) -> np.ndarray:
    """(E,) relative change of the transfer along each edge: ||T_a - T_b||_2 / scale.

    transfer : (V, C, n^2) (any trailing shape; flattened per vertex);
    edges : (E, 2) vertex pairs; scale : the reference norm, > 0
    (:func:`transfer_scale`).  The L2 norm over all channels and SH
    coefficients is the largest error, under any light of unit SH norm, of
    the exit radiance B = T . L between the two ends (Cauchy-Schwarz), so the
    threshold bounds the linear interpolation's error relative to the
    typical vertex's radiance.

    Examples
    --------
    Two vertices whose transfer differs by (3, 4) are 5 apart; scale 5 makes that 1.

    >>> t = np.array([[[0.0, 0.0]], [[3.0, 4.0]], [[3.0, 4.0]]])
    >>> edge_variation(t, np.array([[0, 1], [1, 2]]), 5.0).tolist()
    [1.0, 0.0]
    """
    t = np.asarray(transfer).reshape(len(transfer), -1)
    out = np.zeros(len(edges))
    for s in range(0, len(edges), _EDGE_BLOCK):  # blocks of edges: no (E, C n^2) differences at once
        e = edges[s : s + _EDGE_BLOCK]
        d = t[e[:, 0]].astype(np.float64) - t[e[:, 1]].astype(np.float64)
        out[s : s + len(e)] = np.linalg.norm(d, axis=1)
    return out / scale


def transfer_scale(transfer: np.ndarray) -> float:
    """The root-mean-square transfer norm over the vertices (the reference of :func:`edge_variation`).

    Examples
    --------
    >>> round(transfer_scale(np.array([[[3.0, 4.0]], [[0.0, 0.0]]])) ** 2, 9)  # (25 + 0) / 2
    12.5
    """
    t = np.asarray(transfer, dtype=np.float64).reshape(len(transfer), -1)
    return float(np.sqrt(np.mean(np.sum(t * t, axis=1)))) if len(t) else 0.0


def check_adaptive(threshold, max_subdiv, min_edge) -> None:
    """Raise ValueError (naming the option) unless threshold > 0, 0 <= max_subdiv <= MAX_SUBDIV, min_edge > 0.

    Examples
    --------
    >>> check_adaptive(0.1, 3, None) is None
    True
    >>> check_adaptive(0.1, 13, None)
    Traceback (most recent call last):
    ...
    ValueError: max_subdiv: must be 0..12, got 13
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float, np.number)):
        raise ValueError(f"threshold: must be a number > 0, got {threshold!r}")
    if not (math.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold: must be a finite number > 0, got {threshold!r}")
    if isinstance(max_subdiv, bool) or not isinstance(max_subdiv, (int, np.integer)):
        raise ValueError(f"max_subdiv: must be an integer 0..{MAX_SUBDIV}, got {max_subdiv!r}")
    if not 0 <= max_subdiv <= MAX_SUBDIV:
        raise ValueError(f"max_subdiv: must be 0..{MAX_SUBDIV}, got {max_subdiv}")
    if min_edge is not None:
        if isinstance(min_edge, bool) or not isinstance(min_edge, (int, float, np.number)):
            raise ValueError(f"min_edge: must be a number > 0, got {min_edge!r}")
        if not (math.isfinite(min_edge) and min_edge > 0):
            raise ValueError(f"min_edge: must be a finite number > 0, got {min_edge!r}")


def _points(mesh: Mesh, lo: int) -> Mesh:
    """Vertices lo.. of ``mesh`` as a mesh without faces: the baker traces them; the scene is passed as a blocker."""
    albedo = None if mesh.albedo is None else mesh.albedo[lo:]
    return Mesh(mesh.positions[lo:], np.zeros((0, 3), np.int64), mesh.normals[lo:], albedo, name=mesh.name)


def bake_adaptive(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    threshold: float = 0.1,
    max_subdiv: int = 3,
    min_edge: float | None = None,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    store_all: bool = False,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
    on_level=None,
) -> Bake:
    """Bake ``mesh`` with adaptive refinement; the Bake holds the refined mesh.

    mesh : the mesh to bake (refined); blockers : meshes that shadow (and,
    interreflected, reflect) but are neither refined nor output.
    options : diffuse SH options (mode unshadowed, shadowed or
    interreflected; glossy and subsurface bakes are not refined).
    threshold : T > 0, split edges whose :func:`edge_variation` exceeds T
    (relative to the RMS transfer norm of the input mesh's bake).
    max_subdiv : S in 0..MAX_SUBDIV refinement levels (0: a plain bake).
    min_edge : E > 0 in mesh units, edges shorter than E are never split
    (default: 1e-3 of the mesh's bounding-box diagonal).
    on_level : optional callable receiving each :class:`AdaptiveLevel` as it is done.

    Each level may quadruple the faces: before a level is made, its mesh's size is checked against the
    limits (:func:`check_level`; a ParameterError naming ``max_subdiv``).

    Each level bakes only its new vertices (direct transfer: unshadowed or
    shadowed) against the refined mesh plus the blockers; originals keep
    their transfer.  Interreflected mode needs every vertex's transfer at the
    hit points, so the refinement is driven by the shadowed transfer and the
    final refined mesh is baked once in full (shadow rays and bounces) at the
    end.  Vertex order: the input's vertices first, unchanged, then each
    level's new vertices appended.  ``bake.meta["adaptive"]`` records the
    parameters and the levels (docs/adaptive.md); ``bake.stats["levels"]``
    the :class:`AdaptiveLevel` list.

    Examples
    --------
    With ``max_subdiv=0`` it is a plain bake, with its level recorded:

    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_adaptive(quad, BakeOptions(mode="unshadowed", order=2), max_subdiv=0)
    >>> b.transfer.shape, b.stats["levels"][0].vertices
    ((4, 1, 4), 4)
    """
    opt = (options or BakeOptions()).check()
    if opt.mode == "subsurface":
        raise ValueError("mode: adaptive refinement bakes diffuse transfer (unshadowed, shadowed, interreflected)")
    check_adaptive(threshold, max_subdiv, min_edge)
    blockers = list(blockers)
    e_min = float(min_edge) if min_edge is not None else MIN_EDGE_FRACTION * mesh.bounds_diagonal()
    direct_mode = "unshadowed" if opt.mode == "unshadowed" else "shadowed"
    bounce_at_end = opt.mode == "interreflected" and opt.bounces > 0
    d_opt = BakeOptions(**{**asdict(opt), "mode": direct_mode})
    first = bake_mesh(
        mesh, d_opt, blockers=blockers, albedo=albedo, store_all=True, source=source, blocker_sources=blocker_sources
    )
    sets = {k: [np.asarray(v)] for k, v in first.sets.items()}
    scale = transfer_scale(first.transfer)
    levels: list[AdaptiveLevel] = []
    current = mesh
    traced = int(first.stats.get("traced_vertices", 0))
    for level in range(max_subdiv + 1):
        edges, _ = mesh_edges(current.faces)
        transfer = np.concatenate(sets[direct_mode])
        var = edge_variation(transfer, edges, scale) if scale > 0 else np.zeros(len(edges))
        over = var > threshold
        marked = over & (edge_lengths(current.positions, edges) >= e_min)
        last = level == max_subdiv or not marked.any()
        r = None if last else refine_edges(current, marked, lambda v, f, k=level + 1: check_level(k, v, f, opt))
        info = AdaptiveLevel(
            level,
            current.n_vertices,
            len(edges),
            float(var.max()) if len(var) else 0.0,
            int(over.sum()),
            0 if r is None else r.n_new,
            0 if r is None else r.n_new,
        )
        levels.append(info)
        if on_level is not None:
            on_level(info)
        if r is None:
            break
        lo = current.n_vertices
        current = refined_mesh(current, r, level + 1)
        # The new vertices are traced against the whole refined surface (same geometry, split faces).
        part = bake_diffuse(_points(current, lo), d_opt, blockers=[current, *blockers], albedo=albedo)
        traced += int(part.stats.get("traced_vertices", 0))
        for k in sets:
            sets[k].append(np.asarray(part.sets[k]))

    meta = dict(first.meta)
    meta["adaptive"] = {
        "threshold": float(threshold),
        "max_subdiv": int(max_subdiv),
        "min_edge": e_min,
        "measure": "L2 transfer difference / RMS transfer norm",
        "input_vertices": mesh.n_vertices,
        "levels": [asdict(x) for x in levels],
    }
    if bounce_at_end:
        final = bake_mesh(
            current, opt, blockers=blockers, albedo=albedo, store_all=store_all, source=source,
            blocker_sources=blocker_sources,
        )  # fmt: skip
        final.meta["adaptive"] = meta["adaptive"]
        traced += int(final.stats.get("traced_vertices", 0))
        final.stats.update(levels=levels, adaptive_traced_vertices=traced)
        return final
    full = {k: np.concatenate(v).astype(np.float32) for k, v in sets.items()}
    if opt.mode == "interreflected":  # zero bounces: the shadowed transfer
        full["interreflected"] = full["shadowed"]
        meta["bounces"] = 0
    out_sets = full if store_all else {opt.mode: full[opt.mode]}
    bake = Bake(current.positions, current.normals, current.faces, full[opt.mode], opt.order, opt.mode, out_sets, meta)
    bake.stats = {**first.stats, "vertices": current.n_vertices, "faces": current.n_faces}
    bake.stats.update(levels=levels, traced_vertices=traced)
    return bake
