"""Object occlusion fields in Haar wavelets on the cube (Zhou, Hu, Lin, Guo & Shum 2005, section 3.1 and 5).

The all-frequency twin of :mod:`prtkit.transfer.shadow_field`: at the same sample points (concentric
shells around the object's bounding sphere, a latitude-longitude grid of directions on each,
:func:`~prtkit.transfer.shadow_field.sample_points`) the object's *blocked directions* as seen from the
point, stored as a cube map of ``cube_size`` N texels per face (:mod:`prtkit.wavelet.cube`):

    O_p = fraction of texel p's sub x sub rays (its sub-texel centres) that hit the object     (0..1)

so the receiver's visibility is 1 - O for one blocker (Ng, Ramamoorthi & Hanrahan 2003's visibility
cube, per object).  Each cube is Haar-transformed (:func:`prtkit.wavelet.cube_to_wavelet`) and only its
``terms`` largest coefficients are kept, sparse (the paper stores the wavelet OOF sparse): indices (int32)
and values (float32) per sample point.

The frame of a sample (prtkit's choice, as the SH fields' ``local_table``): each sample's cube is taken in
the frame F(u) = [e_theta | u | e_phi] of its direction u from the centre (columns: d theta, the direction
itself, d phi), so the object is always seen about local -Y and its image changes slowly from sample to
sample; interpolation between neighbouring samples moves little.  Cube texel directions d are cast as
F(u) d in the object's frame.  Only the rays inside the cone that holds the bounding sphere are cast
(seen from shell s the same local cone for every sample: -d_y >= cos alpha_s); the others miss.

Bit-identical bakes: the directions are fixed (no seed), Embree answers each ray alone, the fraction is a
count over sub^2 (exact), the transform is elementwise, and the top-K selection is a stable sort; the
field depends on the mesh and the options alone, not on ``threads``.

Example
-------
>>> import numpy as np, trimesh
>>> ball = trimesh.creation.icosphere(2, radius=0.5)
>>> opt = WaveletFieldOptions(cube_size=8, terms=64, shells=3, inner=0.5, outer=4.0, n_theta=3, n_phi=4)
>>> f = bake_wavelet_field(ball.vertices, ball.faces, opt)
>>> f.indices.shape, f.values.dtype.name, f.size
((3, 3, 4, 64), 'float32', 8)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import wavelet
from ..errors import ParameterError
from ..geometry.raycast import RayScene, default_threads
from .shadow_field import BOUND_MARGIN, bounding_sphere, check_shells, grid_directions, sample_points, shell_radii
from .tracing import map_window

#: Rays per work block (one Embree call) of the wavelet field baker.
WAVELET_FIELD_BLOCK_RAYS = 1 << 17


@dataclass(frozen=True)
class WaveletFieldOptions:
    """How a wavelet occlusion field is sampled and stored; each option owns its range here.

    cube_size : N, texels per face side (a power of two, 2..64); terms : Haar coefficients kept per sample
    point (1..6 N^2); sub : rays per texel side (1..8, sub^2 rays per texel); shells, inner, outer,
    n_theta, n_phi : the sample grid, as :class:`~prtkit.transfer.shadow_field.FieldOptions`.  Cube size and
    terms have no default here: the scene's (``prtkit.kinds.dynamic.wavelet_params``) are passed in.

    Examples
    --------
    >>> WaveletFieldOptions(16, 256).check().shells, WaveletFieldOptions(16, 256).storage_bytes()
    (12, 7667712)
    >>> WaveletFieldOptions(16, 5000).check()
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: field_terms: must be an integer 1..1536 (6 N^2 at cube size 16), got 5000
    """

    cube_size: int
    terms: int
    sub: int = 2
    shells: int = 12
    inner: float = 0.5
    outer: float = 8.0
    n_theta: int = 13
    n_phi: int = 24

    def check(self) -> WaveletFieldOptions:
        """Self, or ParameterError naming the option out of range (``cube_size``, ``field_terms``, ...)."""
        n = self.cube_size
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= 64 or n & (n - 1):
            raise ParameterError("cube_size", f"must be a power of two 2..64, got {n!r}")
        m = 6 * n * n
        k = self.terms
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= m:
            raise ParameterError("field_terms", f"must be an integer 1..{m} (6 N^2 at cube size {n}), got {k!r}")
        for name, lo, hi in (("sub", 1, 8), ("shells", 2, 64), ("n_theta", 3, 129), ("n_phi", 4, 256)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ParameterError(name, f"must be an integer {lo}..{hi}, got {v!r}")
        check_shells(self.inner, self.outer)
        return self

    def fields(self) -> dict:
        """The options as a plain dict (what a cache key holds)."""
        return dataclasses.asdict(self)

    def storage_bytes(self) -> int:
        """Bytes of one field stored with these options: S T P terms x (int32 index + float32 value)."""
        return int(self.shells * self.n_theta * self.n_phi * self.terms * 8)


@dataclass
class WaveletOcclusionField:
    """An object's wavelet occlusion field in its own frame (module docstring).

    center (3,), bound: the bounding sphere; radii (S,): the shells; indices (S, T, P, K) int32 ascending
    into 6 N^2 and values (S, T, P, K) float32: the K kept Haar coefficients of the blocked-fraction cube of
    each sample, in the sample's frame F(u) (:func:`sample_frames`); size: N.

    Examples
    --------
    >>> f = WaveletOcclusionField(np.zeros(3), 1.0, np.ones(2), np.zeros((2, 3, 4, 5), np.int32),
    ...     np.zeros((2, 3, 4, 5), np.float32), 4)
    >>> f.terms, f.nbytes
    (5, 960)
    """

    center: np.ndarray
    bound: float
    radii: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    size: int

    @property
    def terms(self) -> int:
        """K, the coefficients kept per sample point."""
        return int(self.indices.shape[-1])

    @property
    def nbytes(self) -> int:
        """Bytes of the stored field (indices and values)."""
        return int(self.indices.nbytes + self.values.nbytes)

    def dense(self) -> np.ndarray:
        """All coefficients (S, T, P, 6 N^2) float64 (zero outside the kept terms): small fields, tests."""
        s, t, p, k = self.indices.shape
        out = np.zeros((s * t * p, 6 * self.size * self.size))
        rows = np.repeat(np.arange(s * t * p), k)
        out[rows, self.indices.reshape(-1)] = self.values.reshape(-1)
        return out.reshape(s, t, p, -1)


def direction_frames(u: np.ndarray) -> np.ndarray:
    """Frames F (..., 3, 3) whose columns are e_theta, u, e_phi for unit directions u (..., 3) (theta from +Y,
    phi = atan2(z, x)): F carries local +Y to u (at a pole, phi = 0).

    Examples
    --------
    >>> F = direction_frames(np.array([1.0, 0.0, 0.0]))
    >>> (F.round(6) + 0.0).tolist()  # e_theta = -Y, u = +X, e_phi = +Z
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    v = np.asarray(u, dtype=np.float64)
    rho = np.sqrt(v[..., 0] ** 2 + v[..., 2] ** 2)
    phi = np.arctan2(v[..., 2], v[..., 0])
    cp, sp = np.cos(phi), np.sin(phi)
    ct, st = v[..., 1], rho
    e_t = np.stack([ct * cp, -st, ct * sp], axis=-1)
    e_p = np.stack([-sp, np.zeros_like(sp), cp], axis=-1)
    return np.stack([e_t, v, e_p], axis=-1)


def sample_frames(n_theta: int, n_phi: int) -> np.ndarray:
    """The frames (T, P, 3, 3) of a shell's grid directions (:func:`direction_frames`, the poles by azimuth).

    Examples
    --------
    >>> F = sample_frames(3, 4)
    >>> F.shape, bool(np.allclose(F[1, 0, :, 1], [1.0, 0.0, 0.0]))
    ((3, 4, 3, 3), True)
    """
    u = grid_directions(n_theta, n_phi)
    th = np.pi * np.arange(n_theta) / (n_theta - 1)
    ph = 2.0 * np.pi * np.arange(n_phi) / n_phi
    ct, st = np.cos(th)[:, None], np.sin(th)[:, None]
    cp, sp = np.cos(ph)[None], np.sin(ph)[None]
    e_t = np.stack(np.broadcast_arrays(ct * cp, -st, ct * sp), axis=-1)
    e_p = np.stack(np.broadcast_arrays(-sp + 0 * ct, 0 * ct * sp, cp + 0 * ct), axis=-1)
    return np.stack([e_t, u, e_p], axis=-1)


def texel_rays(size: int, sub: int) -> np.ndarray:
    """The fixed local ray directions (6 N^2, sub^2, 3): each texel's sub x sub sub-texel centres.

    Examples
    --------
    >>> texel_rays(2, 2).shape
    (24, 4, 3)
    """
    dirs, _ = wavelet.supersample(size, sub)
    return dirs.reshape(6 * size * size, sub * sub, 3)


def top_terms(coeffs: np.ndarray, terms: int) -> tuple[np.ndarray, np.ndarray]:
    """Per row of ``coeffs`` (B, M): the ``terms`` largest magnitudes (indices (B, K) int32 ascending, values
    (B, K) float32); ties go to the lower index (a stable sort), so the choice is the same on any CPU.

    Examples
    --------
    >>> i, v = top_terms(np.array([[0.0, -3.0, 1.0, 2.0]]), 2)
    >>> i.tolist(), v.tolist()
    ([[1, 3]], [[-3.0, 2.0]])
    """
    order = np.argsort(-np.abs(coeffs), axis=1, kind="stable")[:, :terms]
    idx = np.sort(order, axis=1)
    return idx.astype(np.int32), np.take_along_axis(coeffs, idx, axis=1).astype(np.float32)


def frame_rays(frames: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(B, C, s2, 3): F_b d for frames (B, 3, 3) and local directions d (C, s2, 3), each component a sum of three
    products in written order (not einsum's: the same bits on any CPU).

    >>> frame_rays(np.eye(3)[None], np.array([[[0.0, 0.0, 1.0]]])).tolist()
    [[[[0.0, 0.0, 1.0]]]]
    """
    return np.stack(
        [
            (frames[:, None, None, i, 0] * d[None, ..., 0] + frames[:, None, None, i, 1] * d[None, ..., 1])
            + frames[:, None, None, i, 2] * d[None, ..., 2]
            for i in range(3)
        ],
        axis=-1,
    )


def _trace_shell_block(scene, pts, frames, rays_local, cand, sub2):
    """Blocked-fraction cubes (B, 6 N^2) float64 at points ``pts`` (B, 3) with frames (B, 3, 3): only the
    candidate texels ``cand`` (those whose rays can reach the bounding sphere) are traced."""
    world = frame_rays(frames, rays_local[cand])
    origins = np.broadcast_to(pts[:, None, None, :], world.shape)
    hit = scene.occluded(origins.reshape(-1, 3), world.reshape(-1, 3)).reshape(world.shape[:3])
    out = np.zeros((len(pts), rays_local.shape[0]))
    out[:, cand] = hit.sum(axis=2) / sub2
    return out


def bake_wavelet_field(positions, faces, options: WaveletFieldOptions, threads: int | None = None):
    """The wavelet occlusion field of the triangle mesh (positions (V, 3), faces (F, 3)) in its own frame.

    Cost: at most S T P 6 N^2 sub^2 rays, fewer outside the bounding sphere (the cone): the default 12 x 13 x 24
    samples at N 16, sub 2 cast 7.1M rays (any mesh).  ``threads`` changes no bit.  ValueError for an empty mesh.

    Example: a sphere seen from 2 radii away blocks a cap of half-angle 30 degrees, solid angle
    2 pi (1 - cos 30); the texel fractions times the texel solid angles sum to it.

    >>> import trimesh
    >>> from prtkit.wavelet import texel_solid_angles, wavelet_to_cube
    >>> ball = trimesh.creation.icosphere(3, radius=0.5)
    >>> opt = WaveletFieldOptions(16, 1536, shells=2, inner=1.0, outer=2.0, n_theta=3, n_phi=4)
    >>> f = bake_wavelet_field(ball.vertices, ball.faces, opt)
    >>> cube = wavelet_to_cube(f.dense()[1, 1, 0], 16)
    >>> omega = float((cube * texel_solid_angles(16)).sum())
    >>> bool(abs(omega / (2 * np.pi * (1 - np.cos(np.pi / 6))) - 1) < 0.03)
    True
    """
    opt = options.check()
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0 or tri.ndim != 2 or tri.shape[1] != 3 or len(tri) == 0:
        raise ValueError(f"positions, faces: expected (V, 3) and (F, 3) with V, F > 0, got {pos.shape}, {tri.shape}")
    center, bound = bounding_sphere(pos)
    bound = max(bound, 1e-12)
    radii = shell_radii(bound, opt)  # type: ignore[arg-type]  # the same inner/outer/shells fields
    n, sub = opt.cube_size, opt.sub
    pts = sample_points(center, radii, opt.n_theta, opt.n_phi)  # (S, T, P, 3)
    frames = np.broadcast_to(sample_frames(opt.n_theta, opt.n_phi), (opt.shells, opt.n_theta, opt.n_phi, 3, 3))
    rays_local = texel_rays(n, sub)
    scene = RayScene(pos, tri)
    cone_bound = bound * (1.0 + BOUND_MARGIN)
    blocks = []
    for s in range(opt.shells):
        if radii[s] <= cone_bound:
            cand = np.arange(6 * n * n)
        else:  # texels with a ray in the cone about local -Y that holds the bounding sphere (others miss)
            cos_a = np.sqrt(max(0.0, 1.0 - (cone_bound / radii[s]) ** 2))
            cand = np.flatnonzero((-rays_local[..., 1] >= cos_a).any(axis=1))
        flat_pts = pts[s].reshape(-1, 3)
        flat_frames = frames[s].reshape(-1, 3, 3)
        per = max(1, WAVELET_FIELD_BLOCK_RAYS // max(1, len(cand) * sub * sub))
        for lo in range(0, len(flat_pts), per):
            hi = min(lo + per, len(flat_pts))
            blocks.append((flat_pts[lo:hi], flat_frames[lo:hi], cand))

    def run(p, f, cand) -> tuple[np.ndarray, np.ndarray]:
        cube = _trace_shell_block(scene, p, f, rays_local, cand, float(sub * sub))
        haar = wavelet.cube_to_wavelet(cube.reshape(-1, 6, n, n))
        return top_terms(haar, opt.terms)

    parts = list(map_window(run, blocks, threads or default_threads()))
    shape = (opt.shells, opt.n_theta, opt.n_phi, opt.terms)
    idx = np.concatenate([p[0] for p in parts]).reshape(shape)
    val = np.concatenate([p[1] for p in parts]).reshape(shape)
    return WaveletOcclusionField(center, float(bound), radii, idx, val, n)


__all__ = [
    "WAVELET_FIELD_BLOCK_RAYS",
    "WaveletFieldOptions",
    "WaveletOcclusionField",
    "bake_wavelet_field",
    "direction_frames",
    "frame_rays",
    "sample_frames",
    "texel_rays",
    "top_terms",
]
