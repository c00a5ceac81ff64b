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


def thin_slab():
    return slab(0.05, 30, 2.0)[0]


@pytest.mark.parametrize("make", [flattened_box, flattened_sphere, thin_slab])
def test_closed_mesh_with_a_thin_part_stays_within_the_albedo(make):
    # A flattened box (40 x 1 x 40 mm), a curved lens (40 x 3 x 40 mm, like an ear) and a 0.5 mm slab baked
    # end to end: thickness from the ray scene, shadowed light from a constant unit sky.  No vertex exceeds
    # the albedo, nor (with Fresnel and single scattering) the albedo times what got in, alpha' (1 - F_dr,ext).
    # (Jensen's dipole alone gave 1.05 on the box; the multipole and cap 0.992; with Fresnel and S^(1) 0.862.)
    from prtkit.transfer.fresnel import diffuse_fresnel_reflectance

    mesh = make()
    d = Dipole.preset("marble")
    bound = d.alpha_prime * (1 - diffuse_fresnel_reflectance(d.eta))
    opt = BakeOptions(mode="subsurface", order=1, rays=64, bounces=0)
    res = bake_subsurface(mesh, d, 10.0, opt)
    B = constant_sky(res)
    assert res.stats["thin_vertices"] > 0.5 * mesh.n_vertices
    assert np.all(B <= bound + 1e-6), B.max(0)
    assert np.all(B.max(0) > 0.5 * bound)  # and light is not lost wholesale
    plain = constant_sky(bake_subsurface(mesh, d, 10.0, opt, fresnel=False, single_scattering=False))
    assert np.all(plain <= d.alpha_prime + 1e-6), plain.max(0)


# -- Fresnel transmittance and single scattering (Jensen et al. 2001: S = S_d + S^(1)) ---------------


def fresnel_t_reference(eta, cos_i):
    """Exact unpolarised dielectric transmittance from outside, the sine/tangent form of Fresnel's equations."""
    ti = math.acos(cos_i)
    if ti == 0:
        return 1 - ((eta - 1) / (eta + 1)) ** 2
    tt = math.asin(math.sin(ti) / eta)
    rs = math.sin(ti - tt) ** 2 / math.sin(ti + tt) ** 2
    rp = math.tan(ti - tt) ** 2 / math.tan(ti + tt) ** 2
    return 1 - (rs + rp) / 2


def test_fresnel_transmittance_and_its_hemispherical_mean():
    from prtkit.transfer.fresnel import diffuse_fresnel_reflectance, fresnel_transmittance

    for eta in (1.3, 1.5):
        for c in (1.0, 0.9, 0.5, 0.2, 0.05):
            assert fresnel_transmittance(eta, c) == pytest.approx(fresnel_t_reference(eta, c), abs=1e-12)
        assert fresnel_transmittance(eta, 0.0) == 0.0
        f_ext = 1 - 2 * quad(lambda m: fresnel_t_reference(eta, m) * m, 1e-12, 1)[0]
        assert diffuse_fresnel_reflectance(eta) == pytest.approx(f_ext, abs=1e-9)
        # From inside: total internal reflection beyond the critical angle, F_t(inside) = F_t(outside) by
        # reciprocity, so F_dr,int = 1 - (1 - F_dr,ext)/eta^2; the dipole's A uses the Egan-Hilgeman fit of it.
        mc = math.sqrt(1 - 1 / eta**2)
        t_in = quad(lambda m: fresnel_t_reference(eta, math.sqrt(1 - eta**2 * (1 - m * m))) * m, mc, 1)[0]
        assert 1 - 2 * t_in == pytest.approx(1 - (1 - f_ext) / eta**2, abs=1e-7)
        assert Dipole.make([0.1] * 3, [1.0] * 3, eta).fdr == pytest.approx(1 - 2 * t_in, rel=3e-3)


def single_scatter_reference(alpha, eta, sigma_t=1.0):
    """Single-scattering share of a flat semi-infinite medium under constant unit radiance, by quadrature
    of Jensen 2001's L^(1) (isotropic phase): along the refracted exit ray at path length s (depth s mu_o'),
    light refracted in from every inside direction mu_i' (radiance eta^2 F_t L) attenuated over
    s mu_o'/mu_i', scattered with sigma_s p, attenuated e^{-sigma_t s}, leaving with F_t/eta^2."""
    from scipy.integrate import tplquad

    mc = math.sqrt(1 - 1 / eta**2)
    sigma_s = alpha * sigma_t

    def f(s, mi, mo):  # integrand over s (inner), inside mu_i', outside mu_o
        mo_in = math.sqrt(1 - (1 - mo * mo) / eta**2)
        ft_i = fresnel_t_reference(eta, math.sqrt(max(0.0, 1 - eta**2 * (1 - mi * mi))))
        inside = 2 * math.pi * eta**2 * ft_i * math.exp(-sigma_t * s * mo_in / mi) / (4 * math.pi)
        lo = fresnel_t_reference(eta, mo) / eta**2 * sigma_s * math.exp(-sigma_t * s) * inside
        return 2 * math.pi * lo * mo

    flux = tplquad(f, 1e-9, 1, lambda mo: mc, lambda mo: 1, lambda mo, mi: 0, lambda mo, mi: 40, epsrel=1e-7)[0]
    return flux / math.pi  # over the incident flux pi


def test_single_scattering_total_against_quadrature_of_the_bssrdf():
    from prtkit.transfer.fresnel import single_scatter_albedo, single_scatter_total

    got = single_scatter_total([0.999, 0.3], 1.3)
    assert got[0] == pytest.approx(single_scatter_reference(0.999, 1.3), rel=1e-4)  # 0.0781
    assert got[1] == pytest.approx(got[0] * 0.3 / 0.999, rel=1e-12)  # linear in the albedo
    # eta = 1 + tiny: Hanrahan & Krueger's closed form (alpha/2)(1 - mu ln(1 + 1/mu)) per incident cosine.
    for mu in (0.2, 0.7, 1.0):
        hk = 0.5 * (1 - mu * math.log(1 + 1 / mu))
        assert single_scatter_albedo([1.0], 1 + 1e-9, mu)[0] == pytest.approx(hk, rel=1e-6)


def constant_sky(res):
    return res.transfer[:, :, 0] * 2 * math.sqrt(math.pi)  # constant unit radiance: L_00 = 2 sqrt(pi)


def test_thick_slab_total_is_fresnel_weighted_dipole_plus_single_scattering():
    # 400 x 400 x 200 mm marble under a constant sky: the top centre returns k_d (1 - F_dr,ext)^2 R_d + R_1
    # (entry F_t per ray, the exit factor's hemispherical mean), within 1% (cut-off, rays); the dipole alone
    # gave R_d.  Measured: R_d 0.8665 -> 0.7641 (red), total kept under alpha' (1 - F_dr,ext) = 0.938.
    from prtkit.transfer.fresnel import diffuse_fresnel_reflectance, single_scatter_total

    mesh, n_top = slab(2.0, 20, 4.0)
    d = Dipole.preset("marble")
    c = np.argmin(np.linalg.norm(mesh.positions[:n_top], axis=1))
    opt = BakeOptions(mode="subsurface", order=1, rays=256, bounces=0)
    ext = 1 - diffuse_fresnel_reflectance(1.3)
    r1 = single_scatter_total(d.alpha_prime, 1.3)
    k = 1 - r1 / (ext**2 * d.total_reflectance())
    full = bake_subsurface(mesh, d, 100.0, opt)
    assert np.allclose(constant_sky(full)[c], k * ext**2 * d.total_reflectance() + r1, rtol=0.01)
    assert np.allclose(full.stats["single_total"], r1) and np.allclose(full.stats["diffusion_scale"], k)
    # The single-scattering channels alone: R_1, local to the vertex.
    assert np.allclose(full.sets["single"][c, :, 0] * 2 * math.sqrt(math.pi), r1, rtol=0.01)
    fres = bake_subsurface(mesh, d, 100.0, opt, single_scattering=False)
    assert np.allclose(constant_sky(fres)[c], ext**2 * d.total_reflectance(), rtol=0.01)
    plain = bake_subsurface(mesh, d, 100.0, opt, fresnel=False, single_scattering=False)
    assert np.allclose(constant_sky(plain)[c], d.total_reflectance(), rtol=0.01)
    assert np.all(constant_sky(full)[c] <= d.alpha_prime * ext)


@pytest.mark.parametrize("name", ["marble", "ketchup", "skin1"])
def test_energy_split_respects_the_albedo_bound(name):
    from prtkit.transfer.fresnel import energy_split

    d = Dipole.preset(name)
    s = energy_split(d)
    assert np.all(s["total"] <= d.alpha_prime * s["exit"] + 1e-12)
    assert np.all((s["diffusion_scale"] >= 0) & (s["diffusion_scale"] <= 1))


def test_ray_weight_of_the_shadowed_pass():
    # None is the plain bake; a weight of ones is the same; K columns are K weighted bakes in one trace.
    mesh, _ = slab(n=6)
    opt = BakeOptions(mode="shadowed", order=2, rays=64)
    plain = bake_diffuse(mesh, opt).transfer
    assert np.allclose(bake_diffuse(mesh, opt, ray_weight=np.ones_like).transfer, plain, atol=1e-6)
    two = bake_diffuse(mesh, opt, ray_weight=lambda c: np.stack([c, c * c], 1)).transfer
    assert two.shape == (mesh.n_vertices, 2, 4)
    assert np.allclose(two[:, 1:], bake_diffuse(mesh, opt, ray_weight=lambda c: c * c).transfer, atol=1e-6)
    # With weight cos the constant-sky response is 2/3 (cosine-weighted mean of cos) on an unoccluded face.
    assert np.allclose(two[:, 0, 0].max() * 2 * math.sqrt(math.pi), 2 / 3, rtol=0.02)
    with pytest.raises(ValueError, match="ray_weight"):
        bake_diffuse(mesh, BakeOptions(mode="interreflected", order=2, rays=8), ray_weight=np.ones_like)
