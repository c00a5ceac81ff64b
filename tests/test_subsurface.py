"""Subsurface transfer: the dipole against Jensen 2001's closed forms and quadrature, the multipole of
Donner & Jensen 2005 on thin slabs against an independent image series, physical limits."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from meshes import grid_plane
from prtkit.cli import main
from prtkit.geometry import finish_mesh
from prtkit.transfer import PRESETS, BakeOptions, Dipole, bake_diffuse, bake_subsurface, scatter_transfer
from prtkit.transfer.subsurface import vertex_thickness


def rd_reference(r, sa, ss, eta):
    """Jensen et al. 2001 eq. 5, written out independently for one channel."""
    st = sa + ss
    alpha = ss / st
    s_tr = math.sqrt(3 * sa * st)
    fdr = -1.440 / eta**2 + 0.710 / eta + 0.668 + 0.0636 * eta
    A = (1 + fdr) / (1 - fdr)
    zr = 1 / st
    zv = zr * (1 + 4 * A / 3)
    dr, dv = math.hypot(r, zr), math.hypot(r, zv)
    return (
        alpha
        / (4 * math.pi)
        * (zr * (s_tr * dr + 1) * math.exp(-s_tr * dr) / dr**3 + zv * (s_tr * dv + 1) * math.exp(-s_tr * dv) / dv**3)
    )


@pytest.mark.parametrize("name", ["marble", "skin1", "ketchup"])
def test_rd_matches_paper_and_integrates_to_total(name):
    ss, sa = PRESETS[name]
    d = Dipole.preset(name)
    for r in (0.0, 0.1, 1.0, 5.0):
        got = d.rd(r)
        for c in range(3):
            assert got[c] == pytest.approx(rd_reference(r, sa[c], ss[c], 1.3), rel=1e-12)
    total = d.total_reflectance()
    for c in range(3):
        num = quad(lambda r: 2 * math.pi * r * rd_reference(r, sa[c], ss[c], 1.3), 0, np.inf, limit=400)[0]
        assert total[c] == pytest.approx(num, rel=1e-6)
        part = quad(lambda r: 2 * math.pi * r * rd_reference(r, sa[c], ss[c], 1.3), 0, 2.0, limit=400)[0]
        assert d.disk_integral(2.0)[c] == pytest.approx(part, rel=1e-8)
    r = d.cutoff_radius(1e-3)
    assert np.all(1 - d.disk_integral(r) / total <= 1e-3 + 1e-9)
    assert np.any(1 - d.disk_integral(0.98 * r) / total > 1e-3)


def test_spatially_varying_input_against_hankel_transform():
    # Input T(x) = 1 + 0.5 sin(k x) on a large flat plane.  The exact convolution with R_d is
    # F(inf) + 0.5 sin(k x_i) H(k), H(k) = 2 pi integral R_d(r) J0(k r) r dr (a Hankel transform,
    # computed here by quadrature): an independent check of the hierarchy and of the quadrature.
    from scipy.special import j0

    plane = grid_plane(60, 4.0)
    scale = 20.0  # mm per unit: 80 mm plane, 1.3 mm spacing
    k = 2 * math.pi / 20.0
    x_mm = plane.positions[:, 0] * scale
    t = (1 + 0.5 * np.sin(k * x_mm))[:, None, None]
    name = "skin1"
    d = Dipole.preset(name)
    out, stats = scatter_transfer(plane.positions, plane.faces, t, d, length_scale=scale)
    assert stats["aggregate_pairs"] > 0 and stats["cutoff_mm"] < 38  # hierarchy used; plane wider than cut-off
    ss, sa = PRESETS[name]
    centre = np.flatnonzero(np.max(np.abs(plane.positions[:, [0, 2]]), axis=1) * scale < 40 - stats["cutoff_mm"])
    assert len(centre) > 20
    for c in range(3):
        H = quad(lambda r: 2 * math.pi * r * rd_reference(r, sa[c], ss[c], 1.3) * j0(k * r), 0, 60, limit=500)[0]
        expect = d.total_reflectance()[c] + 0.5 * np.sin(k * x_mm[centre]) * H
        assert np.max(np.abs(out[centre, c, 0] - expect)) < 0.02 * d.total_reflectance()[c], c


def test_large_flat_object_reflects_its_albedo_and_white_without_absorption():
    # A flat slab much larger than the diffusion length, lit uniformly: the centre reflects the
    # dipole's total diffuse reflectance; as sigma_a -> 0 that albedo -> 1 (a white diffuse surface).
    plane = grid_plane(40, 4.0)
    t = np.ones((plane.n_vertices, 1, 1))
    d = Dipole.make([1e-3] * 3, [2.0] * 3, 1.3)
    out, st = scatter_transfer(plane.positions, plane.faces, t, d, length_scale=100.0)
    centre = np.linalg.norm(plane.positions[:, [0, 2]], axis=1) < 0.4
    assert st["cutoff_mm"] < 150  # the slab extends 200 mm from the centre in every direction
    assert np.allclose(out[centre, :, 0], d.total_reflectance(), rtol=0.02)
    albedos = [Dipole.make([a] * 3, [2.0] * 3).total_reflectance()[0] for a in (1e-2, 1e-4, 1e-6, 1e-9)]
    assert np.all(np.diff(albedos) > 0) and albedos[-1] == pytest.approx(1.0, abs=2e-4)


def slab(thickness=0.05, n=16, size=2.0):
    top = grid_plane(n, size, y=thickness / 2)
    bot = grid_plane(n, size, y=-thickness / 2)
    v = np.vstack([top.positions, bot.positions])
    f = np.vstack([top.faces, bot.faces[:, ::-1] + top.n_vertices])  # bottom faces point down
    return finish_mesh("slab", v, f), top.n_vertices


def test_thin_part_lit_from_behind_receives_light():
    mesh, n_top = slab()
    order = 2
    L = np.zeros((order * order, 3))
    L[0] = 1.0 * 2 * math.sqrt(math.pi) * 0.5
    L[2] = -1.0  # light from below (-Y)
    opt = BakeOptions(mode="subsurface", order=order, rays=256, bounces=0)
    sss = bake_subsurface(mesh, Dipole.preset("marble"), 10.0, opt).transfer
    diffuse = bake_diffuse(mesh, BakeOptions(mode="shadowed", order=order, rays=256)).transfer
    centre = np.flatnonzero(np.linalg.norm(mesh.positions[:n_top, [0, 2]], axis=1) < 0.3)
    b_sss = np.einsum("vck,kc->vc", sss[centre], L)
    b_dif = diffuse[centre, 0] @ L
    # With this light the top faces see only the dim upper hemisphere: subsurface brings the bright underside through.
    assert np.all(b_sss.mean(1) > 1.5 * b_dif.mean(1))


def test_linear_in_the_light():
    mesh, _ = slab(n=6)
    t = bake_subsurface(mesh, Dipole.preset("skin1"), 10.0, BakeOptions(mode="subsurface", order=2, rays=32)).transfer
    rng = np.random.default_rng(3)
    L1, L2 = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))

    def B(L):
        return np.einsum("vck,kc->vc", t, L)

    assert np.allclose(B(2 * L1 - 0.5 * L2), 2 * B(L1) - 0.5 * B(L2), atol=1e-5)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"sigma_a": [-1, 0, 0], "sigma_s_prime": [1, 1, 1]}, "sigma_a"),
        ({"sigma_a": [0.1] * 3, "sigma_s_prime": [0, 1, 1]}, "sigma_s_prime"),
        ({"sigma_a": [0.1] * 3, "sigma_s_prime": [1] * 3, "eta": 0.8}, "eta"),
        ({"sigma_a": [np.nan] * 3, "sigma_s_prime": [1] * 3}, "sigma_a"),
    ],
)
def test_bad_material_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        Dipole.make(**kw)


@pytest.mark.parametrize(
    "args,match",
    [
        (["--sigma-a", "0.1", "--sigma-s-prime", "1", "--eta", "0.9"], "--eta"),
        (["--sigma-a=-0.1", "--sigma-s-prime", "1"], "--sigma-a"),
        ([], "needs --material-preset"),
        (["--material-preset", "jade"], "--material-preset"),
        (["--material-preset", "marble", "--length-scale", "0"], "--length-scale"),
    ],
)
def test_cli_bad_material(tmp_path, capsys, args, match):
    try:
        rc = main(["bake", "assets/meshes/bunny.ply", "--mode", "subsurface", "-o", str(tmp_path / "o.npz"), *args])
    except SystemExit as exc:  # values checked by argparse types
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and match in err[0]
    assert not (tmp_path / "o.npz").exists()


def multipole_reference(r, d, sa, ss, eta, kind, images=4000):
    """Donner & Jensen 2005's multipole R(r) or T(r) for one channel, written out independently: the
    image series summed to ``images`` pairs (no closed form, no rescaling); source at min(1/s_t', d/2)."""
    st = sa + ss
    alpha = ss / st
    s_tr = math.sqrt(3 * sa * st)
    fdr = -1.440 / eta**2 + 0.710 / eta + 0.668 + 0.0636 * eta
    zb = 2 * (1 + fdr) / (1 - fdr) / (3 * st)
    l = min(1 / st, d / 2)
    i = np.arange(-images, images + 1)
    zr = 2 * i * (d + 2 * zb) + l
    zv = 2 * i * (d + 2 * zb) - l - 2 * zb
    if kind == "T":
        zr, zv = d - zr, d - zv
    dr, dv = np.hypot(r, zr), np.hypot(r, zv)
    term = zr * (s_tr * dr + 1) * np.exp(-s_tr * dr) / dr**3 - zv * (s_tr * dv + 1) * np.exp(-s_tr * dv) / dv**3
    return alpha / (4 * math.pi) * float(term.sum())


@pytest.mark.parametrize("thickness", [0.2, 1.0, 3.0])
def test_slab_totals_match_the_image_series(thickness):
    # The closed-form N = infinity totals against quadrature of the independent image series.
    name = "marble"
    ss, sa = PRESETS[name]
    d = Dipole.preset(name)
    R, T = d.slab_totals(np.array([thickness]))
    for c in range(3):
        for kind, got in (("R", R[0, c]), ("T", T[0, c])):
            num = quad(
                lambda r: 2 * math.pi * r * multipole_reference(r, thickness, sa[c], ss[c], 1.3, kind), 0, 80, limit=400
            )[0]
            assert got == pytest.approx(num, rel=2e-3), (kind, c)
    # Energy: reflectance + transmittance within the albedo, and the thick limit is Jensen's dipole.
    assert np.all(R + T <= d.alpha_prime + 1e-12)
    R_inf, T_inf = d.slab_totals(np.array([np.inf]))
    assert np.allclose(R_inf, d.total_reflectance(), rtol=1e-12) and np.all(T_inf == 0)
    no_abs = Dipole.make([0.0] * 3, [2.0] * 3)
    R0, T0 = no_abs.slab_totals(np.array([thickness]))
    assert np.allclose(R0 + T0, 1.0, atol=1e-9)


def lit_slab_transfer(thickness, n, size, scale, lit, name="marble"):
    mesh, n_top = slab(thickness, n, size)
    t = np.zeros((mesh.n_vertices, 1, 1))
    if lit in ("top", "both"):
        t[:n_top] = 1.0
    if lit in ("bottom", "both"):
        t[n_top:] = 1.0
    th = vertex_thickness(mesh)
    out, stats = scatter_transfer(
        mesh.positions, mesh.faces, t, Dipole.preset(name), scale, normals=mesh.normals, thickness=th
    )
    return mesh, n_top, out[:, :, 0], th, stats


@pytest.mark.parametrize("thickness,n,size", [(0.05, 30, 2.0), (0.2, 30, 2.0), (0.05, 12, 2.0)])
def test_thin_slab_under_constant_light_stays_within_the_albedo(thickness, n, size):
    # Jensen's dipole on both faces gave up to 1.12 on such slabs (more light out than in).  Every vertex's
    # response to unit irradiance on both faces is now R_tot + T_tot <= alpha' < 1.
    mesh, n_top, out, th, stats = lit_slab_transfer(thickness, n, size, 10.0, "both")
    d = Dipole.preset("marble")
    # The ray along -n finds the far face (a ray through the rim may slip past the opposite edge).
    assert np.mean(np.isclose(th, thickness, rtol=1e-4)) > 0.9 and np.all(np.isclose(th, thickness) | np.isinf(th))
    assert stats["thin_vertices"] == np.sum(np.isfinite(th))
    assert np.all(out <= d.alpha_prime + 1e-9)
    centre = np.argmin(np.linalg.norm(mesh.positions[:n_top], axis=1))
    R, T = d.slab_totals(np.array([thickness * 10.0]))
    assert np.allclose(out[centre], (R + T)[0], rtol=0.01)


def test_thin_slab_lit_from_one_side_transmits_the_multipole():
    # Light on the bottom face only: the top centre receives the transmission profile integrated over
    # the slab (a 40 mm square, 1 mm thick, 1 mm spacing; quadrature over its inscribed disk of the independent series).
    thickness, size, scale = 0.1, 4.0, 10.0
    mesh, n_top, out, _, _ = lit_slab_transfer(thickness, 40, size, scale, "bottom")
    centre = np.argmin(np.linalg.norm(mesh.positions[:n_top], axis=1))
    ss, sa = PRESETS["marble"]
    d_mm = thickness * scale
    for c in range(3):
        ref = quad(
            lambda r: 2 * math.pi * r * multipole_reference(r, d_mm, sa[c], ss[c], 1.3, "T"),
            0,
            size * scale / 2,
            limit=400,
        )[0]
        assert out[centre, c] == pytest.approx(ref, rel=0.03), c
    # Lit from the top: the same centre reflects R, the bottom centre transmits T.
    _, _, out_top, _, _ = lit_slab_transfer(thickness, 40, size, scale, "top")
    R, T = Dipole.preset("marble").slab_totals(np.array([d_mm]))
    assert np.allclose(out_top[centre], R[0], rtol=0.03)
    assert np.allclose(out_top[n_top + centre], T[0], rtol=0.03)


def test_thick_slab_is_the_semi_infinite_dipole():
    # 200 mm thick, lit on the top: the top centre reflects the dipole's R_d, nothing goes through.
    mesh, n_top, out, th, stats = lit_slab_transfer(2.0, 20, 4.0, 100.0, "top", name="skin1")
    d = Dipole.preset("skin1")
    assert stats["thin_vertices"] == 0 and stats["thin_limit_mm"] < 200
    centre = np.argmin(np.linalg.norm(mesh.positions[:n_top], axis=1))
    assert np.allclose(out[centre], d.total_reflectance(), rtol=0.02)
    assert np.all(out[n_top:] < 1e-6)


def flattened_box():
    import trimesh

    box = trimesh.creation.box(extents=(4.0, 0.1, 4.0)).subdivide_to_size(0.15)
    return finish_mesh("fin", np.asarray(box.vertices), np.asarray(box.faces))


def flattened_sphere():
    from meshes import icosphere

    s = icosphere(3)
    return finish_mesh("lens", s.positions * [2.0, 0.15, 2.0], s.faces)


@pytest.mark.parametrize("make", [flattened_box, flattened_sphere])
def test_closed_mesh_with_a_thin_part_stays_within_the_albedo(make):
    # A flattened box (40 x 1 x 40 mm) and a curved lens (40 x 3 x 40 mm, like an ear) baked end to
    # end: thickness from the ray scene, shadowed light from a constant unit sky.  No vertex exceeds
    # the albedo.  (Jensen's dipole alone gave 1.05 on the box.)
    mesh = make()
    d = Dipole.preset("marble")
    res = bake_subsurface(mesh, d, 10.0, BakeOptions(mode="subsurface", order=1, rays=64, bounces=0))
    B = res.transfer[:, :, 0] * 2 * math.sqrt(math.pi)  # constant unit radiance: L_00 = 2 sqrt(pi)
    assert res.stats["thin_vertices"] > 0.5 * mesh.n_vertices
    assert np.all(B <= d.alpha_prime + 1e-6), B.max(0)
    assert np.all(B.max(0) > 0.5 * d.alpha_prime)  # and light is not lost wholesale
