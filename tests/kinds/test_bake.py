"""The diffuse baker against closed forms, an independent Monte Carlo reference and a geometric series."""

import math

import numpy as np
import pytest

import prtkit.sh as sh
from meshes import grid_plane, icosphere, ray_triangle_hits
from prtkit.geometry import load_mesh
from prtkit.transfer import BakeOptions, bake_diffuse, hemisphere_pattern, interreflect

BUNNY = "assets/meshes/bunny.ply"


def constant_light(value, order):
    L = np.zeros((order * order, 3))
    L[0] = np.asarray(value, float) * 2 * math.sqrt(math.pi)  # radiance `value` from every direction
    return L


def test_white_furnace_unshadowed():
    m = load_mesh(BUNNY)
    r = bake_diffuse(m, BakeOptions(mode="unshadowed", order=4, channels=3), albedo=[0.8, 0.5, 0.2])
    B = np.einsum("vck,kc->vc", r.transfer, constant_light([1.5, 1.5, 1.5], 4))
    assert np.allclose(B, [1.2, 0.75, 0.3], rtol=1e-5)


def test_unshadowed_matches_quadrature(rng):
    # T_k = (1/pi) integral max(n.w, 0) Y_k(w) dw, by brute-force quadrature at a few normals.
    q = sh.gauss_legendre(120)
    y = sh.eval_basis(q.dirs, 4)
    m = icosphere(1)
    r = bake_diffuse(m, BakeOptions(mode="unshadowed", order=4))
    for v in (0, 5, 17):
        ref = (np.clip(q.dirs @ m.normals[v], 0, None) * q.weights) @ y / math.pi
        assert np.allclose(r.transfer[v, 0], ref, atol=2e-4)


def test_hemisphere_pattern_is_cosine_distributed():
    d = hemisphere_pattern(4096, seed=3)
    assert np.all(d[:, 1] >= 0) and np.allclose(np.linalg.norm(d, axis=1), 1)
    # E[cos] under pdf cos/pi is 2/3; E[cos^2] is 1/2; azimuth balanced.
    assert d[:, 1].mean() == pytest.approx(2 / 3, abs=2e-3)
    assert (d[:, 1] ** 2).mean() == pytest.approx(0.5, abs=2e-3)
    assert abs(d[:, 0].mean()) < 5e-3 and abs(d[:, 2].mean()) < 5e-3


def test_convex_shadowed_equals_unshadowed():
    m = icosphere(2)
    a = bake_diffuse(m, BakeOptions(mode="unshadowed", order=4)).transfer
    b = bake_diffuse(m, BakeOptions(mode="shadowed", order=4, rays=1024)).transfer
    assert np.max(np.abs(a - b)) < 0.01  # Monte Carlo noise only: nothing occludes a convex body
    assert np.abs(a - b).mean() < 2e-3


def band_limited_light(dirs):
    """A smooth positive-ish light written directly (no SH): 1 + 0.6 y + 0.3 x + 0.25 (z^2 - x^2)."""
    x, y, z = dirs.T
    return 1 + 0.6 * y + 0.3 * x + 0.25 * (z * z - x * x)


def test_shadowed_against_independent_monte_carlo():
    plane = grid_plane(8, 4.0)
    ball = icosphere(2, radius=0.7, center=(0.3, 0.9, -0.2))
    order = 3
    q = sh.gauss_legendre(8)
    L = sh.project(band_limited_light(q.dirs), q.dirs, q.weights, order)  # exact: degree 2
    r = bake_diffuse(plane, BakeOptions(mode="shadowed", order=order, rays=4096, seed=1), blockers=[ball])
    B = r.transfer[:, 0, :] @ L
    tris = ball.positions[ball.faces]
    rng = np.random.default_rng(7)
    n = 60000
    # Uniform hemisphere directions about +Y (pdf 1 / 2pi): B = (1/pi) * mean(V L cos) * 2pi.
    u1, u2 = rng.random(n), rng.random(n)
    cos_t, phi = u1, 2 * math.pi * u2
    sin_t = np.sqrt(1 - cos_t**2)
    dirs = np.stack([sin_t * np.sin(phi), cos_t, sin_t * np.cos(phi)], 1)
    checked = 0
    for v in np.argsort(np.linalg.norm(plane.positions[:, [0, 2]] - [0.3, -0.2], axis=1))[:6]:
        o = np.tile(plane.positions[v] + [0, 1e-5, 0], (n, 1))
        vis = ~ray_triangle_hits(o, dirs, tris)
        ref = 2 * np.mean(vis * band_limited_light(dirs) * cos_t)
        unshadowed = 2 * np.mean(band_limited_light(dirs) * cos_t)
        assert ref < 0.9 * unshadowed  # the ball really shadows these vertices
        assert B[v] == pytest.approx(ref, abs=0.015 * unshadowed)
        checked += 1
    assert checked == 6


def test_blocker_and_max_distance():
    plane = grid_plane(6, 4.0)
    ball = icosphere(2, radius=0.7, center=(0, 1.0, 0))
    centre = int(np.argmin(np.linalg.norm(plane.positions, axis=1)))
    free = bake_diffuse(plane, BakeOptions(mode="shadowed", order=2, rays=512)).transfer[centre, 0, 0]
    shadow = bake_diffuse(plane, BakeOptions(mode="shadowed", order=2, rays=512), blockers=[ball]).transfer
    near = bake_diffuse(
        plane, BakeOptions(mode="shadowed", order=2, rays=512, max_distance=0.2), blockers=[ball]
    ).transfer
    assert shadow.shape[0] == plane.n_vertices  # the blocker gets no transfer of its own
    assert shadow[centre, 0, 0] < 0.7 * free
    assert near[centre, 0, 0] == pytest.approx(free, rel=1e-6)  # the ball is 0.3 away: beyond max distance


def test_interreflection_geometric_series_inside_sphere():
    # Inside a closed sphere every ray hits a front face, so a constant direct transfer c grows as
    # c (1 + a + ... + a^N) exactly: the geometric series the bounces must reproduce.
    m = icosphere(2, inward=True)
    a = 0.6
    direct = np.zeros((m.n_vertices, 1, 4), np.float32)
    direct[:, 0, 0] = 0.5
    for N in (1, 2, 5):
        total = interreflect(m, direct, N, rays=64, albedo=[a, a, a])
        expect = 0.5 * (1 - a ** (N + 1)) / (1 - a)
        assert np.allclose(total[:, 0, 0], expect, rtol=1e-4), N
        assert np.allclose(total[:, 0, 1:], 0, atol=1e-6)
    long = interreflect(m, direct, 40, rays=16, albedo=[a, a, a])
    assert np.allclose(long[:, 0, 0], 0.5 / (1 - a), rtol=1e-3)


def test_interreflection_grows_and_converges_with_colour_bleeding():
    m = load_mesh(BUNNY)
    dc = []
    for b in (0, 1, 2, 3):
        r = bake_diffuse(
            m, BakeOptions(mode="interreflected", order=2, rays=64, bounces=b, channels=3), albedo=[0.9, 0.5, 0.1]
        )
        dc.append(r.transfer[:, :, 0].mean(0))
    dc = np.array(dc)
    steps = np.diff(dc, axis=0)
    assert np.all(steps > 0)  # radiance grows with bounces
    assert np.all(steps[1:] < 0.6 * steps[:-1])  # and converges
    # Colour bleeding: the red channel gains relatively more (albedo^2 vs albedo) than the blue one.
    gain = dc[-1] / dc[0]
    assert gain[0] > gain[1] > gain[2]


def test_determinism_and_threads():
    m = icosphere(2)
    plane = grid_plane(4)
    opt = BakeOptions(mode="interreflected", order=3, rays=128, bounces=2, seed=5)
    a = bake_diffuse(plane, opt, blockers=[m]).transfer
    b = bake_diffuse(plane, BakeOptions(**{**opt.__dict__, "threads": 1}), blockers=[m]).transfer
    c = bake_diffuse(plane, BakeOptions(**{**opt.__dict__, "seed": 6}), blockers=[m]).transfer
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_bake_options_bad_input():
    m = icosphere(1)
    for kw, match in [
        ({"mode": "glossy"}, "mode"),
        ({"order": 11}, "order"),
        ({"rays": 0}, "rays"),
        ({"channels": 2}, "channels"),
        ({"bounces": -1}, "bounces"),
        ({"max_distance": -1.0}, "max_distance"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**32}, "seed"),
        ({"seed": 1.5}, "seed"),
    ]:
        with pytest.raises(ValueError, match=match):
            bake_diffuse(m, BakeOptions(**kw))
    with pytest.raises(ValueError, match="albedo"):
        bake_diffuse(m, BakeOptions(mode="unshadowed"), albedo=[1, 2])
    # Rays per vertex are held to prtkit.limits before any ray is cast (a library caller gets it too).
    from prtkit.errors import PrtkitError

    with pytest.raises(PrtkitError, match="PRTKIT_MAX_RAYS"):
        bake_diffuse(m, BakeOptions(rays=10**12))
