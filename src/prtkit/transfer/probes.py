"""Volume PRT probes: the incident-radiance transfer at points in free space (D3DX9's ComputeVolumeSamples).

A probe at p stores the matrix M (n^2 x n^2, n the SH order) that takes the distant light's SH
coefficients L to the SH coefficients of the radiance arriving at p:

    L_in(p)_i = sum_j M_ij L_j,    shadowed:  M_ij = integral V(p, w) y_i(w) y_j(w) dw

(V = 1 where the ray from p toward w escapes the scene).  In an open sky M is the identity.
Interreflected, M also gathers the light the surfaces a ray hits send back toward p
(:mod:`.probes_bounce`).

Quadrature: every probe traces the same R directions of :func:`sphere_pattern`, a product rule of
Gauss-Legendre rings in cos(theta) about +Y, each with at least 2n - 1 equally spaced azimuths (a
seeded random turn per ring against banding): exact for every product y_i y_j of order n, so an
unoccluded probe gets M = I up to float rounding.  The pattern is shared, so a block of probes' M is one
product of the visibility (P, R) with the pair basis (R, n^2 (n^2 + 1) / 2), summed exactly
(:func:`.exact_sums.ray_sums`): a probe's bytes do not depend on the block it was traced in, the number of
threads or the BLAS library.

Inside geometry: a probe whose rays hit back faces more than :data:`INSIDE_FRACTION` of the time sits
inside a solid.  It is moved through the closest back face it sees (by that hit's distance plus a small
push, as DDGI's probe relocation), traced again (up to :data:`RELOCATE_STEPS` times), and kept where it
is no longer inside, unless that is farther than ``max_shift`` from where it was asked for; else it is
flagged invalid (its weight in interpolation is 0).  Both positions are returned.

Leaks: per probe the distances to the nearest hit, as their mean and mean square over the rays near
each texel of a small octahedral map (DDGI, Majercik et al. 2019), in fixed-point integers (exact sums),
and their mean over all rays; interpolation's Chebyshev test reads them (:mod:`prtkit.kinds.probes`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from .. import sh
from ..errors import ParameterError
from ..geometry.raycast import default_threads, point_hits
from ..limits import check_limit
from ..progress import progress
from .exact_sums import exact_terms, ray_sums
from .options import ORDER, Range
from .probes_bounce import BounceGather, SurfaceLight
from .tracing import BLOCK_RAYS, run_blocks, vertex_blocks

#: What a probe bake holds: visibility ("shadowed"), or also the light the surfaces send ("interreflected").
PROBE_MODES = ("shadowed", "interreflected")
#: Rays per probe (default, bounds).
PROBE_RAYS = Range("rays", default=1024, lo=1, hi=1 << 20)
#: Octahedral depth map size per side (default, bounds).
DEPTH_SIZE = Range("depth_size", default=8, lo=1, hi=32)
#: A probe is inside geometry when more than this fraction of its rays hit back faces (Unity's default
#: "validity" threshold for adaptive probe volumes).
INSIDE_FRACTION = 0.25
#: Re-traces of a probe being moved out of geometry before it is flagged invalid.
RELOCATE_STEPS = 3
#: Fixed-point levels of a hit distance, of ``far``: sums of integers below 2**53 are exact in any order.
DEPTH_LEVELS = 65535


def min_rays(order: int) -> int:
    """The fewest rays :func:`sphere_pattern` takes for ``order``: ``order`` rings of 2 order - 1 azimuths.

    >>> min_rays(3)  # 3 rings of 5 azimuths
    15
    """
    return order * (2 * order - 1)


def _gauss_legendre(k: int) -> tuple[list[float], list[float]]:
    """Nodes and weights of k-point Gauss-Legendre on [-1, 1], by Newton's method in Python floats (no LAPACK,
    whose eigenvalues differ in their last bits between libraries): the same bits on every machine."""
    xs, ws = [], []
    for i in range(k):
        x = math.cos(math.pi * (i + 0.75) / (k + 0.5))
        dp = 1.0
        for step in range(200):
            p0, p1 = 1.0, x
            for j in range(2, k + 1):
                p0, p1 = p1, ((2 * j - 1) * x * p1 - (j - 1) * p0) / j
            dp = k * (x * p1 - p0) / (x * x - 1.0) if k > 1 else 1.0
            dx = (p1 if k > 1 else x) / dp
            x -= dx
            if abs(dx) < 1e-15 and step > 2:
                break
        xs.append(x)
        ws.append(2.0 / ((1.0 - x * x) * dp * dp))
    return xs, ws


def sphere_pattern(rays: int, order: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``rays`` unit directions (R, 3) over the whole sphere and their weights (R,) in steradians (sum 4 pi).

    Gauss-Legendre rings in cos(theta) (theta from +Y), k of them (k = sqrt(pi R / 4) for about equal areas,
    at least ``order``), each with at least 2 order - 1 equally spaced azimuths (more where the ring is longer,
    in proportion to sin(theta)), turned by a seeded random phase per ring.  Exact for any product of two SH
    of ``order``; ParameterError ``rays`` below :func:`min_rays`.

    >>> dirs, w = sphere_pattern(64, 3)
    >>> bool(np.allclose(np.linalg.norm(dirs, axis=1), 1)), round(float(w.sum() / np.pi), 9)
    (True, 4.0)
    """
    n = ORDER.check(order)
    need = min_rays(n)
    if isinstance(rays, bool) or not isinstance(rays, (int, np.integer)) or not need <= rays <= PROBE_RAYS.hi:
        raise ParameterError("rays", f"must be {need}..{PROBE_RAYS.hi} for order {n} (order rings of 2 order - 1)")
    r, m0 = int(rays), 2 * n - 1
    k = min(max(n, round(math.sqrt(math.pi * r / 4))), r // m0)
    x, w = _gauss_legendre(k)
    s = [math.sqrt(max(0.0, 1.0 - t * t)) for t in x]
    extra, total = r - k * m0, sum(s)
    share = [extra * si / total for si in s]
    counts = [m0 + int(math.floor(q)) for q in share]
    order_frac = sorted(range(k), key=lambda i: (-(share[i] - math.floor(share[i])), i))
    for i in order_frac[: r - sum(counts)]:
        counts[i] += 1
    shift = np.random.default_rng([int(seed), 0x5052_5450]).random(k)
    dirs, weights = [], []
    for i in range(k):
        c = counts[i]
        for j in range(c):
            phi = 2.0 * math.pi * (j + float(shift[i])) / c
            dirs.append((s[i] * math.sin(phi), x[i], s[i] * math.cos(phi)))
            weights.append(w[i] * 2.0 * math.pi / c)
    d = np.array(dirs, dtype=np.float64)
    return d / np.sqrt((d * d).sum(1, keepdims=True)), np.array(weights)


def oct_encode(dirs: np.ndarray) -> np.ndarray:
    """Octahedral coordinates (N, 2) in [-1, 1] of unit directions (N, 3) about +Y (u from x, v from z).

    >>> oct_encode(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])).tolist()  # +Y at the centre, +X on the right
    [[0.0, 0.0], [1.0, 0.0]]
    """
    d = np.asarray(dirs, dtype=np.float64)
    a = (np.abs(d[:, 0]) + np.abs(d[:, 1])) + np.abs(d[:, 2])
    u, v = d[:, 0] / a, d[:, 2] / a
    low = d[:, 1] < 0
    uu = np.where(low, (1.0 - np.abs(v)) * np.where(u >= 0, 1.0, -1.0), u)
    vv = np.where(low, (1.0 - np.abs(u)) * np.where(v >= 0, 1.0, -1.0), v)
    return np.stack([uu, vv], axis=1)


def oct_texel(dirs: np.ndarray, size: int) -> np.ndarray:
    """The octahedral texel (N,) int64, row-major ``v * size + u``, of unit directions (N, 3).

    >>> oct_texel(np.array([[0.0, 1.0, 0.0]]), 4).tolist()  # the centre (0, 0) lies in texel (2, 2)
    [10]
    """
    uv = np.clip(((oct_encode(dirs) + 1.0) * 0.5 * size).astype(np.int64), 0, size - 1)
    return uv[:, 1] * size + uv[:, 0]


def oct_decode(uv: np.ndarray) -> np.ndarray:
    """Unit directions (N, 3) of octahedral coordinates (N, 2) (the inverse of :func:`oct_encode`).

    >>> d = np.array([[0.6, 0.0, 0.8], [0.0, -1.0, 0.0], [0.48, 0.6, -0.64]])
    >>> bool(np.allclose(oct_decode(oct_encode(d)), d))
    True
    """
    u, v = uv[:, 0], uv[:, 1]
    y = 1.0 - np.abs(u) - np.abs(v)
    low = y < 0
    x = np.where(low, (1.0 - np.abs(v)) * np.where(u >= 0, 1.0, -1.0), u)
    z = np.where(low, (1.0 - np.abs(u)) * np.where(v >= 0, 1.0, -1.0), v)
    d = np.stack([x, y, z], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def depth_footprint(dirs: np.ndarray, size: int) -> np.ndarray:
    """(R, size**2) 0/1 float64: the rays each depth texel averages: its own rays and those within one texel
    width (sqrt(4 pi) / size radians) of its centre, and at least the ray nearest its centre.

    >>> dirs, _ = sphere_pattern(64, 2)
    >>> fp = depth_footprint(dirs, 4)
    >>> fp.shape, bool((fp.sum(0) >= 1).all())  # every texel averages a ray at least
    ((64, 16), True)
    """
    t = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    uu, vv = np.meshgrid(t, t, indexing="xy")
    centres = oct_decode(np.stack([uu.ravel(), vv.ravel()], axis=1))
    d = np.asarray(dirs, dtype=np.float64)
    dots = np.zeros((len(d), len(centres)))
    for a in range(3):  # written out: the same bits whatever BLAS
        dots += d[:, a : a + 1] * centres[None, :, a]
    near = dots >= math.cos(min(math.pi, math.sqrt(4 * math.pi) / size))
    near[np.arange(len(d)), oct_texel(d, size)] = True
    near[np.argmax(dots, axis=0), np.arange(len(centres))] = True
    return near.astype(np.float64)


@dataclass
class ProbeTransfer:
    """The probes' transfer and what interpolation needs (shapes for P probes, order n, depth map S x S).

    transfer (P, n^2, n^2) float32: M per probe (light SH to incident SH); positions (P, 3): where each was
    baked (moved out of geometry when it had to be); requested (P, 3): where it was asked for; valid (P,)
    bool; moved (P,) bool; back_fraction (P,) float32: its rays' share of back-face hits where it was baked;
    mean_distance (P,) float32: mean distance to the nearest hit (misses count ``far``); depth
    (P, S*S, 2) float32: per octahedral texel the mean and mean square of those distances; far: the
    distance a miss counts as.
    """

    transfer: np.ndarray
    positions: np.ndarray
    requested: np.ndarray
    valid: np.ndarray
    moved: np.ndarray
    back_fraction: np.ndarray
    mean_distance: np.ndarray
    depth: np.ndarray
    far: float
    order: int
    rays: int
    mode: str = "shadowed"
    stats: dict = field(default_factory=dict, repr=False, compare=False)


class _ProbeTracer:
    """Traces the shared pattern from probe points; gives M, back-face counts and the depth sums per probe."""

    def __init__(self, scene, dirs, weights, order, far, size, max_distance, surface=None):
        self.scene = scene
        self.dirs = dirs.astype(np.float32)
        self.R = len(dirs)
        y = sh.eval_basis(dirs, order)
        self.iu = np.triu_indices(order * order)
        self.pairs = exact_terms(weights[:, None] * y[:, self.iu[0]] * y[:, self.iu[1]], self.R)  # ray_sums' grid, once
        self.bounce = None if surface is None else BounceGather(surface, weights[:, None] * y)
        self.footprint = depth_footprint(dirs, size)
        self.counts = self.footprint.sum(0)
        self.far = float(far)
        self.tfar = np.float32(np.inf if max_distance is None else max_distance)
        self.n2 = order * order

    def trace(self, points: np.ndarray) -> dict:
        p = len(points)
        prim, u, v, t, back = point_hits(self.scene, points, self.dirs, self.tfar)
        hit = prim >= 0
        dist = np.where(hit, np.minimum(t.astype(np.float64), self.far), self.far).reshape(p, self.R)
        q = np.rint(dist * (DEPTH_LEVELS / self.far))  # integers: every sum below is exact
        flat = ray_sums(~hit.reshape(p, self.R), self.pairs, on_grid=True)
        m = np.zeros((p, self.n2, self.n2))
        m[:, self.iu[0], self.iu[1]] = flat
        m[:, self.iu[1], self.iu[0]] = flat
        if self.bounce is not None:  # the surfaces' light: front hits carry it, back hits only occlude
            m += self.bounce.gather(p, hit & ~back, prim, u, v)
        back_rays = back.reshape(p, self.R)
        nearest = np.where(back_rays, dist, np.inf)
        first = np.argmin(nearest, axis=1)  # the first closest back hit: ties go to the lower ray
        return {
            "transfer": m.astype(np.float32),
            "back": back_rays.sum(1).astype(np.float64),
            "sum": q.sum(1),
            "depth_sum": q @ self.footprint,
            "depth_sum2": (q * q) @ self.footprint,
            "step_dir": self.dirs[first].astype(np.float64),
            "step_t": nearest[np.arange(p), first],
        }


#: The per-probe results of a trace besides ``transfer`` (float64; rows of :meth:`ProbeJob.trace`).
TRACE_KEYS = ("back", "sum", "depth_sum", "depth_sum2", "step_dir", "step_t")


class ProbeJob:
    """A probe bake cut into blocks of probes: :meth:`trace` of a block (any order, any worker) gives the
    same rows as in one call; :meth:`finish` moves the probes inside geometry and assembles the result.
    The arguments are :func:`probe_transfer`'s."""

    def __init__(self, scene, points, order=ORDER.default, rays=PROBE_RAYS.default, seed=0, mode="shadowed", *,
                 far=None, max_shift=None, push=None, depth_size=DEPTH_SIZE.default, max_distance=None,
                 surface=None, threads=None, block_rays=BLOCK_RAYS, quiet=True):  # fmt: skip
        if mode not in PROBE_MODES:
            raise ParameterError("mode", f"probes bake {', '.join(PROBE_MODES)} only, got {mode!r}")
        if (mode == "interreflected") != (surface is not None):
            raise ParameterError("mode", "interreflected probes need the surfaces' light (surface=), shadowed none")
        self.order, self.mode = ORDER.check(order), mode
        size = DEPTH_SIZE.check(depth_size)
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise ParameterError("points", f"expected finite probe points (P, 3) with P >= 1, got shape {pts.shape}")
        check_limit("mesh_elements", len(pts), f"{len(pts)} probes")
        dirs, weights = sphere_pattern(rays, self.order, seed)
        if far is None:
            v = np.vstack([np.asarray(scene.positions, np.float64).reshape(-1, 3), pts])
            far = max(float(np.linalg.norm(v.max(0) - v.min(0))), 1e-6)  # the scene and the probes' box
        if not (far > 0 and math.isfinite(far)):
            raise ParameterError("far", f"must be a finite distance > 0, got {far!r}")
        self.points, self.far = pts, float(far)
        self.push = 1e-3 * self.far if push is None else float(push)
        self.shift_cap = math.inf if max_shift is None else float(max_shift)
        self.threads, self.block_rays, self.quiet = threads or default_threads(), block_rays, quiet
        self.tracer = _ProbeTracer(scene, dirs, weights, self.order, self.far, size, max_distance, surface)
        self.rays = len(dirs)

    def blocks(self) -> list[tuple[int, int]]:
        """The blocks (lo, hi) of probes, about ``block_rays`` rays each."""
        return vertex_blocks(len(self.points), self.rays, self.block_rays)

    def trace(self, lo: int, hi: int) -> dict:
        """Trace probes lo..hi where they were asked for: ``transfer`` (n, n^2, n^2) float32 and :data:`TRACE_KEYS`."""
        return self.tracer.trace(self.points[lo:hi])

    def trace_all(self) -> dict:
        """:meth:`trace` of every probe, blocks on ``threads`` threads."""
        return _trace_all(self.tracer, self.points, self.threads, self.block_rays, self.quiet, "probe rays")

    def finish(self, res: dict) -> ProbeTransfer:
        """Move the probes that :meth:`trace` found inside geometry, trace them again; the result."""
        pts, r, tracer = self.points, self.rays, self.tracer
        res = {k: np.array(v) for k, v in res.items()}
        with threadpool_limits(1, user_api="blas"):
            inside = res["back"] > INSIDE_FRACTION * r
            positions, moved = pts.copy(), np.zeros(len(pts), bool)
            todo = np.flatnonzero(inside)
            cur = pts[todo].copy()
            step_dir, step_t = res["step_dir"][todo], res["step_t"][todo]
            for _ in range(RELOCATE_STEPS):
                if not len(todo):
                    break
                cur = cur + step_dir * (step_t + self.push)[:, None]
                near = np.sqrt(((cur - pts[todo]) ** 2).sum(1)) <= self.shift_cap
                todo, cur, step_dir, step_t = todo[near], cur[near], step_dir[near], step_t[near]
                if not len(todo):
                    break
                again = _trace_all(tracer, cur, self.threads, self.block_rays, True, "moved probes")
                out = again["back"] <= INSIDE_FRACTION * r
                for key in ("transfer", "back", "sum", "depth_sum", "depth_sum2"):
                    res[key][todo[out]] = again[key][out]
                positions[todo[out]], moved[todo[out]], inside[todo[out]] = cur[out], True, False
                keep = ~out
                todo, cur = todo[keep], cur[keep]
                step_dir, step_t = again["step_dir"][keep], again["step_t"][keep]
        scale = self.far / DEPTH_LEVELS
        mean = res["depth_sum"] / tracer.counts
        mean2 = res["depth_sum2"] / tracer.counts
        depth = np.stack([mean * scale, mean2 * (scale * scale)], axis=2).astype(np.float32)
        stats = {"probes": len(pts), "rays_per_probe": r, "moved": int(moved.sum()), "invalid": int(inside.sum())}
        return ProbeTransfer(
            transfer=res["transfer"].astype(np.float32),
            positions=positions,
            requested=pts,
            valid=~inside,
            moved=moved,
            back_fraction=(res["back"] / r).astype(np.float32),
            mean_distance=(res["sum"] / r * scale).astype(np.float32),
            depth=depth,
            far=self.far,
            order=self.order,
            rays=r,
            mode=self.mode,
            stats=stats,
        )


def _trace_all(tracer, points, threads, block_rays, quiet, what):
    blocks = vertex_blocks(len(points), tracer.R, block_rays)
    with progress(len(points) * tracer.R, what, unit="ray", quiet=quiet) as bar, threadpool_limits(1, user_api="blas"):
        parts = run_blocks(lambda lo, hi: tracer.trace(points[lo:hi]), blocks, threads, bar, tracer.R)
    return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}


def probe_transfer(
    scene,
    points,
    order: int = ORDER.default,
    rays: int = PROBE_RAYS.default,
    seed: int = 0,
    mode: str = "shadowed",
    *,
    far: float | None = None,
    max_shift: float | None = None,
    push: float | None = None,
    depth_size: int = DEPTH_SIZE.default,
    max_distance: float | None = None,
    surface: SurfaceLight | None = None,
    threads: int | None = None,
    block_rays: int = BLOCK_RAYS,
    quiet: bool = True,
) -> ProbeTransfer:
    """The incident-radiance transfer of probes at ``points`` (P, 3) in ``scene`` (a ray scene of
    :func:`prtkit.geometry.warp_raycast.make_ray_scene`: ``intersect`` and ``face_normal``).

    mode "interreflected" adds the light of the scene's surfaces, ``surface`` (the scene's vertices'
    transfer and triangles, :func:`prtkit.transfer.probes_bounce.surface_light`).
    far : the distance a miss counts as in the depth maps (default: the scene's bounding-box diagonal).
    max_shift : how far a probe may be moved out of geometry (default: unlimited); push : how far past
    the back face it is moved (default 1e-3 of ``far``).  max_distance : ignore occluders farther away.
    ``block_rays`` and ``threads`` change the speed only, never a byte of the result.

    A probe far from the only triangle sees the light unchanged: M is the identity (the pattern integrates exactly):

    >>> from prtkit.geometry.raycast import RayScene
    >>> scene = RayScene(np.array([[9.0, 0, 0], [9, 0.01, 0], [9, 0, 0.01]]), np.array([[0, 1, 2]]))
    >>> pt = probe_transfer(scene, [[0.0, 0.0, 0.0]], order=2, rays=64, seed=1)
    >>> pt.transfer.shape, bool(np.allclose(pt.transfer[0], np.eye(4), atol=1e-5)), pt.valid.tolist()
    ((1, 4, 4), True, [True])
    """
    job = ProbeJob(scene, points, order, rays, seed, mode, far=far, max_shift=max_shift, push=push,
                   depth_size=depth_size, max_distance=max_distance, surface=surface, threads=threads,
                   block_rays=block_rays, quiet=quiet)  # fmt: skip
    return job.finish(job.trace_all())


def grid_counts(bounds, spacing: float) -> tuple[int, int, int]:
    """Probes per axis for cells of about ``spacing`` over ``bounds`` (lo (3,), hi (3,)): ceil(extent / spacing),
    at least 1.

    >>> grid_counts(([0.0, 0.0, 0.0], [2.0, 1.0, 0.1]), 0.5)
    (4, 2, 1)
    """
    lo, hi = (np.asarray(b, np.float64) for b in bounds)
    if not (spacing > 0 and math.isfinite(spacing)):
        raise ParameterError("spacing", f"must be a finite distance > 0, got {spacing!r}")
    return tuple(max(1, math.ceil(float(e) / spacing - 1e-9)) for e in hi - lo)  # type: ignore[return-value]


def probe_grid(bounds, counts) -> np.ndarray:
    """The probe points (NX*NY*NZ, 3) of a grid: probe (i, j, k) at the centre of cell (i, j, k) of ``bounds``
    (lo, hi) cut into ``counts`` = (NX, NY, NZ) cells, at row (i * NY + j) * NZ + k.

    >>> probe_grid(([0.0, 0.0, 0.0], [2.0, 1.0, 1.0]), (2, 1, 1)).tolist()
    [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]
    """
    lo, hi = (np.asarray(b, np.float64) for b in bounds)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
        raise ParameterError("bounds", "expected finite xmin,ymin,zmin,xmax,ymax,zmax")
    if np.any(hi < lo):
        raise ParameterError("bounds", "each max must be >= its min")
    c = [int(x) for x in counts]
    if len(c) != 3 or min(c) < 1:
        raise ParameterError("probes", f"expected three counts >= 1, got {counts!r}")
    check_limit("mesh_elements", c[0] * c[1] * c[2], f"a probe grid of {c[0]}x{c[1]}x{c[2]}")
    axes = [lo[a] + (np.arange(c[a]) + 0.5) * ((hi[a] - lo[a]) / c[a]) for a in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([x.ravel() for x in g], axis=1)
