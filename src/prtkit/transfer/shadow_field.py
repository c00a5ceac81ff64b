"""Object occlusion fields (Zhou, Hu, Lin, Guo & Shum 2005, "Precomputed Shadow Fields for Dynamic Scenes").

An object occlusion field (OOF) is baked once per rigid object, in the object's own frame and
independently of any scene: at sample points p on concentric shells around the object the occlusion
the object casts on p, projected to SH (Zhou et al. section 3.1, eq. 2):

    O_k(p) = integral_S2 (1 - V_p(w)) Y_k(w) dw,        V_p(w) = 0 where the object blocks the ray p + t w

i.e. the SH of the *blocked* directions (zero far from the object, the constant sqrt(4 pi) inside a
closed object).  A receiver's visibility is then V = 1 - O for one blocker and the SH product
prod_j (1 - O_j) for several (:mod:`prtkit.relight.shadow_field`).

Sampling (:class:`FieldOptions`): the object's bounding sphere (centre c = the bounding-box centre,
radius R = the farthest vertex), ``shells`` radii in geometric progression from ``inner`` R to
``outer`` R, and on each shell an ``n_theta`` x ``n_phi`` latitude-longitude grid of directions about
+Y (the poles included, so the grid interpolates up to them).  From each sample point ``rays``
directions are cast, a fixed spherical-Fibonacci pattern over the cone that holds the bounding
sphere (the whole sphere from inside it) with weight Omega_cone / rays each: every ray can hit, so
far shells are as well resolved as near ones.

Bit-identical bakes: the directions come from elementwise + - * / and sqrt only (correctly rounded,
the same bits in any block or SIMD path), Embree answers each ray alone, and each point's sum of
the basis over its blocked rays is exact: the basis is rounded to a fixed-point grid (2**-s with s
fixed by the ray count, not by the data) on which every partial sum is representable, as
:func:`prtkit.transfer.exact_sums.ray_sums` does for transfer.  So the field's bytes depend on the mesh
and the options alone, not on ``threads`` or ``block_points``.

Example
-------
>>> import numpy as np, trimesh
>>> from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field
>>> box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
>>> f = bake_occlusion_field(box.vertices, box.faces, FieldOptions(shells=4, n_theta=5, n_phi=8, rays=64))
>>> f.coeffs.shape, f.coeffs.dtype.name
((4, 5, 8, 16), 'float32')
>>> bool(np.isclose(f.coeffs[0, 2, 0, 0], np.sqrt(4 * np.pi)))  # inner shell: inside the box, all blocked
True
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..geometry.raycast import RayScene, default_threads
from ..sh import eval_basis
from .tracing import map_window

#: Highest SH order of a field (the fixed-point sum below assumes |Y| < 2, true far beyond it).
MAX_FIELD_ORDER = 8
#: Rays per work block (one Embree call) of the field baker.
FIELD_BLOCK_RAYS = 1 << 16
#: The bounding sphere used for the ray cones is R (1 + BOUND_MARGIN): no ray that could hit is left out.
BOUND_MARGIN = 1e-4


def check_shells(inner, outer) -> None:
    """The shells' span, in bounding-sphere radii, as every field's options take it: ParameterError naming
    ``inner`` unless 0 < inner < outer <= 64.

    >>> check_shells(0.5, 8.0)
    >>> check_shells(2.0, 1.0)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: inner: shell radii must satisfy 0 < inner < outer <= 64, got 2.0, 1.0
    """
    if not (0.0 < float(inner) < float(outer) <= 64.0):
        raise ParameterError("inner", f"shell radii must satisfy 0 < inner < outer <= 64, got {inner}, {outer}")


@dataclass(frozen=True)
class FieldOptions:
    """How an occlusion field is sampled; each option owns its range here.

    order : SH order (1..8; 4 as the dynamic scenes); shells : concentric shells (>= 2);
    inner, outer : the first and last shell radius in bounding radii (0 < inner < outer, outer <= 64);
    n_theta : latitude rows, poles included (>= 3); n_phi : longitudes (>= 4); rays : rays per sample
    point over the cone that holds the object (16..65536).

    Examples
    --------
    >>> FieldOptions().check().shells, FieldOptions(order=2).fields()["order"]
    (16, 2)
    """

    order: int = 4
    shells: int = 16
    inner: float = 0.25
    outer: float = 8.0
    n_theta: int = 17
    n_phi: int = 32
    rays: int = 256

    def check(self) -> FieldOptions:
        """Self, or ParameterError naming the option out of range.

        Examples
        --------
        >>> FieldOptions(inner=2.0, outer=1.0).check()
        Traceback (most recent call last):
        ...
        prtkit.errors.ParameterError: inner: shell radii must satisfy 0 < inner < outer <= 64, got 2.0, 1.0
        >>> FieldOptions(rays=8).check()
        Traceback (most recent call last):
        ...
        prtkit.errors.ParameterError: rays: must be an integer 16..65536, got 8
        """
        for name, lo, hi in (
            ("order", 1, MAX_FIELD_ORDER),
            ("shells", 2, 256),
            ("n_theta", 3, 512),
            ("n_phi", 4, 1024),
            ("rays", 16, 1 << 16),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ParameterError(name, f"must be an integer {lo}..{hi}, got {v!r}")
        check_shells(self.inner, self.outer)
        return self

    def fields(self) -> dict:
        """The options as a plain dict (what a cache key holds).

        Examples
        --------
        >>> sorted(FieldOptions().fields()) == sorted(["order", "shells", "inner", "outer", "n_theta", "n_phi", "rays"])
        True
        """
        return dataclasses.asdict(self)


@dataclass
class OcclusionField:
    """An object's occlusion field in its own frame (see the module docstring).

    center (3,) and bound (the bounding sphere); radii (S,) the shells; coeffs (S, T, P, n^2) float32 the
    SH of the blocked directions at shell s, polar angle pi t / (T - 1) from +Y and azimuth 2 pi p / P
    (the sample point c + r_s (sin th cos ph, cos th, sin th sin ph)).

    Examples
    --------
    >>> f = OcclusionField(np.zeros(3), 1.0, np.array([0.5, 2.0]), np.zeros((2, 3, 4, 9), np.float32))
    >>> f.order, f.nbytes
    (3, 864)
    """

    center: np.ndarray
    bound: float
    radii: np.ndarray
    coeffs: np.ndarray
    #: The lookup's table in per-direction frames (:func:`prtkit.relight.shadow_field.local_table`), made on first use.
    local: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def order(self) -> int:
        """The SH order n of the field (n^2 coefficients per sample point).

        Examples
        --------
        >>> OcclusionField(np.zeros(3), 1.0, np.ones(2), np.zeros((2, 3, 4, 16), np.float32)).order
        4
        """
        return math.isqrt(self.coeffs.shape[-1])

    @property
    def nbytes(self) -> int:
        """Bytes of the stored field (its coefficients).

        Examples
        --------
        >>> OcclusionField(np.zeros(3), 1.0, np.ones(2), np.zeros((2, 3, 4, 16), np.float32)).nbytes  # 4 bytes each
        1536
        """
        return int(self.coeffs.nbytes)


def bounding_sphere(positions: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, radius): the bounding-box centre and the distance to the farthest vertex from it.

    Examples
    --------
    >>> c, r = bounding_sphere(np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0.0]]))
    >>> c.tolist(), round(r**2, 9)  # the farthest vertex, (0, 0, 0), is sqrt(2) away
    ([1.0, 1.0, 0.0], 2.0)
    """
    p = np.asarray(positions, dtype=np.float64)
    c = 0.5 * (p.min(0) + p.max(0))
    q = p - c
    r = float(np.sqrt(((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2]).max()))
    return c, r


def shell_radii(bound: float, options: FieldOptions) -> np.ndarray:
    """The shells' radii (S,): geometric from ``inner`` to ``outer`` bounding radii.

    Examples
    --------
    Geometric: each shell is (outer / inner)^(1 / (S - 1)) times the one inside it.

    >>> shell_radii(2.0, FieldOptions(shells=3, inner=0.5, outer=8.0)).tolist()
    [1.0, 4.0, 16.0]
    """
    s = np.arange(options.shells, dtype=np.float64) / (options.shells - 1)
    radii: np.ndarray = bound * options.inner * (options.outer / options.inner) ** s
    return radii


def grid_directions(n_theta: int, n_phi: int) -> np.ndarray:
    """The unit directions (T, P, 3) of a shell's latitude-longitude grid (poles included).

    Examples
    --------
    The first row is the pole +Y and the last -Y, whatever the azimuth:

    >>> u = grid_directions(3, 4) + 0.0  # + 0.0 turns a -0.0 into 0.0
    >>> u.shape, u[0, 2].tolist(), u[2, 1].tolist(), bool(np.allclose(np.linalg.norm(u, axis=-1), 1))
    ((3, 4, 3), [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], True)
    """
    th = np.pi * np.arange(n_theta) / (n_theta - 1)
    ph = 2.0 * np.pi * np.arange(n_phi) / n_phi
    st = np.sin(th)
    st[[0, -1]] = 0.0  # the poles exactly: every azimuth is the same point
    ct = np.cos(th)
    ct[0], ct[-1] = 1.0, -1.0
    return np.stack(
        [
            st[:, None] * np.cos(ph)[None],
            np.broadcast_to(ct[:, None], (n_theta, n_phi)),
            st[:, None] * np.sin(ph)[None],
        ],
        axis=-1,
    )


def sample_points(center: np.ndarray, radii: np.ndarray, n_theta: int, n_phi: int) -> np.ndarray:
    """The field's sample points (S, T, P, 3) in the object's frame.

    Examples
    --------
    >>> pts = sample_points(np.array([1.0, 0, 0]), np.array([1.0, 3.0]), 3, 4)
    >>> pts.shape, pts[1, 0, 0].tolist()  # shell 1, the pole: centre + 3 (0, 1, 0)
    ((2, 3, 4, 3), [1.0, 3.0, 0.0])
    """
    u = grid_directions(n_theta, n_phi)
    return np.asarray(center, float) + radii[:, None, None, None] * u[None]


def cone_pattern(rays: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fixed spherical-Fibonacci pattern: (u, cos phi, sin phi), each (rays,); a ray's polar cosine
    about the cone's axis is 1 - u (1 - cos alpha), so the pattern covers any cone uniformly.

    Examples
    --------
    The u values are the midpoints of ``rays`` equal steps of [0, 1]: uniform in the cone's solid angle.

    >>> u, c, s = cone_pattern(4)
    >>> u.tolist(), bool(np.allclose(c * c + s * s, 1))
    ([0.125, 0.375, 0.625, 0.875], True)
    """
    i = np.arange(rays, dtype=np.float64)
    u = (i + 0.5) / rays
    phi = 2.0 * np.pi * ((i * 0.6180339887498949) % 1.0)
    return u, np.cos(phi), np.sin(phi)


def complete_frame(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (B, 3) completing each unit axis a (B, 3) to an orthonormal frame (Duff et al. 2017),
    written out in + - * / only (the same bits on any CPU).

    >>> e1, e2 = complete_frame(np.array([[0.0, 0.0, 1.0]]))
    >>> e1.tolist(), e2.tolist()
    ([[1.0, -0.0, -0.0]], [[-0.0, 1.0, -0.0]])
    """
    x, y, z = a[:, 0], a[:, 1], a[:, 2]
    sign = np.where(z >= 0.0, 1.0, -1.0)
    s = -1.0 / (sign + z)
    b = x * y * s
    e1 = np.stack([1.0 + sign * x * x * s, sign * b, -sign * x], axis=1)
    e2 = np.stack([b, sign + y * y * s, -y], axis=1)
    return e1, e2


def fixed_point_shift(rays: int) -> int:
    """s with every sum of up to ``rays`` values that are multiples of 2**-s below 2 in size exact in float64.

    >>> fixed_point_shift(1024)
    41
    """
    return 52 - max(1, rays - 1).bit_length() - 1


def _trace_block(scene: RayScene, pts: np.ndarray, center, bound: float, pattern, order: int) -> np.ndarray:
    """The SH (B, n^2) float64 of the blocked directions at points ``pts`` (B, 3)."""
    u, cph, sph = pattern
    m = u.size
    a = center[None, :] - pts
    d = np.sqrt((a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]) + a[:, 2] * a[:, 2])
    safe = d > 0.0
    axis = np.where(safe[:, None], a / np.where(safe, d, 1.0)[:, None], np.array([0.0, 1.0, 0.0]))
    inside = d <= bound
    sin_a = np.where(inside, 1.0, bound / np.where(safe, d, 1.0))
    cos_a = np.where(inside, -1.0, np.sqrt(np.maximum(0.0, 1.0 - sin_a * sin_a)))
    e1, e2 = complete_frame(axis)
    ct = 1.0 - u[None, :] * (1.0 - cos_a[:, None])  # (B, M)
    st = np.sqrt(np.maximum(0.0, 1.0 - ct * ct))
    c1, c2 = st * cph[None, :], st * sph[None, :]
    dirs = np.stack(
        [(ct * axis[:, k, None] + c1 * e1[:, k, None]) + c2 * e2[:, k, None] for k in range(3)], axis=-1
    ).reshape(-1, 3)
    origins = np.repeat(pts, m, axis=0)
    blocked = scene.occluded(origins, dirs).reshape(len(pts), m)
    shift = fixed_point_shift(m)
    y = eval_basis(dirs, order)
    y = np.ldexp(np.rint(np.ldexp(y, shift)), -shift).reshape(len(pts), m, -1)
    sums = np.einsum("bm,bmk->bk", blocked.astype(np.float64), y)  # exact: integers times 2**-shift
    weight = (2.0 * np.pi) * (1.0 - cos_a) / m
    out: np.ndarray = sums * weight[:, None]
    return out


def bake_occlusion_field(
    positions,
    faces,
    options: FieldOptions | None = None,
    threads: int | None = None,
    block_points: int | None = None,
) -> OcclusionField:
    """The occlusion field of the triangle mesh (positions (V, 3), faces (F, 3)) in its own frame.

    options : :class:`FieldOptions` (default: order 4, 16 shells 0.25..8 R, 17 x 32 directions, 256 rays);
    threads : worker threads (default all cores); block_points : sample points per Embree call (default
    about 65536 rays).  Neither changes a bit of the result.  Cost: S T P ``rays`` rays (16 x 17 x 32 x 256
    = 2.2M by default).  ValueError for an empty mesh.

    Example
    -------
    >>> import numpy as np, trimesh
    >>> ball = trimesh.creation.icosphere(2, radius=0.5)
    >>> opt = FieldOptions(order=2, shells=3, inner=0.5, outer=4.0, n_theta=3, n_phi=4, rays=512)
    >>> f = bake_occlusion_field(ball.vertices, ball.faces, opt)
    >>> f.radii.round(3).tolist()
    [0.25, 0.707, 2.0]
    >>> dc = f.coeffs[2, 0, 0, 0] / np.sqrt(4 * np.pi)  # blocked solid angle / 4 pi at distance 2
    >>> bool(abs(dc - (1 - np.sqrt(1 - 0.25**2)) / 2) < 2e-3)
    True
    """
    opt = (options or FieldOptions()).check()
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0 or tri.ndim != 2 or tri.shape[1] != 3 or len(tri) == 0:
        raise ValueError(f"positions, faces: expected (V, 3) and (F, 3) with V, F > 0, got {pos.shape}, {tri.shape}")
    center, bound = bounding_sphere(pos)
    bound = max(bound, 1e-12)
    radii = shell_radii(bound, opt)
    pts = sample_points(center, radii, opt.n_theta, opt.n_phi).reshape(-1, 3)
    scene = RayScene(pos, tri)
    pattern = cone_pattern(opt.rays)
    cone_bound = bound * (1.0 + BOUND_MARGIN)
    per = max(1, int(block_points) if block_points else FIELD_BLOCK_RAYS // opt.rays)
    blocks = [(lo, min(lo + per, len(pts))) for lo in range(0, len(pts), per)]

    def run(lo: int, hi: int) -> np.ndarray:
        return _trace_block(scene, pts[lo:hi], center, cone_bound, pattern, opt.order)

    parts = list(map_window(run, blocks, threads or default_threads()))
    n2 = opt.order * opt.order
    coeffs = np.concatenate(parts).astype(np.float32).reshape(opt.shells, opt.n_theta, opt.n_phi, n2)
    return OcclusionField(center, float(bound), radii, coeffs)


__all__ = [
    "check_shells",
    "complete_frame",
    "fixed_point_shift",
    "FIELD_BLOCK_RAYS",
    "MAX_FIELD_ORDER",
    "FieldOptions",
    "OcclusionField",
    "bake_occlusion_field",
    "bounding_sphere",
    "cone_pattern",
    "grid_directions",
    "sample_points",
    "shell_radii",
]
