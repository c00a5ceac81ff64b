"""Volume PRT probes (prtkit.transfer.probes) against independent references (docs/probes.md).

* the ray pattern's own quadrature is exact for SH products (Gram matrix = I), so an open-sky probe has M = I;
* a disc over a probe: the visible solid angle is 4 pi - 2 pi (1 - cos theta) (the cap's closed form), and
  the whole M matches a dense Gauss-Legendre integral over the cap in the cap's own frame;
* a probe in a closed room sees nothing (M = 0, valid); a probe inside a solid is moved out or flagged;
* a small room with a skylight: M L against brute-force Monte Carlo of the incident SH with its own rays
  (Moller-Trumbore in tests/meshes.py, no Embree) within 4 sigma plus the pattern's quadrature error;
* the bytes do not depend on the block size or the threads.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshes import ray_triangle_hits
from prtkit import sh
from prtkit.errors import ParameterError
from prtkit.geometry.raycast import RayScene
from prtkit.transfer.probes import (
    DEPTH_SIZE,
    min_rays,
    oct_decode,
    oct_encode,
    oct_texel,
    probe_grid,
    probe_transfer,
    sphere_pattern,
)


def _scene(tris: np.ndarray) -> RayScene:
    v = np.asarray(tris, float).reshape(-1, 3)
    return RayScene(v, np.arange(len(v)).reshape(-1, 3))


def _far_triangle() -> RayScene:
    """A scene with one small triangle far away behind the probes (an open sky but for a speck)."""
    return _scene([[[100, -100, 100], [100.1, -100, 100], [100, -100.1, 100]]])


def _quad(a, b, c, d):
    return [[a, b, c], [a, c, d]]


def _box(lo, hi, inward: bool, skylight: float = 0.0) -> np.ndarray:
    """Triangles of an axis-aligned box, normals inward (a room) or outward (a solid); ``skylight`` cuts a
    square hole of that half-width in the top face."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    t = []
    t += _quad((x0, y0, z0), (x0, y0, z1), (x1, y0, z1), (x1, y0, z0))  # floor, facing +y
    t += _quad((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0))  # facing +z
    t += _quad((x0, y0, z1), (x0, y1, z1), (x1, y1, z1), (x1, y0, z1))  # facing -z
    t += _quad((x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1))  # facing +x
    t += _quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0))  # facing -x

    def top(xa, xb, za, zb):  # facing -y
        return _quad((xa, y1, za), (xb, y1, za), (xb, y1, zb), (xa, y1, zb))

    h = skylight
    t += (
        top(x0, x1, z0, z1)
        if h == 0
        else top(x0, -h, z0, z1) + top(h, x1, z0, z1) + top(-h, h, z0, -h) + top(-h, h, h, z1)
    )
    tris = np.array(t, float)
    return tris if inward else tris[:, ::-1]


def _disc(axis, distance, radius, n=512):
    """A disc of ``radius`` centred at ``distance`` along the unit ``axis``, facing the origin; (tris, a, b) with
    a, b an orthonormal frame of the disc's plane."""
    a = np.cross(axis, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    t = 2 * np.pi * np.arange(n) / n
    c = distance * axis
    rim = c + radius * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)
    tris = np.stack([np.repeat(c[None], n, 0), np.roll(rim, -1, 0), rim], axis=1)  # normal toward -axis
    return tris, a, b


def _cap_gram(axis, a, b, cos_t, order, nt=64, nphi=256) -> np.ndarray:
    """integral over the cap {w . axis >= cos_t} of y_i y_j: Gauss-Legendre in cos about ``axis`` x uniform phi."""
    x, w = np.polynomial.legendre.leggauss(nt)
    c = 0.5 * (1 - cos_t) * x + 0.5 * (1 + cos_t)
    w = w * 0.5 * (1 - cos_t)
    phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi
    cc, pp = np.meshgrid(c, phi, indexing="ij")
    s = np.sqrt(1 - cc**2)
    d = cc[..., None] * axis + s[..., None] * (np.cos(pp)[..., None] * a + np.sin(pp)[..., None] * b)
    y = sh.eval_basis(d.reshape(-1, 3), order)
    ww = np.repeat(w, nphi) * (2 * np.pi / nphi)
    return (y * ww[:, None]).T @ y


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_the_pattern_integrates_every_sh_product_exactly(order):
    for rays in (min_rays(order), 257, 2048):
        d, w = sphere_pattern(rays, order, seed=5)
        assert d.shape == (rays, 3) and w.shape == (rays,) and np.all(w > 0)
        assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
        assert abs(w.sum() - 4 * np.pi) < 1e-12
        y = sh.eval_basis(d, order)
        assert np.abs((y * w[:, None]).T @ y - np.eye(order * order)).max() < 1e-12
    with pytest.raises(ParameterError, match="rays"):
        sphere_pattern(min_rays(order) - 1, order)


def test_an_open_sky_probe_has_the_identity():
    res = probe_transfer(_far_triangle(), np.array([[0.0, 0, 0], [1, 2, 3]]), order=4, rays=1024)
    d, w = sphere_pattern(1024, 4)
    y = sh.eval_basis(d, 4)
    own = (y * w[:, None]).T @ y  # the pattern's own quadrature of y_i y_j
    for m in res.transfer:
        assert np.abs(m - own).max() < 1e-6
        assert np.abs(m - np.eye(16)).max() < 1e-6
    assert res.valid.all() and not res.moved.any() and np.all(res.back_fraction == 0)
    assert np.allclose(res.mean_distance, res.far)  # every ray missed


def test_a_disc_over_a_probe_hides_its_cap():
    axis = np.array([0.3, 1.0, 0.2])
    axis /= np.linalg.norm(axis)
    h, radius = 1.0, 1.2
    tris, a, b = _disc(axis, h, radius)
    res = probe_transfer(_scene(tris), np.zeros((1, 3)), order=3, rays=4096)
    m = res.transfer[0].astype(np.float64)
    cos_t = h / math.hypot(h, radius)
    visible = 4 * np.pi * m[0, 0]  # M_00 = integral V y_00^2 = visible solid angle / (4 pi)
    assert abs(visible - (4 * np.pi - 2 * np.pi * (1 - cos_t))) < 0.02  # measured 0.0086 sr of 10.31
    assert np.abs(m - (np.eye(9) - _cap_gram(axis, a, b, cos_t, 3))).max() < 3e-3  # measured 1.3e-3
    assert res.valid[0] and res.back_fraction[0] == 0
    # The rays toward the disc stop at it: its texels in the depth map hold about the distance to it.
    tex = oct_texel(axis[None], DEPTH_SIZE.default)[0]
    assert h <= res.depth[0, tex, 0] <= h / cos_t * 1.05


def test_a_probe_in_a_closed_room_sees_nothing():
    res = probe_transfer(_scene(_box((-2, 0, -2), (2, 2, 2), inward=True)), np.array([[0.5, 1.0, -0.3]]), 3, 512)
    assert np.all(res.transfer == 0)
    assert res.valid[0] and not res.moved[0] and res.back_fraction[0] == 0
    assert 0.7 < res.mean_distance[0] < 2 * math.sqrt(3) * 2  # the walls, not a miss
    assert res.mean_distance[0] < res.far


def test_a_probe_inside_a_solid_is_moved_out_or_flagged():
    solid = _scene(_box((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), inward=False))
    p = np.array([[0.3, 0.1, 0.0], [2.0, 0.0, 0.0]])
    res = probe_transfer(solid, p, order=3, rays=512, max_shift=1.0)
    assert res.moved.tolist() == [True, False] and res.valid.all()
    assert np.array_equal(res.requested, p)
    q = res.positions[0]
    assert np.abs(q).max() > 0.5 and q[0] > 0.5  # out through the nearest face, x = 0.5
    assert np.linalg.norm(q - p[0]) < 0.3  # along the ray nearest to +x: 0.2 / cos of its angle
    assert res.back_fraction[0] == 0 and res.transfer[0, 0, 0] > 0.4  # outside: half the sky or more
    stuck = probe_transfer(solid, p, order=3, rays=512, max_shift=0.05)
    assert stuck.valid.tolist() == [False, True] and not stuck.moved.any()
    assert np.array_equal(stuck.positions, p) and stuck.back_fraction[0] == 1.0


def test_probes_in_a_room_agree_with_brute_force_monte_carlo():
    tris = _box((-2, 0, -2), (2, 2, 2), inward=True, skylight=0.75)

    def radiance(d):  # bands 0..2 only: its order-3 SH is exact
        return 1 + 0.8 * d[:, 1] + 0.5 * d[:, 0] + 0.3 * d[:, 0] * d[:, 2]

    ss = sh.gauss_legendre(8)
    light = (sh.eval_basis(ss.dirs, 3) * (ss.weights * radiance(ss.dirs))[:, None]).sum(0)
    points = np.array([[0.0, 1.0, 0.0], [1.2, 0.5, -0.7], [-1.0, 1.5, 1.0]])
    res = probe_transfer(_scene(tris), points, order=3, rays=4096)
    assert res.valid.all()
    incident = res.transfer.astype(np.float64) @ light
    rng = np.random.default_rng(7)
    n = 100_000
    for k, p in enumerate(points):
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        vis = ~ray_triangle_hits(np.repeat(p[None], n, 0), d, tris)
        g = 4 * np.pi * (vis * radiance(d))[:, None] * sh.eval_basis(d, 3)
        ref, sigma = g.mean(0), g.std(0) / math.sqrt(n)
        # 4 sigma of the MC plus the pattern's deterministic quadrature error (measured max 0.016 / 2.8 sigma)
        assert np.all(np.abs(incident[k] - ref) <= 4 * sigma + 5e-3), (k, incident[k] - ref, sigma)


def test_the_bytes_do_not_depend_on_blocks_or_threads():
    tris = np.vstack(
        [_box((-2, 0, -2), (2, 2, 2), inward=True, skylight=0.75), _box((-0.5, 0, -0.5), (0.5, 0.8, 0.5), False)]
    )
    scene = _scene(tris)
    points = probe_grid(((-2, 0, -2), (2, 2, 2)), (3, 2, 3))
    a = probe_transfer(scene, points, order=3, rays=300, seed=3, threads=1)
    b = probe_transfer(scene, points, order=3, rays=300, seed=3, threads=2, block_rays=700)
    assert a.moved.any()  # the grid's centre probe sits in the solid box
    for name in ("transfer", "positions", "valid", "moved", "back_fraction", "mean_distance", "depth"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name


def test_the_octahedral_map_round_trips_and_the_grid_is_cell_centred():
    d, _ = sphere_pattern(500, 3)
    assert np.allclose(oct_decode(oct_encode(d)), d, atol=1e-12)
    assert np.all(np.abs(oct_encode(d)) <= 1)
    g = probe_grid(((0, 0, 0), (4, 2, 1)), (4, 2, 1))
    assert g.shape == (8, 3)
    assert (
        np.allclose(g[0], [0.5, 0.5, 0.5]) and np.allclose(g[1], [0.5, 1.5, 0.5]) and np.allclose(g[2], [1.5, 0.5, 0.5])
    )
    with pytest.raises(ParameterError, match="mode"):
        probe_transfer(_far_triangle(), g, mode="interreflected")
