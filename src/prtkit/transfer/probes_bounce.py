"""Interreflected probes: the light the scene's surfaces send toward a probe (docs/probes.md).

A probe ray from p toward w that hits a front face at y brings the radiance y sends back toward p.  The
surfaces are diffuse, so that radiance is the same in every direction: B(y) = T(y) . L, with T the
surface bake's transfer vector at y (:func:`prtkit.transfer.diffuse.bake_diffuse`, albedo / pi included,
docs/conventions.md), interpolated from the hit triangle's vertices by the hit's barycentrics as the
surface bake's own bounces gather it.  Projected onto the probe's SH:

    M_ij = sum_r w_r y_i(w_r) [V_r y_j(w_r) + F_r T_j(y_r)]        (F_r = 1 on a front hit)

The second sum is made exact like the first (:func:`.exact_sums.ray_sums`): both factors are rounded to
fixed-point integers of A and B bits with R * 2**(A + B) <= 2**52, so every partial sum of the float64
product is an integer below 2**53, exact in any order: a probe's bytes depend on its own rays only.
At 1024 rays A = B = 21 bits (a step of 5e-7 of the largest entry), at 2**20 rays 16 bits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..geometry.mesh import Mesh, combine
from .diffuse import bake_diffuse
from .options import BakeOptions


@dataclass
class SurfaceLight:
    """What the scene's surfaces send toward a probe: per vertex of the traced scene the transfer T
    (V, n^2) float64 (exit radiance = T . L) and the triangles (F, 3) of the ray scene, same numbering.

    >>> SurfaceLight([[0, 1, 2]], np.array([[1.0, -4.0], [0.0, 0.0], [0.0, 0.0]])).top  # the largest |T|
    4.0
    >>> SurfaceLight([[0, 1, 3]], np.zeros((3, 1)))
    Traceback (most recent call last):
    prtkit.errors.ParameterError: surface: faces index vertices the transfer does not have
    """

    faces: np.ndarray
    transfer: np.ndarray

    def __post_init__(self):
        self.faces = np.asarray(self.faces, dtype=np.int64)
        self.transfer = np.asarray(self.transfer, dtype=np.float64)
        if self.transfer.ndim != 2 or not np.all(np.isfinite(self.transfer)):
            raise ParameterError("surface", f"expected finite transfer (V, n^2), got shape {self.transfer.shape}")
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= len(self.transfer)):
            raise ParameterError("surface", "faces index vertices the transfer does not have")
        self.top = float(np.max(np.abs(self.transfer))) if self.transfer.size else 0.0


def scene_mesh(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh of ``meshes`` (the scene and its blockers), vertices in order, albedo 1 where a mesh has none.

    >>> from prtkit.geometry.mesh import Mesh
    >>> a = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3))
    >>> b = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3), albedo=np.full((3, 3), 0.5))
    >>> s = scene_mesh([a, b])
    >>> s.faces.tolist(), s.albedo[:, 0].tolist()
    ([[0, 1, 2], [3, 4, 5]], [1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    """
    positions, faces, _ = combine(list(meshes))
    normals = np.vstack([m.normals for m in meshes])
    albedo = None
    if any(m.albedo is not None for m in meshes):
        albedo = np.vstack([np.ones((m.n_vertices, 3)) if m.albedo is None else m.albedo for m in meshes])
    return Mesh(positions, faces, normals, albedo, name="scene")


def surface_light(
    meshes: Sequence[Mesh],
    order: int,
    bounces: int,
    *,
    rays: int = 256,
    seed: int = 0,
    albedo=None,
    max_distance: float | None = None,
    threads: int | None = None,
    device: str = "cpu",
    quiet: bool = True,
) -> SurfaceLight:
    """The exit transfer of every vertex of ``meshes`` for a probe bake of ``bounces`` bounces (>= 1).

    Light reaching a probe after B reflections left its last surface after B - 1 before: the surface
    bake is interreflected with B - 1 bounces (B = 1: shadowed), one grey channel (the Rec. 709
    luminance of the vertex colours, or ``albedo``), ``rays`` cosine rays per vertex.

    Examples
    --------
    A lone upward triangle of albedo 0.5 sees the whole sky: exit radiance 0.5 under a unit sky, so its
    DC term is 0.5 Y_00 = 0.141047.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.probes_bounce import surface_light
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> s = surface_light([tri], 2, 1, rays=16, albedo=0.5)
    >>> s.transfer.shape, round(float(s.transfer[0, 0]), 6)
    ((3, 4), 0.141047)
    """
    if isinstance(bounces, bool) or not isinstance(bounces, (int, np.integer)) or bounces < 1:
        raise ParameterError("bounces", f"interreflected probes need bounces >= 1, got {bounces!r}")
    mesh = scene_mesh(meshes)
    opt = BakeOptions(
        mode="interreflected" if bounces > 1 else "shadowed",
        order=order,
        rays=rays,
        bounces=int(bounces) - 1,
        channels=1,
        seed=seed,
        threads=threads,
        max_distance=max_distance,
        device=device,
        quiet=quiet,
    )
    try:
        res = bake_diffuse(mesh, opt, albedo=albedo)
    except ValueError as exc:  # the options' and the albedo's own checks: "albedo: expected ..."
        name, _, problem = str(exc).partition(": ")
        raise ParameterError(name, problem or str(exc)) from None
    return SurfaceLight(mesh.faces, res.transfer[:, 0, :].astype(np.float64))


def split_bits(rays: int) -> tuple[int, int]:
    """Bits (A, B) of the two fixed-point factors of R = ``rays`` terms: A + B = 52 - ceil(log2 R).

    >>> split_bits(1024)  # 52 - 10 bits in all
    (21, 21)
    """
    total = 52 - max(1, int(rays) - 1).bit_length()
    return total // 2, total - total // 2


def fixed(values: np.ndarray, top: float, bits: int) -> tuple[np.ndarray, int]:
    """``values`` (|v| <= ``top``) as integers (float64) of at most ``bits`` - 1 bits and a margin, and the
    exponent s: values ~ ints * 2**-s (s from ``top`` alone, so the same for every block).

    >>> ints, s = fixed(np.array([0.5, -0.25]), 1.0, 8)
    >>> (ints * 2.0**-s).tolist(), bool(abs(ints).max() < 2**7)
    ([0.5, -0.25], True)
    """
    if top <= 0.0 or not math.isfinite(top):
        return np.zeros_like(values, dtype=np.float64), 0
    s = bits - 1 - math.frexp(top)[1]
    return np.rint(np.ldexp(np.asarray(values, np.float64), s)), s


class BounceGather:
    """The surface term of a block of probes: sum_r w_r y_i(w_r) T_j(y_r) over each probe's front hits.

    One ray of weight x basis 0.5 hitting a triangle whose vertices all send 2: the term is 1, exactly:

    >>> g = BounceGather(SurfaceLight([[0, 1, 2]], np.full((3, 1), 2.0)), np.array([[0.5]]))
    >>> g.gather(1, np.array([True]), np.array([0]), np.array([0.2]), np.array([0.3])).tolist()
    [[[1.0]]]
    """

    def __init__(self, surface: SurfaceLight, weighted_basis: np.ndarray):
        a_bits, self.b_bits = split_bits(len(weighted_basis))
        wb = np.asarray(weighted_basis, np.float64)
        self.qa, self.sa = fixed(wb, float(np.max(np.abs(wb))), a_bits)
        self.qa_t = np.ascontiguousarray(self.qa.T)
        self.surface = surface
        # |(1 - u - v) T0 + u T1 + v T2| <= top * (1 + a float32 rounding of u, v): one bit of margin in fixed()
        self.top = surface.top

    def gather(self, n_probes: int, front: np.ndarray, prim: np.ndarray, u: np.ndarray, v: np.ndarray):
        """(P, n^2, n^2) float64 of ``n_probes`` probes' rays (P * R, probe-major); ``front`` (P * R,) bool
        marks the front hits, ``prim``, ``u``, ``v`` their triangles and barycentrics.

        Two probes of one ray each; only the first hits a front face (vertex values 1, 2, 3 at barycentrics u, v):

        >>> g = BounceGather(SurfaceLight([[0, 1, 2]], np.array([[1.0], [2.0], [3.0]])), np.array([[1.0]]))
        >>> g.gather(2, np.array([True, False]), np.array([0, 0]), np.array([0.5, 0.0]), np.array([0.25, 0.0])).tolist()
        [[[2.0]], [[0.0]]]
        """
        rays, n2 = self.qa.shape
        vals = np.zeros((n_probes * rays, n2))
        idx = np.flatnonzero(front)
        if len(idx) and self.top > 0.0:
            f = self.surface.faces[prim[idx]]
            t = self.surface.transfer
            uu, vv = u[idx].astype(np.float64)[:, None], v[idx].astype(np.float64)[:, None]
            vals[idx] = ((1.0 - uu - vv) * t[f[:, 0]] + uu * t[f[:, 1]]) + vv * t[f[:, 2]]  # fixed order
        qb, sb = fixed(vals, self.top, self.b_bits)
        out = np.matmul(self.qa_t[None], qb.reshape(n_probes, rays, n2))  # integers below 2**53: exact
        return np.ldexp(out, -(self.sa + sb))
