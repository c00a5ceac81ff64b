"""Source radiance fields in Haar wavelets on the cube (Zhou, Hu, Lin, Guo & Shum 2005, sections 3.2 and 5).

The all-frequency twin of :mod:`prtkit.transfer.source_field`, sampled as the wavelet occlusion fields are
(:mod:`prtkit.transfer.wavelet_field`: the same shells and direction grid, each sample's cube of ``cube_size``
N texels per face taken in the sample's frame F(u), sub x sub rays per texel).  Per sample point p and
linear RGB channel c, texel q holds the *mean radiance* arriving from the source over the texel,

    S_qc(p) = (1 / sub^2) sum_j  Le_c(first hit of the ray p + t F(u) d_qj)

where a ray whose first hit on the object is the front of an emissive triangle (or either side of a
double-sided one) carries that triangle's emitted radiance (glTF ``emissiveFactor`` times
``KHR_materials_emissive_strength``), and a ray that hits any other part (a lampshade, the back of a
one-sided panel) or misses carries 0.  Each channel's cube is Haar-transformed and its ``terms`` largest
coefficients are kept, so a channel is a :class:`~prtkit.transfer.wavelet_field.WaveletOcclusionField` of
radiance: the look-up and rotation of an occlusion field are linear in its values and serve it as it is
(:mod:`prtkit.relight.wavelet_source_field`).  A receiver then takes B = sum_q S_q V_q T_q over the texels,
S looked up and resampled into its frame, V the other blockers' visibility (Zhou et al. section 4).

Bit-identical bakes: fixed directions (no seed), Embree answers each ray alone, the rays of a texel are
counted per distinct emitted radiance (exact integers), and the groups are weighted and added in one fixed
order, elementwise; the top-K selection is a stable sort.  The field depends on the mesh, the emission and
the options alone, not on ``threads``.

Example
-------
A ball of radiance (2, 1, 0.5) seen from 2 radii away fills a cap of half-angle 30 degrees: the texel means
times the texel solid angles sum to Le times the cap's solid angle.

>>> import numpy as np, trimesh
>>> from prtkit.transfer.wavelet_field import WaveletFieldOptions
>>> from prtkit.wavelet import texel_solid_angles, wavelet_to_cube
>>> ball = trimesh.creation.icosphere(3, radius=0.5)
>>> opt = WaveletFieldOptions(16, 1536, shells=2, inner=1.0, outer=2.0, n_theta=3, n_phi=4)
>>> f = bake_wavelet_source_field(ball.vertices, ball.faces, np.tile([2.0, 1.0, 0.5], (len(ball.faces), 1)), opt)
>>> e = [float((wavelet_to_cube(c.dense()[1, 1, 0], 16) * texel_solid_angles(16)).sum()) for c in f.channels]
>>> cap = 2 * np.pi * (1 - np.cos(np.pi / 6))
>>> bool(np.allclose(np.array(e) / cap, [2.0, 1.0, 0.5], rtol=0.03)), len(f.channels), f.size
(True, 3, 16)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import wavelet
from ..errors import ParameterError
from ..geometry.raycast import RayScene, default_threads
from .shadow_field import BOUND_MARGIN, bounding_sphere, sample_points, shell_radii
from .source_field import (
    MAX_EMISSION_GROUPS,
    check_emission,
    corner_radiance,
    emission_groups,
    emitting_group,
    hit_barycentrics,
)
from .tracing import map_window
from .wavelet_field import (
    WAVELET_FIELD_BLOCK_RAYS,
    WaveletFieldOptions,
    WaveletOcclusionField,
    frame_rays,
    sample_frames,
    texel_rays,
    top_terms,
)


@dataclass
class WaveletSourceField:
    """A light source's wavelet radiance field in its own frame (module docstring).

    channels : three :class:`~prtkit.transfer.wavelet_field.WaveletOcclusionField` s of one grid (linear R, G, B),
    each holding the kept Haar coefficients of the mean-radiance cubes (units of the emission).

    >>> c = WaveletOcclusionField(np.zeros(3), 1.0, np.ones(2), np.zeros((2, 3, 4, 5), np.int32),
    ...     np.zeros((2, 3, 4, 5), np.float32), 4)
    >>> f = WaveletSourceField([c, c, c])
    >>> f.size, f.terms, f.nbytes
    (4, 5, 2880)
    """

    channels: list[WaveletOcclusionField]

    @property
    def size(self) -> int:
        """N, the cube's texels per face side."""
        return int(self.channels[0].size)

    @property
    def terms(self) -> int:
        """K, the coefficients kept per sample point and channel."""
        return self.channels[0].terms

    @property
    def nbytes(self) -> int:
        """Bytes of the stored field (indices and values of the three channels)."""
        return int(sum(c.nbytes for c in self.channels))


def _trace_block(scene: RayScene, pts, frames, rays_local, cand, groups, sub2: int, corners=None) -> np.ndarray:
    """Mean-radiance cubes (B, 6 N^2, 3) float64 at ``pts`` (B, 3) with frames (B, 3, 3): only the candidate
    texels ``cand`` (those whose rays can reach the bounding sphere) are traced."""
    rad, face_group, two_sided = groups
    world = frame_rays(frames, rays_local[cand])
    flat = world.reshape(-1, 3)
    origins = np.ascontiguousarray(np.broadcast_to(pts[:, None, None, :], world.shape).reshape(-1, 3))
    prim, g = emitting_group(scene, origins, flat, face_group, two_sided)
    lit = g >= 0
    b_count, c_count = len(pts), len(cand)
    n_groups = len(rad)
    texel = np.repeat(np.arange(b_count * c_count, dtype=np.int64), sub2)  # (point, candidate texel) of each ray
    out = np.zeros((b_count, rays_local.shape[0], 3))
    if corners is not None:  # per-corner emission (a texture): each ray its hit point's radiance, in the rays' order
        emission, tri = corners
        at = np.flatnonzero(lit)
        u, v = hit_barycentrics(origins[at], flat[at], tri[prim[at]])
        radiance = corner_radiance(emission, prim[at], u, v)
        sums = np.stack([np.bincount(texel[at], radiance[:, c], b_count * c_count) for c in range(3)], axis=-1)
        out[:, cand] = sums.reshape(b_count, c_count, 3) / sub2
        return out
    counts = np.bincount(texel[lit] * n_groups + g[lit], minlength=b_count * c_count * n_groups)  # exact integers
    counts = counts.reshape(b_count, c_count, n_groups).astype(np.float64)
    acc = np.zeros((b_count, c_count, 3))
    for j in range(n_groups):  # one fixed order, elementwise
        acc += counts[:, :, j, None] * rad[j][None, None, :]
    out[:, cand] = acc / sub2
    return out


def bake_wavelet_source_field(
    positions, faces, emission, options: WaveletFieldOptions, double_sided=None, threads: int | None = None
) -> WaveletSourceField:
    """The wavelet radiance field of the triangle mesh (positions (V, 3), faces (F, 3)) in its own frame.

    emission : (F, 3) linear RGB radiance each face emits from its front (counter-clockwise) side, >= 0, at most
    :data:`~prtkit.transfer.source_field.MAX_EMISSION_GROUPS` distinct non-zero rows; 0 for the parts that only
    block (a shade); or (F, 3, 3) per corner (an ``emissiveTexture`` at the vertices), linear across each face:
    each ray then carries its hit point's radiance, summed per texel in the rays' fixed order.  double_sided :
    (F,) bool, faces that emit from both sides.  options : the wavelet occlusion fields' sampling
    (:class:`~prtkit.transfer.wavelet_field.WaveletFieldOptions`).  ``threads`` changes no bit.
    ParameterError naming ``emission`` / ``double_sided`` for bad values; ValueError for an empty mesh.

    A one-sided panel facing down lights the points below it and none above:

    >>> quad = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    >>> opt = WaveletFieldOptions(4, 96, shells=2, inner=1.0, outer=2.0, n_theta=3, n_phi=4)
    >>> f = bake_wavelet_source_field(quad, [[0, 1, 2], [0, 2, 3]], np.ones((2, 3)), opt)
    >>> above, below = f.channels[0].dense()[1, 0, 0], f.channels[0].dense()[1, -1, 0]  # shell 1, +Y and -Y
    >>> float(np.abs(above).max()), bool(np.abs(below).max() > 0)
    (0.0, True)
    """
    opt = options.check()
    pos = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(faces, dtype=np.int64)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) == 0 or tri.ndim != 2 or tri.shape[1] != 3 or len(tri) == 0:
        raise ValueError(f"positions, faces: expected (V, 3) and (F, 3) with V, F > 0, got {pos.shape}, {tri.shape}")
    e, two = check_emission(emission, len(tri), double_sided, corners=True)
    per_corner = e.ndim == 3
    rad, face_group = emission_groups(e.max(axis=1) if per_corner else e)  # per corner: which faces are lit
    if len(rad) > MAX_EMISSION_GROUPS and not per_corner:
        raise ParameterError("emission", f"{len(rad)} distinct radiances, at most {MAX_EMISSION_GROUPS}")
    center, bound = bounding_sphere(pos)
    bound = max(bound, 1e-12)
    radii = shell_radii(bound, opt)  # type: ignore[arg-type]  # the same inner/outer/shells fields
    n, sub = opt.cube_size, opt.sub
    pts = sample_points(center, radii, opt.n_theta, opt.n_phi)
    frames = np.broadcast_to(sample_frames(opt.n_theta, opt.n_phi), (opt.shells, opt.n_theta, opt.n_phi, 3, 3))
    rays_local = texel_rays(n, sub)
    scene = RayScene(pos, tri)
    _ = scene.face_normal  # computed once here, not by the first blocks at the same time
    cone_bound = bound * (1.0 + BOUND_MARGIN)
    # A block holds its rays and its (point, texel, group) counts: bound both.
    per_texel = max(sub * sub, 1 if per_corner else len(rad))
    corners = (e, pos[tri]) if per_corner else None
    blocks = []
    for s in range(opt.shells):
        if radii[s] <= cone_bound:
            cand = np.arange(6 * n * n)
        else:  # texels with a ray in the cone about local -Y that holds the bounding sphere (others see nothing)
            cos_a = np.sqrt(max(0.0, 1.0 - (cone_bound / radii[s]) ** 2))
            cand = np.flatnonzero((-rays_local[..., 1] >= cos_a).any(axis=1))
        flat_pts, flat_frames = pts[s].reshape(-1, 3), frames[s].reshape(-1, 3, 3)
        per = max(1, WAVELET_FIELD_BLOCK_RAYS // max(1, len(cand) * per_texel))
        for lo in range(0, len(flat_pts), per):
            hi = min(lo + per, len(flat_pts))
            blocks.append((flat_pts[lo:hi], flat_frames[lo:hi], cand))

    def run(p, f, cand) -> list[tuple[np.ndarray, np.ndarray]]:
        cube = _trace_block(scene, p, f, rays_local, cand, (rad, face_group, two), sub * sub, corners)
        return [top_terms(wavelet.cube_to_wavelet(cube[..., c].reshape(-1, 6, n, n)), opt.terms) for c in range(3)]

    parts = list(map_window(run, blocks, threads or default_threads()))
    shape = (opt.shells, opt.n_theta, opt.n_phi, opt.terms)
    channels = []
    for c in range(3):
        idx = np.concatenate([p[c][0] for p in parts]).reshape(shape)
        val = np.concatenate([p[c][1] for p in parts]).reshape(shape)
        channels.append(WaveletOcclusionField(center, float(bound), radii, idx, val, n))
    return WaveletSourceField(channels)


__all__ = ["WaveletSourceField", "bake_wavelet_source_field"]
