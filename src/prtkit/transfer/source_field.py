"""Source radiance fields (Zhou, Hu, Lin, Guo & Shum 2005, section 3.2): local light sources with shape.

A source radiance field (SRF) is baked once per rigid light-emitting object (an area lamp, a bulb in a
lampshade), in the object's own frame: at the sample points p of :mod:`prtkit.transfer.shadow_field`
(the same shells and direction grid about the object's bounding sphere) the SH of the radiance that
arrives from the object, per linear RGB channel c,

    S_kc(p) = integral_S2 L_c(p, w) Y_k(w) dw,

where a ray p + t w whose first hit on the object is the front of an emissive triangle (or either side
of a double-sided one) carries that triangle's emitted radiance (glTF: ``emissiveFactor`` times
``KHR_materials_emissive_strength``), and one that hits any other part of the object (the shade, the
back of a one-sided panel) or misses it carries 0.  A receiver then takes B = T . (S * V_1 * ... * V_m)
(Zhou et al. section 4, "local light source"), with S looked up and rotated as an occlusion field is
(:mod:`prtkit.relight.source_field`).

Sampling: the rays of each sample point are the shadow fields' fixed spherical-Fibonacci cone pattern
(:func:`~prtkit.transfer.shadow_field.cone_pattern`), but over the cone that holds the bounding sphere of
the *emissive* triangles (the whole sphere from inside it): a ray outside that cone cannot reach an
emitter, so every ray counts where a lamp is small inside a large shade.

Bit-identical bakes, the shadow fields' trick carried over to radiance: the directions come from + - * /
and sqrt only, Embree answers each ray alone, and the basis is rounded to the fixed-point grid on which
every sum of up to ``rays`` values is exact.  The rays of one point are grouped by the distinct emitted
radiance they hit (one group per emissive material, as a rule); each group's sum of the basis is exact,
so any summation order gives its bits, and the groups are weighted by their radiance and added in one
fixed order, elementwise.  So the field's bytes depend on the mesh, the emission and the options alone.
Emission per corner (a texture) varies across each face: there each ray's radiance is interpolated at its
hit point and the sums run in the rays' fixed order (``np.bincount``), which gives the same bits too.

Example
-------
>>> import numpy as np, trimesh
>>> from prtkit.transfer.shadow_field import FieldOptions
>>> ball = trimesh.creation.icosphere(2, radius=0.5)
>>> emission = np.tile([2.0, 1.0, 0.5], (len(ball.faces), 1))
>>> f = bake_source_field(ball.vertices, ball.faces, emission, FieldOptions(shells=4, n_theta=5, n_phi=8, rays=64))
>>> f.coeffs.shape, f.coeffs.dtype.name
((4, 5, 8, 16, 3), 'float32')
>>> dc = f.coeffs[2, 0, 0, 0] / np.sqrt(4 * np.pi)  # at d = 2.52 radii: Le times the cap's solid angle / 4 pi
>>> d = f.radii[2] / 0.5
>>> bool(np.allclose(dc, np.array([2.0, 1.0, 0.5]) * (1 - np.sqrt(1 - 1 / d**2)) / 2, rtol=0.03))
True
>>> float(f.coeffs[0].max())  # inside the ball: only the backs of its one-sided faces
0.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..geometry.raycast import RayScene, default_threads
from ..sh import eval_basis
from .shadow_field import (
    BOUND_MARGIN,
    FIELD_BLOCK_RAYS,
    FieldOptions,
    OcclusionField,
    bounding_sphere,
    complete_frame,
    cone_pattern,
    fixed_point_shift,
    sample_points,
    shell_radii,
)
from .tracing import map_window

#: At most this many distinct emitted radiances per source (each is one exact sum per sample point).
MAX_EMISSION_GROUPS = 256
#: The (point, group) sums held per work block: bounds the block's memory for many groups.
GROUP_BLOCK = 1 << 16


@dataclass
class SourceField:
    """A light source's radiance field in its own frame (see the module docstring).

    center (3,), bound: the object's bounding sphere (as its occlusion field's); radii (S,) the shells;
    coeffs (S, T, P, n^2, 3) float32: the SH of the arriving radiance at shell s, polar angle
    pi t / (T - 1) from +Y and azimuth 2 pi p / P, in linear RGB (the units of the emission).

    Examples
    --------
    >>> f = SourceField(np.zeros(3), 1.0, np.array([0.5, 2.0]), np.zeros((2, 3, 4, 9, 3), np.float32))
    >>> f.order, f.nbytes, len(f.channel_fields()), f.channel_fields()[2].coeffs.shape
    (3, 2592, 3, (2, 3, 4, 9))
    """

    center: np.ndarray
    bound: float
    radii: np.ndarray
    coeffs: np.ndarray
    #: One occlusion-field view per channel (what the look-up interpolates), made on first use.
    channels: list[OcclusionField] | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def order(self) -> int:
        """The SH order n (n^2 coefficients per sample point and channel)."""
        return math.isqrt(self.coeffs.shape[-2])

    @property
    def nbytes(self) -> int:
        """Bytes of the stored field (its coefficients)."""
        return int(self.coeffs.nbytes)

    def channel_fields(self) -> list[OcclusionField]:
        """The three channels as :class:`~prtkit.transfer.shadow_field.OcclusionField` s of the same grid: the
        look-up of an occlusion field (interpolation, rotation) is linear, so it serves radiance as it is."""
        if self.channels is None:
            self.channels = [
                OcclusionField(self.center, self.bound, self.radii, np.ascontiguousarray(self.coeffs[..., c]))
                for c in range(self.coeffs.shape[-1])
            ]
        return self.channels

    @classmethod
    def from_channels(cls, channels: list[OcclusionField]) -> SourceField:
        """The source field whose channels are ``channels`` (one grid, as :meth:`channel_fields` gives).

        >>> f = SourceField(np.zeros(3), 1.0, np.array([0.5, 2.0]), np.ones((2, 3, 4, 4, 3), np.float32))
        >>> bool(np.array_equal(SourceField.from_channels(f.channel_fields()).coeffs, f.coeffs))
        True
        """
        first = channels[0]
        coeffs = np.stack([np.asarray(c.coeffs, np.float32) for c in channels], axis=-1)
        return cls(np.asarray(first.center, float), float(first.bound), np.asarray(first.radii, float), coeffs)


def check_emission(emission, n_faces: int, double_sided=None, corners: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(emission (F, 3) or (F, 3, 3) float64, double_sided (F,) bool), checked: ParameterError naming the
    parameter.  Per-corner emission (F, 3, 3) (face, corner, channel) that is the same at the three corners
    of every face comes back as (F, 3); other per-corner emission comes back as it is with ``corners``, else
    as each face's mean over its corners (the face's emitted power, for a baker of one radiance per face).

    >>> e, two = check_emission([[1.0, 0, 0]], 1)
    >>> e.tolist(), two.tolist()
    ([[1.0, 0.0, 0.0]], [False])
    >>> check_emission([[1.0, -1.0, 0]], 1)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: emission: expected finite radiances >= 0 of shape (1, 3), got a value -1.0
    """
    e = np.asarray(emission, dtype=np.float64)
    if e.shape not in ((n_faces, 3), (n_faces, 3, 3)):
        raise ParameterError(
            "emission",
            f"expected finite radiances >= 0 of shape ({n_faces}, 3) or ({n_faces}, 3, 3), got shape {e.shape}",
        )
    bad = ~(np.isfinite(e) & (e >= 0))
    if bad.any():
        raise ParameterError(
            "emission", f"expected finite radiances >= 0 of shape ({n_faces}, 3), got a value {float(e[bad][0])!r}"
        )
    if e.ndim == 3 and np.all(e == e[:, :1]):  # the same at every corner: one radiance per face
        e = e[:, 0].copy()
    elif e.ndim == 3 and not corners:
        e = (e[:, 0] + e[:, 1] + e[:, 2]) / 3.0
    if not (e > 0).any():
        raise ParameterError("emission", "no face emits (every radiance is 0): not a light source")
    two = np.zeros(n_faces, bool) if double_sided is None else np.asarray(double_sided)
    if two.shape != (n_faces,) or two.dtype != np.bool_:
        raise ParameterError("double_sided", f"expected booleans of shape ({n_faces},), got {two.dtype} {two.shape}")
    return e, two


def emission_groups(emission: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(radiances (G, 3), group (F,) int64): the distinct non-zero rows of ``emission`` (F, 3), sorted, and
    each face's row among them (-1 for a face that does not emit).

    >>> rad, g = emission_groups(np.array([[0.0, 0, 0], [2, 2, 2], [1, 0, 0], [2, 2, 2]]))
    >>> rad.tolist(), g.tolist()
    ([[1.0, 0.0, 0.0], [2.0, 2.0, 2.0]], [-1, 1, 0, 1])
    """
    lit = (emission > 0).any(axis=1)
    rad, inv = np.unique(emission[lit], axis=0, return_inverse=True)
    group = np.full(len(emission), -1, dtype=np.int64)
    group[lit] = inv.ravel()
    return rad, group


def cone_rays(pts: np.ndarray, center: np.ndarray, bound: float, pattern) -> tuple[np.ndarray, np.ndarray]:
    """(dirs (B, M, 3), solid angle per ray (B,)): the pattern over the cone from each point ``pts`` (B, 3)
    that holds the sphere (``center``, ``bound``), the whole sphere from inside it; + - * / and sqrt only.

    The same construction as the occlusion baker's, with the cone's sphere given apart from the field's
    (here: the emitters'); the two could share this function.

    >>> from prtkit.transfer.shadow_field import cone_pattern
    >>> d, w = cone_rays(np.array([[0.0, 0, 2]]), np.zeros(3), 1.0, cone_pattern(32))
    >>> bool(np.all(d[0] @ [0, 0, -1.0] >= np.sqrt(0.75) - 1e-12)), round(float(w[0] * 32 / np.pi), 6)
    (True, 0.267949)
    """
    u, cph, sph = pattern
    a = center[None, :] - pts
    d = np.sqrt((a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]) + a[:, 2] * a[:, 2])
    safe = d > 0.0
    axis = np.where(safe[:, None], a / np.where(safe, d, 1.0)[:, None], np.array([0.0, 1.0, 0.0]))
    inside = d <= bound
    sin_a = np.where(inside, 1.0, bound / np.where(safe, d, 1.0))
    cos_a = np.where(inside, -1.0, np.sqrt(np.maximum(0.0, 1.0 - sin_a * sin_a)))
    e1, e2 = complete_frame(axis)
    ct = 1.0 - u[None, :] * (1.0 - cos_a[:, None])
    st = np.sqrt(np.maximum(0.0, 1.0 - ct * ct))
    c1, c2 = st * cph[None, :], st * sph[None, :]
    dirs = np.stack([(ct * axis[:, k, None] + c1 * e1[:, k, None]) + c2 * e2[:, k, None] for k in range(3)], axis=-1)
    return dirs, (2.0 * np.pi) * (1.0 - cos_a) / u.size


def emitting_group(scene: RayScene, origins, dirs, face_group: np.ndarray, two_sided: np.ndarray):
    """(prim (N,) int64, group (N,) int64) of rays origins + t dirs (N, 3): the first hit's triangle (-1: a miss)
    and its emission group where the ray meets the front of an emissive triangle (or either side of a
    double-sided one), else -1.  The front test is one dot product in written order (the same bits anywhere).

    >>> quad = RayScene(np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]), np.array([[0, 1, 2], [0, 2, 3]]))
    >>> o, d = np.array([[0.2, -1, 0.1], [0.2, 1, 0.1]]), np.array([[0.0, 1, 0], [0.0, -1, 0]])
    >>> [a.tolist() for a in emitting_group(quad, o, d, np.array([0, 0]), np.zeros(2, bool))]  # faces -Y
    [[0, 0], [0, -1]]
    """
    flat = np.asarray(dirs, dtype=np.float64)
    prim = scene.intersect(origins, flat)[0].astype(np.int64)
    g = np.full(len(prim), -1, dtype=np.int64)
    hit = prim >= 0
    ph, dh = prim[hit], flat[hit]
    nrm = scene.face_normal[ph]
    front = (nrm[:, 0] * dh[:, 0] + nrm[:, 1] * dh[:, 1]) + nrm[:, 2] * dh[:, 2] < 0.0
    g[hit] = np.where(front | two_sided[ph], face_group[ph], -1)
    return prim, g


def _trace_block(scene: RayScene, pts, cone, pattern, groups, order: int) -> np.ndarray:
    """The SH (B, n^2, 3) float64 of the radiance arriving at ``pts`` (B, 3) from the source."""
    rad, face_group, two_sided = groups
    dirs, weight = cone_rays(pts, cone[0], cone[1], pattern)
    b_count, m = dirs.shape[:2]
    flat = dirs.reshape(-1, 3)
    _, g = emitting_group(scene, np.repeat(pts, m, axis=0), flat, face_group, two_sided)
    lit = g >= 0
    shift = fixed_point_shift(m)
    y = eval_basis(flat[lit], order)
    y = np.ldexp(np.rint(np.ldexp(y, shift)), -shift)
    n_groups = len(rad)
    slot = np.repeat(np.arange(b_count, dtype=np.int64), m)[lit] * n_groups + g[lit]
    # Each (point, group) sum adds up to ``rays`` fixed-point values: exact, whatever order bincount takes.
    sums = np.stack([np.bincount(slot, y[:, k], b_count * n_groups) for k in range(y.shape[1])], axis=-1)
    sums = sums.reshape(b_count, n_groups, -1)
    out = np.zeros((b_count, sums.shape[2], 3))
    for j in range(n_groups):  # one fixed order, elementwise
        out += sums[:, j, :, None] * rad[j][None, None, :]
    result: np.ndarray = out * weight[:, None, None]
    return result


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]) + a[:, 2] * b[:, 2]  # written order, not einsum's


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    y = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    return np.stack([x, y, a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def hit_barycentrics(pts, dirs, tri) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of rays pts + t dirs (N, 3) on their hit triangles' corners tri (N, 3, 3), float64 with + - * /
    only (Moller-Trumbore), clipped into the triangle: Embree's float32 hit says which triangle, not where.

    >>> tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    >>> u, v = hit_barycentrics(np.array([[0.25, 0.5, 2.0]]), np.array([[0.0, 0, -1]]), tri)
    >>> float(u[0]), float(v[0])
    (0.25, 0.5)
    """
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pv = _cross(dirs, e2)
    det = _dot(e1, pv)
    det = np.where(det == 0.0, 1.0, det)
    tv = pts - tri[:, 0]
    u = np.clip(_dot(tv, pv) / det, 0.0, 1.0)
    v = np.clip(_dot(dirs, _cross(tv, e1)) / det, 0.0, 1.0)
    over = u + v > 1.0
    s = np.where(over, u + v, 1.0)
    return u / s, v / s


def corner_radiance(emission: np.ndarray, prim: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 3): per-corner ``emission`` (F, 3, 3) of the hit faces ``prim`` (N,) interpolated at barycentrics (u, v).

    >>> e = np.array([[[0.0, 0, 0], [3.0, 0, 0], [0, 0, 6.0]]])
    >>> corner_radiance(e, np.array([0]), np.array([0.5]), np.array([0.25])).tolist()
    [[1.5, 0.0, 1.5]]
    """
    e = emission[prim]
    return ((1.0 - u - v)[:, None] * e[:, 0] + u[:, None] * e[:, 1]) + v[:, None] * e[:, 2]


def _trace_block_corners(scene: RayScene, pts, cone, pattern, emission, two_sided, corners, order: int):
    """:func:`_trace_block` for per-corner emission (F, 3, 3): each lit ray carries its hit point's
    radiance, the corners' interpolated by its barycentrics, summed per point in the rays' fixed order."""
    dirs, weight = cone_rays(pts, cone[0], cone[1], pattern)
    b_count, m = dirs.shape[:2]
    flat = dirs.reshape(-1, 3)
    origin = np.repeat(pts, m, axis=0)
    prim, g = emitting_group(scene, origin, flat, np.zeros(len(emission), np.int64), two_sided)
    lit = np.flatnonzero(g >= 0)
    u, v = hit_barycentrics(origin[lit], flat[lit], corners[prim[lit]])
    rad = corner_radiance(emission, prim[lit], u, v)
    shift = fixed_point_shift(m)
    y = eval_basis(flat[lit], order)
    y = np.ldexp(np.rint(np.ldexp(y, shift)), -shift)
    point = lit // m
    out = np.zeros((b_count, y.shape[1], 3))
    for k in range(y.shape[1]):  # bincount adds in the rays' order: the same bits on any CPU
        for c in range(3):
            out[:, k, c] = np.bincount(point, y[:, k] * rad[:, c], b_count)
    result: np.ndarray = out * weight[:, None, None]
    return result


def bake_source_field(
    positions,
    faces,
    emission,
    options: FieldOptions | None = None,
    double_sided=None,
    threads: int | None = None,
    block_points: int | None = None,
) -> SourceField:
    """The radiance field of the triangle mesh (positions (V, 3), faces (F, 3)) in its own frame.

    emission : (F, 3) linear RGB radiance each face emits from its front (counter-clockwise) side, >= 0, at
    most :data:`MAX_EMISSION_GROUPS` distinct non-zero rows; 0 for the non-emissive parts (a shade), which
    block; or (F, 3, 3) the radiance at each face's three corners (an ``emissiveTexture`` sampled at the
    vertices, :func:`prtkit.io.gltf_emissive.mesh_emission`), linear across the face: each ray carries
    the radiance at its hit point (its barycentrics recomputed in float64 from the hit triangle), summed
    per point in the rays' fixed order.  double_sided : (F,) bool, faces that emit from both sides (glTF
    ``doubleSided``; default none).
    options : :class:`~prtkit.transfer.shadow_field.FieldOptions`, the occlusion fields' sampling;
    threads, block_points : as :func:`~prtkit.transfer.shadow_field.bake_occlusion_field`, neither changes a
    bit.  ParameterError naming ``emission`` / ``double_sided`` for bad values; ValueError for an empty mesh.

    Example
    -------
    A one-sided panel facing down lights the points below it and none above:

    >>> quad = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    >>> panel = [[0, 1, 2], [0, 2, 3]]  # counter-clockwise seen from -Y
    >>> opt = FieldOptions(order=2, shells=3, n_theta=5, n_phi=4, rays=64)
    >>> f = bake_source_field(quad, panel, np.ones((2, 3)), opt)
    >>> top, bottom = f.coeffs[1, 0, 0, 0, 0], f.coeffs[1, -1, 0, 0, 0]  # shell 1: above (+Y) and below
    >>> float(top), bool(bottom > 0)
    (0.0, True)
    """
    opt = (options or FieldOptions()).check()
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0 or tri.ndim != 2 or tri.shape[1] != 3 or len(tri) == 0:
        raise ValueError(f"positions, faces: expected (V, 3) and (F, 3) with V, F > 0, got {pos.shape}, {tri.shape}")
    e, two = check_emission(emission, len(tri), double_sided, corners=True)
    per_corner = e.ndim == 3
    rad, face_group = emission_groups(e.max(axis=1) if per_corner else e)  # per corner: the lit faces
    if len(rad) > MAX_EMISSION_GROUPS and not per_corner:
        raise ParameterError("emission", f"{len(rad)} distinct radiances, at most {MAX_EMISSION_GROUPS}")
    center, bound = bounding_sphere(pos)
    bound = max(bound, 1e-12)
    radii = shell_radii(bound, opt)
    pts = sample_points(center, radii, opt.n_theta, opt.n_phi).reshape(-1, 3)
    lit_c, lit_r = bounding_sphere(pos[np.unique(tri[face_group >= 0])])
    cone = (lit_c, max(lit_r, 1e-12 * bound) * (1.0 + BOUND_MARGIN) + BOUND_MARGIN * bound)
    scene = RayScene(pos, tri)
    _ = scene.face_normal  # computed once here, not by the first blocks at the same time
    pattern = cone_pattern(opt.rays)
    groups = 1 if per_corner else len(rad)
    per = max(1, int(block_points) if block_points else min(FIELD_BLOCK_RAYS // opt.rays, GROUP_BLOCK // groups))
    blocks = [(lo, min(lo + per, len(pts))) for lo in range(0, len(pts), per)]
    corners = pos[tri]

    def run(lo: int, hi: int) -> np.ndarray:
        if per_corner:
            return _trace_block_corners(scene, pts[lo:hi], cone, pattern, e, two, corners, opt.order)
        return _trace_block(scene, pts[lo:hi], cone, pattern, (rad, face_group, two), opt.order)

    parts = list(map_window(run, blocks, threads or default_threads()))
    n2 = opt.order * opt.order
    coeffs = np.concatenate(parts).astype(np.float32).reshape(opt.shells, opt.n_theta, opt.n_phi, n2, 3)
    return SourceField(center, float(bound), radii, coeffs)


__all__ = [
    "MAX_EMISSION_GROUPS",
    "SourceField",
    "bake_source_field",
    "check_emission",
    "corner_radiance",
    "cone_rays",
    "emission_groups",
    "emitting_group",
    "hit_barycentrics",
]
