"""Interreflected probes (issue 26): the light the scene's surfaces send toward a probe.

References written here: the furnace over a white-ish plane (closed forms of a square's solid angle and
form factor) and a Monte Carlo of one-bounce incident radiance (a plane and a floating box traced in
numpy, each hit point's exit radiance gathered with its own visibility); bytes independent of blocks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshes import grid_plane
from prtkit import sh
from prtkit.errors import ParameterError
from prtkit.geometry.mesh import Mesh
from prtkit.kinds.probes import bake_probes

Y00 = 0.5 / math.sqrt(math.pi)
Y1 = math.sqrt(3.0 / (4.0 * math.pi))


def _one_probe(at, **kw):
    lo = np.asarray(at, float) - 0.5
    return {"bounds": (lo, lo + 1.0), **kw}


def _constant_light(order):
    light = np.zeros(order * order)
    light[0] = math.sqrt(4.0 * math.pi)  # L(w) = 1
    return light


@pytest.mark.parametrize("albedo", [0.6, 1.0])
def test_furnace_over_a_plane_reaches_the_closed_form(albedo):
    b, h = 20.0, 1.0  # a 40 x 40 square, the probe 1 above its centre
    plane = grid_plane(n=8, size=2 * b)
    bake = bake_probes(
        plane, (1, 1, 1), **_one_probe((0.0, h, 0.0)), order=3, rays=4096, mode="interreflected", bounces=1,
        albedo=albedo, surface_rays=64,
    )  # fmt: skip
    inc = bake.transfer[0].astype(np.float64) @ _constant_light(3)
    omega = 4.0 * math.atan(b * b / (h * math.sqrt(h * h + 2 * b * b)))  # the square's solid angle
    x = b / h  # point-to-parallel-square form factor: four quarters with a corner below the point
    f = 4 * (x / math.sqrt(1 + x * x) * math.atan(x / math.sqrt(1 + x * x))) / math.pi
    dc = Y00 * ((4 * math.pi - omega) + albedo * omega)
    lin_y = Y1 * (1.0 - albedo) * math.pi * f
    # The pattern's rings cut the square's edge near the horizon: 0.4 % of the DC at 4096 rays (docs/probes.md).
    assert inc[0] == pytest.approx(dc, rel=1e-2)
    assert inc[2] == pytest.approx(lin_y, abs=1e-2 * dc)
    assert np.abs(inc[[1, 3]]).max() < 1e-3 * dc
    # Exactly: every blocked direction brings the plane's radiance a (an unoccluded vertex's DC is exact),
    # so the DC's gain over the shadowed probe is a times the blocked solid angle the shadowed one lost.
    sky = bake_probes(plane, (1, 1, 1), **_one_probe((0.0, h, 0.0)), order=3, rays=4096)
    sky_dc = float(sky.transfer[0, 0, 0]) * math.sqrt(4.0 * math.pi)
    assert inc[0] - sky_dc == pytest.approx(albedo * (4 * math.pi * Y00 - sky_dc), rel=1e-5)


def _box(lo, hi, n):
    """A closed axis-aligned box, each face an n x n grid with its own vertices (flat normals), outward."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pos, faces, normals = [], [], []
    t = np.linspace(0.0, 1.0, n + 1)
    s, r = np.meshgrid(t, t, indexing="ij")
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for side in (0, 1):
            p = np.zeros((s.size, 3))
            p[:, axis] = (lo, hi)[side][axis]
            p[:, u] = lo[u] + s.ravel() * (hi[u] - lo[u])
            p[:, v] = lo[v] + r.ravel() * (hi[v] - lo[v])
            nrm = np.zeros(3)
            nrm[axis] = 1.0 if side else -1.0
            f = np.vstack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
            e1, e2 = p[f[0, 1]] - p[f[0, 0]], p[f[0, 2]] - p[f[0, 0]]
            if np.dot(np.cross(e1, e2), nrm) < 0:
                f = f[:, ::-1]
            faces.append(f + sum(len(q) for q in pos))
            pos.append(p)
            normals.append(np.tile(nrm, (len(p), 1)))
    return Mesh(np.vstack(pos), np.vstack(faces), np.vstack(normals), name="box")


PLANE_HALF = 2.0
BOX = (np.array([0.2, 0.3, -0.4]), np.array([1.0, 1.1, 0.4]))


def _cast(o, d):
    """Closest hits of rays (N, 3) on the plane square (y = 0, |x|, |z| <= 2, facing +Y) and the box:
    (t, normal) with t = inf for a miss; a hit on a back face has normal . d > 0."""
    t = np.full(len(o), np.inf)
    nrm = np.zeros((len(o), 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        tp = -o[:, 1] / d[:, 1]
        hp = o + tp[:, None] * d
        ok = (tp > 1e-9) & (np.abs(hp[:, 0]) <= PLANE_HALF) & (np.abs(hp[:, 2]) <= PLANE_HALF)
        t[ok] = tp[ok]
        nrm[ok] = (0.0, 1.0, 0.0)
        t1, t2 = (BOX[0] - o) / d, (BOX[1] - o) / d
        tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
        enter, leave = tmin.max(1), tmax.min(1)
        hit = (leave >= np.maximum(enter, 1e-9)) & (enter > 1e-9) & (enter < t)
    axis = tmin.argmax(1)
    t[hit] = enter[hit]
    nrm[hit] = 0.0
    nrm[hit, axis[hit]] = -np.sign(d[hit, axis[hit]])
    return t, nrm


def _light(w):
    d = np.array([0.5, 1.0, 0.3]) / np.linalg.norm([0.5, 1.0, 0.3])
    return (1.0 + w @ d) ** 2  # degree 2: exactly order 3, brighter from above


def _frame(n):
    a = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]))
    t = np.cross(n, a)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(n, t)


def _reference_incident(p, albedo, order, rng):
    """The probe's incident SH by quadrature over directions (Gauss-Legendre x azimuths) and, per surface
    hit, the exit radiance a/pi * integral V L cos by cosine-sampled Monte Carlo with its own visibility."""
    x, wx = np.polynomial.legendre.leggauss(64)
    m = 128
    phi = 2 * np.pi * (np.arange(m)[None, :] + rng.random((64, 1))) / m
    st = np.sqrt(1 - x * x)[:, None]
    w = np.stack([st * np.cos(phi), np.broadcast_to(x[:, None], phi.shape), st * np.sin(phi)], -1).reshape(-1, 3)
    weights = np.repeat(wx * 2 * np.pi / m, m)
    t, nrm = _cast(np.tile(p, (len(w), 1)), w)
    radiance = _light(w)
    front = np.isfinite(t) & ((nrm * w).sum(1) < 0)
    radiance[np.isfinite(t)] = 0.0
    ys = p + t[front, None] * w[front]
    ns = nrm[front]
    k = 512
    u1, u2 = rng.random((len(ys), k)), rng.random((len(ys), k))
    r, a = np.sqrt(u1), 2 * np.pi * u2  # cosine-distributed: estimator a/pi * pi/k * sum V L = a/k sum V L
    tx, ty = _frame(ns)
    loc = np.stack([r * np.cos(a), r * np.sin(a), np.sqrt(1 - u1)], -1)
    dirs = loc[..., :1] * tx[:, None] + loc[..., 1:2] * ty[:, None] + loc[..., 2:] * ns[:, None]
    o = np.repeat(ys + 1e-7 * ns, k, axis=0)
    tt, _ = _cast(o, dirs.reshape(-1, 3))
    vis = ~np.isfinite(tt)
    radiance[front] = albedo * (vis * _light(dirs.reshape(-1, 3))).reshape(-1, k).mean(1)
    return (weights * radiance) @ sh.eval_basis(w, order)


def test_one_bounce_against_monte_carlo():
    order, albedo, p = 3, 0.7, np.array([-0.6, 0.6, 0.4])
    plane = grid_plane(n=60, size=2 * PLANE_HALF)
    box = _box(*BOX, 8)
    x, wx = np.polynomial.legendre.leggauss(16)  # the light's SH by a quadrature exact for degree 2 x 2
    phi = 2 * np.pi * np.arange(32) / 32
    st = np.sqrt(1 - x * x)[:, None]
    w = np.stack([st * np.cos(phi), np.broadcast_to(x[:, None], (16, 32)), st * np.sin(phi)], -1).reshape(-1, 3)
    light = (np.repeat(wx * 2 * np.pi / 32, 32) * _light(w)) @ sh.eval_basis(w, order)
    kw = dict(**_one_probe(p), order=order, rays=4096, blockers=[box])
    inter = bake_probes(plane, (1, 1, 1), mode="interreflected", bounces=1, albedo=albedo, surface_rays=1024, **kw)
    shadowed = bake_probes(plane, (1, 1, 1), **kw)
    assert inter.valid[0] and not inter.moved[0]
    got = inter.transfer[0].astype(np.float64) @ light
    sky = shadowed.transfer[0].astype(np.float64) @ light
    ref = _reference_incident(p, albedo, order, np.random.default_rng(5))
    ref_sky = _reference_incident(p, 0.0, order, np.random.default_rng(6))
    assert np.abs(got - ref).max() < 0.01 * ref[0]
    bounce, ref_bounce = got - sky, ref - ref_sky  # the surfaces' light alone: a quarter of the DC here
    assert ref_bounce[0] > 0.15 * ref[0]
    assert np.abs(bounce - ref_bounce).max() < 0.03 * ref_bounce[0]


def test_bytes_do_not_depend_on_blocks_or_threads():
    plane = grid_plane(n=6, size=3.0)
    box = _box(*BOX, 2)
    kw = dict(bounds=((-1, 0.1, -1), (1, 1.4, 1)), order=3, rays=300, mode="interreflected", bounces=2,
              blockers=[box], surface_rays=32)  # fmt: skip
    a = bake_probes(plane, (3, 2, 3), threads=1, **kw)
    b = bake_probes(plane, (3, 2, 3), threads=2, block_rays=700, **kw)
    assert a.transfer.tobytes() == b.transfer.tobytes() and a.depth.tobytes() == b.depth.tobytes()
    shadowed = bake_probes(plane, (3, 2, 3), **{**kw, "mode": "shadowed", "surface_rays": None})
    assert not np.array_equal(a.transfer, shadowed.transfer)


def test_refusals():
    plane = grid_plane(n=2, size=1.0)
    with pytest.raises(ParameterError, match="bounces"):
        bake_probes(plane, (1, 1, 1), mode="interreflected", bounces=0, order=2, rays=16)
    with pytest.raises(ParameterError, match="albedo"):
        bake_probes(plane, (1, 1, 1), albedo=0.5, order=2, rays=16)
