"""Source radiance fields (Zhou et al. 2005, section 3.2): a spherical emitter against the closed-form irradiance,
a shaded emitter against brute-force ray casting as the grid is refined, one- and double-sided panels,
bit-identical bakes, refused emission."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.integrate import quad
from scipy.special import eval_legendre

from prtkit.errors import ParameterError
from prtkit.relight.source_field import posed_radiance, shade_source
from prtkit.sh import eval_basis
from prtkit.transfer.shadow_field import FieldOptions
from prtkit.transfer.source_field import bake_source_field

LE = np.array([2.0, 1.0, 0.5])


def legendre_integral(l, lo, hi, power=0):
    """integral_lo^hi x^power P_l(x) dx (scipy quadrature)."""
    return quad(lambda x: x**power * eval_legendre(l, x), lo, hi)[0]


def cosine_transfer(normals, order):
    """SH (N, n^2) of max(w . n, 0) / pi, the diffuse transfer of albedo 1 without shadows (closed form):
    a zonal function sum_l f_l P_l(w . n) has c_lm = 4 pi / (2l + 1) f_l Y_lm(n)."""
    f = [(2 * l + 1) / (2 * np.pi) * legendre_integral(l, 0.0, 1.0, 1) for l in range(order)]
    band = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    scale = np.array([4 * np.pi / (2 * l + 1) * f[l] for l in range(order)])[band]
    return scale * eval_basis(normals, order)


def sphere_light(d, theta, r, order=None):
    """A Lambertian receiver's radiance / albedo under a sphere of radiance 1 and radius r seen at distance d,
    theta off its normal: (r / d)^2 cos(theta) exactly (fully above the horizon), or with ``order`` the same
    integral against the clamped cosine truncated to that SH order (integral f g = sum_l 4 pi / (2l + 1) f_l g_l
    P_l(cos theta) for zonal f, g of Legendre coefficients f_l, g_l)."""
    if order is None:
        return (r / d) ** 2 * np.cos(theta)
    cos_a = np.sqrt(1 - (r / d) ** 2)
    total = 0.0
    for l in range(order):
        cap = (2 * l + 1) / 2 * legendre_integral(l, cos_a, 1.0)
        cosine = (2 * l + 1) / (2 * np.pi) * legendre_integral(l, 0.0, 1.0, 1)
        total += 4 * np.pi / (2 * l + 1) * cap * cosine * eval_legendre(l, np.cos(theta))
    return total


def tilted(axis, theta, rng):
    """A unit vector at angle theta from unit ``axis``, about it at a random azimuth."""
    side = np.cross(axis, rng.normal(size=3))
    side /= np.linalg.norm(side)
    return np.cos(theta) * axis + np.sin(theta) * side


def test_sphere_emitter_against_the_closed_form_irradiance():
    r = 0.3
    ball = trimesh.creation.icosphere(4, radius=r)
    emission = np.tile(LE, (len(ball.faces), 1))
    order = 4
    field = bake_source_field(
        ball.vertices, ball.faces, emission, FieldOptions(order, shells=8, inner=1.0, outer=12.0, rays=512)
    )
    rng = np.random.default_rng(3)
    rows = []
    for d in (0.55, 0.9, 1.7, 2.6):
        alpha = np.arcsin(r / d)
        for theta in np.radians([0.0, 30.0, 55.0]):
            if theta + alpha >= np.pi / 2:
                continue
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            p = d * u  # the receiver point; the emitter's centre is at -u from it
            n = tilted(-u, theta, rng)
            t = cosine_transfer(n[None], order)[:, None, :]  # (1, 1, n^2)
            got = shade_source(t, p[None], field, (np.eye(3), np.zeros(3), 1.0))[0]
            rows.append((d, theta, got, sphere_light(d, theta, r, order), sphere_light(d, theta, r)))
    for d, theta, got, sh_form, exact in rows:
        print(
            f"d={d:.2f} theta={np.degrees(theta):4.0f}: SRF {got[0] / LE[0]:.5f}, order-{order} closed form"
            f" {sh_form:.5f}, exact {exact:.5f}"
        )
        # The channels are the one field times the emission: exactly, but for float32 rounding.
        assert np.allclose(got / LE, got[0] / LE[0], rtol=1e-5)
        rel = abs(got[0] / LE[0] - sh_form) / exact
        assert rel < 0.02  # the field (interpolated between shells, the facets, the rays) against the closed form
        # Against the exact irradiance, within the SH order's own error (what the order-4 clamped cosine misses).
        assert abs(got[0] / LE[0] - exact) <= abs(sh_form - exact) + 0.02 * exact


def capped_cube():
    """An emissive cube (faces 0..11, radiance LE) under a wider non-emissive plate above it: a lamp with a hat."""
    cube = trimesh.creation.box(extents=(0.3, 0.3, 0.3))
    hat = trimesh.creation.box(extents=(0.8, 0.04, 0.8))
    hat.apply_translation([0.1, 0.25, 0.0])
    v = np.vstack([cube.vertices, hat.vertices])
    f = np.vstack([cube.faces, hat.faces + len(cube.vertices)])
    emission = np.zeros((len(f), 3))
    emission[: len(cube.faces)] = LE
    return v, f, emission


def brute_force_radiance_sh(v, f, emission, pts, order, rays, rng):
    """S (N, n^2, 3) by Monte Carlo: random directions uniform over the cone that holds the whole mesh, the first
    hit of each (trimesh's ray caster) carrying its face's emission when it is hit from the front."""
    mesh = trimesh.Trimesh(v, f, process=False)
    c = 0.5 * (v.min(0) + v.max(0))
    big = 1.01 * np.linalg.norm(v - c, axis=1).max()
    out = np.zeros((len(pts), order * order, 3))
    for i, p in enumerate(pts):
        axis = (c - p) / np.linalg.norm(c - p)
        cos_a = np.sqrt(1 - min(1.0, (big / np.linalg.norm(c - p)) ** 2))
        ct = 1 - rng.random(rays) * (1 - cos_a)
        ph = 2 * np.pi * rng.random(rays)
        e1 = np.cross(axis, [0.3, 1.0, 0.1])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        st = np.sqrt(1 - ct**2)
        w = ct[:, None] * axis + (st * np.cos(ph))[:, None] * e1 + (st * np.sin(ph))[:, None] * e2
        tri = mesh.ray.intersects_first(np.tile(p, (rays, 1)), w)
        hit = tri >= 0
        front = np.zeros(rays, bool)
        front[hit] = (mesh.face_normals[tri[hit]] * w[hit]).sum(1) < 0
        radiance = np.where(front[:, None], emission[np.maximum(tri, 0)], 0.0)
        out[i] = 2 * np.pi * (1 - cos_a) / rays * eval_basis(w, order).T @ radiance
    return out


def test_shaded_emitter_error_falls_as_shells_and_directions_are_refined():
    v, f, emission = capped_cube()
    rng = np.random.default_rng(7)
    u = rng.normal(size=(60, 3))
    u[:, 1] = -np.abs(u[:, 1])  # below and beside the hat, where the light goes
    bound = np.linalg.norm(v - 0.5 * (v.min(0) + v.max(0)), axis=1).max()
    pts = u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(1.3, 4.0, (60, 1)) * bound
    ref = brute_force_radiance_sh(v, f, emission, pts, 4, 20000, rng)
    errs = []
    for shells, t, p in ((4, 5, 8), (6, 9, 16), (12, 17, 32)):
        opt = FieldOptions(order=4, shells=shells, inner=1.0, outer=8.0, n_theta=t, n_phi=p, rays=256)
        got = posed_radiance(bake_source_field(v, f, emission, opt), pts, np.eye(3), np.zeros(3))
        errs.append(float(np.sqrt(np.mean((got - ref) ** 2) / np.mean(ref**2))))
    print("shaded emitter's SRF between samples against brute force, relative rms (4x5x8, 6x9x16, 12x17x32):", errs)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.04  # the reference's own noise is about 0.02


def test_one_sided_panel_lights_its_front_only_and_a_double_sided_one_both():
    quad_v = np.array([[-0.5, 0, -0.5], [0.5, 0, -0.5], [0.5, 0, 0.5], [-0.5, 0, 0.5]])
    panel = np.array([[0, 1, 2], [0, 2, 3]])  # counter-clockwise seen from below: its front faces -Y
    opt = FieldOptions(order=2, shells=4, n_theta=5, n_phi=8, rays=128)
    one = bake_source_field(quad_v, panel, np.ones((2, 3)), opt)
    two = bake_source_field(quad_v, panel, np.ones((2, 3)), opt, double_sided=np.ones(2, bool))
    above, below = np.array([[0.1, 1.0, 0.0]]), np.array([[0.1, -1.0, 0.0]])
    at = lambda fld, p: posed_radiance(fld, p, np.eye(3), np.zeros(3))[0, 0, 0]  # noqa: E731
    assert at(one, above) == 0.0 and at(one, below) > 0
    assert np.isclose(at(two, above), at(two, below), rtol=0.02) and np.isclose(at(two, below), at(one, below))


def test_bytes_do_not_depend_on_threads_or_blocks():
    v, f, emission = capped_cube()
    emission[3] = [0.25, 4.0, 1.0]  # a second radiance: two groups summed in their fixed order
    opt = FieldOptions(order=4, shells=3, n_theta=5, n_phi=8, rays=96)
    runs = [
        bake_source_field(v, f, emission, opt, threads=th, block_points=bp) for th, bp in ((1, None), (3, 7), (2, 1))
    ]
    assert all(r.coeffs.tobytes() == runs[0].coeffs.tobytes() for r in runs)


@pytest.mark.parametrize(
    "bad, words",
    [(np.nan, "got a value nan"), (-1.0, "got a value -1.0"), ("short", "got shape (23, 3)"), (0.0, "no face emits")],
)
def test_bad_emission_is_refused_naming_the_parameter(bad, words):
    v, f, emission = capped_cube()
    if bad == "short":
        emission = emission[:-1]
    elif bad == 0.0:
        emission[:] = 0.0
    else:
        emission[0, 1] = bad
    with pytest.raises(ParameterError, match=r"^emission: ") as e:
        bake_source_field(v, f, emission, FieldOptions())
    assert words in str(e.value) and "\n" not in str(e.value)
