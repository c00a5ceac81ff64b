"""Glossy PRT (issue 8): transfer matrices, view-dependent shading, CPCA of matrices, GL, CLI.

References are independent of the baker: closed-form identities, Gauss-Legendre
quadrature with brute-force ray-triangle visibility (tests/meshes.py), direct
evaluation of the SH light, and mitsuba 3 (scalar_rgb) path tracing a sphere
with a Python Phong BSDF under the same SH environment written to an EXR.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from meshes import grid_plane, icosphere, ray_triangle_hits
from prtkit import sh
from prtkit.cli import main as cli_main
from prtkit.compress import compress_transfer
from prtkit.compress.matrix import cluster_incident, incident_radiance_compressed, relight_compressed
from prtkit.geometry import finish_mesh
from prtkit.relight import incident_radiance, relight_glossy, view_directions
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions, GlossyMaterial, bake_glossy, hemisphere_matrix, parse_lobe

ROOT = Path(__file__).resolve().parents[2]
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"


def _white(order):
    L = np.zeros((order * order, 3))
    L[0] = math.sqrt(4 * math.pi)  # radiance 1 in every direction
    return L


def _kernel_positive_mass(factors):
    """integral of max(K, 0) over the sphere for the band-limited zonal kernel with Funk-Hecke factors a_l:
    K(t) = sum_l a_l (2l+1)/(4 pi) P_l(t).  For 0 <= V <= 1 and a white light, the glossy term is
    integral V K <= this (= 1 when K >= 0)."""
    x, w = np.polynomial.legendre.leggauss(600)
    p = np.polynomial.legendre.legvander(x, len(factors) - 1)
    k = p @ (np.asarray(factors) * (2 * np.arange(len(factors)) + 1) / (4 * math.pi))
    return 2 * math.pi * float(np.sum(w * np.maximum(k, 0)))


def _plane_with_blocker():
    """A 2x2 plane facing +Y with a 0.8x0.8 square 0.5 above its centre (one mesh, so it self-shadows)."""
    plane = grid_plane(n=4, size=2.0)
    t = np.array([[-0.4, 0.5, -0.4], [0.4, 0.5, -0.4], [0.4, 0.5, 0.4], [-0.4, 0.5, 0.4]])
    v = np.vstack([plane.positions, t])
    o = len(plane.positions)
    f = np.vstack([plane.faces, [[o, o + 1, o + 2], [o, o + 2, o + 3]]])  # faces down (-Y): front toward the plane
    normals = np.vstack([plane.normals, np.tile([0.0, -1.0, 0.0], (4, 1))])
    return finish_mesh("plane+blocker", v, f, normals=normals)


# ----------------------------------------------------------------------------- baking


def test_unshadowed_is_identity_and_convex_shadowed_is_the_hemisphere():
    m = icosphere(2)
    mat = GlossyMaterial()
    un = bake_glossy(m, mat, BakeOptions(mode="unshadowed", order=5)).transfer
    assert un.shape == (m.n_vertices, 1, 25, 25)
    np.testing.assert_array_equal(un, np.broadcast_to(np.eye(25, dtype=np.float32), un.shape))
    # A convex object only blocks itself: the tangent plane.  Global frame: compare with an
    # independent quadrature of y_i y_j over the hemisphere about each normal.
    sd = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=5, rays=1024)).transfer[:, 0]
    ref = hemisphere_matrix(m.normals, 5)
    assert np.abs(sd - ref).max() < 0.01
    np.testing.assert_allclose(sd, np.swapaxes(sd, 1, 2), atol=1e-6)  # symmetric
    # Interreflection on a convex object adds nothing (no front hits).
    ir = bake_glossy(m, mat, BakeOptions(mode="interreflected", order=5, rays=256, bounces=2))
    np.testing.assert_array_equal(ir.transfer, ir.sets["shadowed"])


def test_shadowed_matrix_against_brute_force_quadrature():
    mesh = _plane_with_blocker()
    order = 4
    got = bake_glossy(mesh, GlossyMaterial(), BakeOptions(mode="shadowed", order=order, rays=8192)).transfer[:, 0]
    q = sh.gauss_legendre(64)
    up = q.dirs[:, 1] > 0
    dirs, wts = q.dirs[up], q.weights[up]
    y = sh.eval_basis(dirs, order)
    tris = mesh.positions[mesh.faces]
    for v in (0, 6, 12, 18):  # corner, inner, centre (under the blocker), inner
        o = np.tile(mesh.positions[v] + 1e-6 * mesh.normals[v], (len(dirs), 1))
        vis = ~ray_triangle_hits(o, dirs, tris)
        ref = (y * (wts * vis)[:, None]).T @ y
        assert np.abs(got[v] - ref).max() < 0.01, (v, np.abs(got[v] - ref).max())  # measured <= 0.0034
    assert np.abs(got[12] - hemisphere_matrix(mesh.normals[12:13], order)[0]).max() > 0.2  # the blocker matters


def test_diffuse_part_of_glossy_interreflection_matches_the_diffuse_baker():
    """S = 0: the glossy bake's diffuse shading, D/pi sum A_l (M L)_k y_k(n), must equal the diffuse
    baker's interreflected transfer T . L (independent code paths and sampling patterns)."""
    from prtkit.transfer import bake_diffuse

    mesh = _plane_with_blocker()
    D = 0.8
    mat = GlossyMaterial("phong", 8, D, 0.0)
    g = bake_glossy(mesh, mat, BakeOptions(mode="interreflected", order=4, rays=4096, bounces=2))
    d = bake_diffuse(mesh, BakeOptions(mode="interreflected", order=4, rays=4096, bounces=2), albedo=[D])
    rng = np.random.default_rng(3)
    L = rng.uniform(-0.3, 0.3, (16, 3))
    L[0] = 3.0
    got = relight_glossy(g.transfer, L, mesh.normals, mesh.positions, [0.3, 2, 1], mat)
    ref = d.transfer[:, 0] @ L
    bounce = ref - d.sets["shadowed"][:, 0] @ L
    assert bounce.max() > 0.1  # there is interreflected light to compare
    np.testing.assert_allclose(got, ref, atol=0.015 * ref.max())  # measured 0.7 %


# ----------------------------------------------------------------------------- shading


def test_mirror_like_sphere_reflects_the_environment_in_the_right_direction(rng):
    order = 6
    m = icosphere(2)
    mat = GlossyMaterial("phong", 4000, 0.0, 1.0)
    M = bake_glossy(m, mat, BakeOptions(mode="unshadowed", order=order)).transfer
    L = rng.normal(size=(order * order, 3))
    eye = np.array([0.5, 0.8, 3.0])
    got = relight_glossy(M, L, m.normals, m.positions, eye, mat)
    v = view_directions(m.positions, eye)
    r = 2 * np.einsum("ij,ij->i", m.normals, v)[:, None] * m.normals - v
    want = sh.eval_basis(r, order) @ L
    scale = np.abs(want).max()
    # a_l = 1 - l(l+1)/(2e) + ...: a mirror up to 0.4 % at e = 4000, l = 5.
    assert np.abs(got - want).max() < 0.01 * scale
    # ... and not the light at the normal, the view, or the mirrored-wrong direction.
    for wrong in (m.normals, v, -r, r * [1, -1, 1]):
        assert (
            np.abs(got - sh.eval_basis(wrong / np.linalg.norm(wrong, axis=1, keepdims=True), order) @ L).max()
            > 0.3 * scale
        )


def test_white_environment_energy_is_bounded_by_the_lobe():
    order = 5
    L = _white(order)
    m = icosphere(2)
    eye = [0.2, 0.5, 3.0]
    for e in (1, 8, 64):
        mat = GlossyMaterial("phong", e, 0.3, 0.6)
        spec_only = GlossyMaterial("phong", e, 0.0, 1.0)
        assert mat.lobe_factors(order)[0] == pytest.approx(1.0, abs=1e-12)  # the lobe integrates to 1
        # Unshadowed: exactly D + S (the lobe's normalisation times S, plus D).
        un = bake_glossy(m, mat, BakeOptions(mode="unshadowed", order=order)).transfer
        np.testing.assert_allclose(relight_glossy(un, L, m.normals, m.positions, eye, mat), 0.9, atol=1e-5)
        # Shadowed: V <= 1 gives at most the truncated lobe's positive mass (Gibbs at the horizon;
        # = 1 + 0.1 % for e = 1, a few % for e >= 8 at order 5).
        sd = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=order, rays=512)).transfer
        bound = _kernel_positive_mass(spec_only.lobe_factors(order))
        spec = relight_glossy(sd, L, m.normals, m.positions, eye, spec_only)
        assert spec.max() <= bound + 2e-3, (e, spec.max(), bound)
        assert spec.max() <= 1.0 + 2e-3 or e > 1
    # Concave, interreflected (two bounces), D + S = 0.9: still below the (bounded) white furnace.
    from prtkit.geometry import load_mesh

    bunny = load_mesh(BUNNY)
    mat = GlossyMaterial("phong", 4, 0.4, 0.5)
    ir = bake_glossy(bunny, mat, BakeOptions(mode="interreflected", order=3, rays=16, bounces=2))
    out = relight_glossy(ir.transfer, _white(3), bunny.normals, bunny.positions, [0, 0.1, 0.6], mat)
    bound = 0.4 * _kernel_positive_mass(mat.diffuse_factors(3)) + 0.5 * _kernel_positive_mass(mat.lobe_factors(3))
    assert out.max() <= bound + 0.02 and np.median(out) < 0.9
    assert out.max() > np.median(out)  # bounces and the lobe shape the picture


# ----------------------------------------------------------------------------- mitsuba 3


def _mitsuba_phong():
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    import drjit as dr

    class Phong(mi.BSDF):
        """kd/pi cos + ks (e+1)/(2 pi) max(R.wo, 0)^e on the upper hemisphere (f times cos, as mitsuba's eval)."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.kd, self.ks, self.e = float(props["kd"]), float(props["ks"]), float(props["exponent"])
            self.pd = self.kd / (self.kd + self.ks)
            flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            self.m_flags = flags
            self.m_components = [
                mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide,
                mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide,
            ]

        def _val_pdf(self, wi, wo):
            if wi.z <= 0 or wo.z <= 0:
                return 0.0, 0.0
            lobe = (self.e + 1) / (2 * math.pi) * max(dr.dot(mi.Vector3f(-wi.x, -wi.y, wi.z), wo), 0.0) ** self.e
            return self.kd / math.pi * wo.z + self.ks * lobe, self.pd * wo.z / math.pi + (1 - self.pd) * lobe

        def sample(self, ctx, si, sample1, sample2, active=True):
            bs = mi.BSDFSample3f()
            if si.wi.z <= 0:
                return bs, mi.Color3f(0)
            if sample1 < self.pd:
                wo = mi.warp.square_to_cosine_hemisphere(sample2)
                bs.sampled_type, bs.sampled_component = int(mi.BSDFFlags.DiffuseReflection), 0
            else:
                ca = sample2[0] ** (1.0 / (self.e + 1))
                sa, ph = math.sqrt(max(0.0, 1 - ca * ca)), 2 * math.pi * sample2[1]
                r = mi.Vector3f(-si.wi.x, -si.wi.y, si.wi.z)
                wo = mi.Frame3f(r).to_world(mi.Vector3f(sa * math.cos(ph), sa * math.sin(ph), ca))
                bs.sampled_type, bs.sampled_component = int(mi.BSDFFlags.GlossyReflection), 1
            val, pdf = self._val_pdf(si.wi, wo)
            bs.wo, bs.pdf, bs.eta = wo, pdf, 1.0
            return bs, mi.Color3f(val / pdf if pdf > 0 else 0.0)

        def eval(self, ctx, si, wo, active=True):
            return mi.Color3f(self._val_pdf(si.wi, wo)[0])

        def pdf(self, ctx, si, wo, active=True):
            return self._val_pdf(si.wi, wo)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            v, p = self._val_pdf(si.wi, wo)
            return mi.Color3f(v), p

        def to_string(self):
            return "PrtkitTestPhong"

    mi.register_bsdf("prtkit_test_phong", lambda props: Phong(props))
    return mi


def test_glossy_sphere_against_mitsuba(tmp_path):
    """A unit sphere, Phong (e = 6), D = 0.3, S = 0.7, under an order-3 SH environment (positive) written
    as an equirect EXR in mitsuba's envmap mapping (u = atan2(x, -z)/2pi, v = acos(y)/pi).  mitsuba traces
    camera rays from the eye through 30 vertices (direct lighting, 4000 spp, MIS); prtkit bakes the shadowed
    matrices at order 5 (the sphere's tangent plane is its only occluder) and shades toward the same eye.

    Measured: max |prtkit - mitsuba| 3.2 % of the mean, RMS 1.4 %, mean bias -0.4 % (order-5 truncation of
    lobe and horizon, and the path tracer's noise of ~0.6 % RMS at 4000 spp)."""
    mi = _mitsuba_phong()
    from prtkit.io.images import write_image

    order, e, kd, ks = 5, 6.0, 0.3, 0.7
    rng = np.random.default_rng(7)
    L1 = np.zeros(order * order)
    L1[0], L1[1:9] = 2.0, rng.normal(scale=0.35, size=8)
    h, w = 128, 256
    i, j = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    th, ph = math.pi * (i + 0.5) / h, 2 * math.pi * (j + 0.5) / w
    d = np.stack([np.sin(th) * np.sin(ph), np.cos(th), -np.sin(th) * np.cos(ph)], -1).reshape(-1, 3)
    env = sh.eval_basis(d, order) @ L1
    assert env.min() > 0.1
    write_image(tmp_path / "env.exr", np.repeat(env.reshape(h, w, 1), 3, 2).astype(np.float32))
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
            "sphere": {
                "type": "sphere",
                "radius": 1.0,
                "bsdf": {"type": "prtkit_test_phong", "kd": kd, "ks": ks, "exponent": e},
            },
            "env": {"type": "envmap", "filename": str(tmp_path / "env.exr")},
        }
    )
    integrator = scene.integrator()
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(0)
    # The EXR reproduces the SH light where mitsuba looks it up (bilinear texels).
    for q in np.random.default_rng(1).normal(size=(20, 3)):
        q /= np.linalg.norm(q)
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*(-q))
        assert scene.environment().eval(si)[0] == pytest.approx(sh.eval_basis(q, order) @ L1, abs=0.01)

    m = icosphere(3)  # vertices lie on the analytic unit sphere
    mat = GlossyMaterial("phong", e, kd, ks)
    M = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=order, rays=2048)).transfer
    eye = np.array([0.4, 1.2, 3.0])
    ours = relight_glossy(M, np.repeat(L1[:, None], 3, 1), m.normals, m.positions, eye, mat)
    np.testing.assert_allclose(ours[:, 0], ours[:, 1], rtol=1e-6)
    view = view_directions(m.positions, eye)
    idx = np.flatnonzero(np.einsum("ij,ij->i", view, m.normals) > 0.2)[::6][:30]
    spp = 4000
    ref = []
    for v in idx:
        dd = m.positions[v] - eye
        dd /= np.linalg.norm(dd)
        ray = mi.Ray3f(mi.Point3f(*eye), mi.Vector3f(*dd))
        acc = 0.0
        for _ in range(spp):
            acc += integrator.sample(scene, sampler, ray)[0][0]
            sampler.advance()
        ref.append(acc / spp)
    ref = np.array(ref)
    got = ours[idx, 0]
    rel = np.abs(got - ref) / ref.mean()
    assert rel.max() < 0.05, rel.max()
    assert math.sqrt(np.mean(rel**2)) < 0.02


# ----------------------------------------------------------------------------- CPCA


@pytest.mark.parametrize("bits,channels", [(32, 1), (16, 1), (8, 3)])
def test_relight_from_compressed_matrices_equals_decompress_then_relight(bits, channels):
    mesh = _plane_with_blocker()
    mat = GlossyMaterial("phong", 8, (0.5, 0.3, 0.2), (0.2, 0.4, 0.6))
    t = bake_glossy(mesh, mat, BakeOptions(mode="interreflected", order=4, rays=256, channels=channels)).transfer
    ct = compress_transfer(t, 3, 4, bits=bits)
    assert ct.shape == (channels, 16, 16)
    rng = np.random.default_rng(bits)
    L = rng.normal(size=(16, 3))
    eye = [0.4, 1.5, 2.0]
    want = relight_glossy(ct.decompress(), L, mesh.normals, mesh.positions, eye, mat)
    got = relight_compressed(ct, L, mesh.normals, mesh.positions, eye, mat)
    np.testing.assert_allclose(got, want, atol=1e-5 * np.abs(want).max() + 1e-6)
    np.testing.assert_allclose(
        incident_radiance_compressed(ct, L),
        incident_radiance(ct.decompress(), L),
        atol=1e-5 * np.abs(want).max() + 1e-6,
    )
    mean, basis = cluster_incident(ct, L)
    assert mean.shape == (ct.n_clusters, 3, 16) and basis.shape == (ct.n_clusters, 4, 3, 16)
    with pytest.raises(ValueError, match="matrices"):
        relight_compressed(compress_transfer(t[:, :, 0], 2, 1), L, mesh.normals, mesh.positions, eye, mat)


# ----------------------------------------------------------------------------- GL


def test_gl_vertex_pixels_match_cpu_relight():
    from prtkit.runtimes import gl as render
    from prtkit.runtimes.gl import GlossyPrtMesh

    size = 256
    m = icosphere(3)
    mat = GlossyMaterial("phong", 12, (0.3, 0.4, 0.5), (0.6, 0.5, 0.4))
    rng = np.random.default_rng(5)
    L = rng.uniform(0, 0.5, (25, 3))
    L[0] = 2.0
    for channels in (1, 3):
        T = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=5, rays=128, channels=channels)).transfer
        if channels == 3:
            T = T * np.array([1.0, 0.8, 0.6], np.float32)[None, :, None, None]
        with render.OffscreenRenderer(size, size, samples=1) as r:
            cam = render.orbit_camera(m.positions, size, size, yaw=25.0, pitch=20.0)
            mesh = GlossyPrtMesh(r, m.positions, m.normals, m.faces, T, mat)
            img = r.render(mesh, L, cam, linear=True, background=(0, 0, 0))
            mesh.release()
        ref = relight_glossy(T, L, m.normals, m.positions, cam.eye, mat)
        xy, _, _ = cam.project(m.positions)
        i, j = np.floor(xy[:, 1]).astype(int), np.floor(xy[:, 0]).astype(int)
        facing = np.einsum("ij,ij->i", view_directions(m.positions, cam.eye), m.normals) > 0.4
        got = img[i[facing], j[facing]]
        # The pixel centre is within 0.71 px of the vertex; the highlight's gradient bounds the difference.
        err = np.abs(got - ref[facing])
        assert np.median(err) < 0.003 * ref.max() + 1e-4, np.median(err)
        assert err.max() < 0.05 * ref.max()


def test_glsl_sh_basis_compiles_for_webgl2():
    from prtkit.runtimes import gl as render

    src = render.shader_source("prt_glossy.vert", "es300", {"PRT_CHANNELS": 1, "PRT_QUADS": 7, "PRT_ORDER": 5})
    assert src.count("void prtEvalSH(") == 1 and "#include" not in src


# ----------------------------------------------------------------------------- files and CLI


@pytest.mark.parametrize("suffix", [".npz", ".glb"])
def test_bake_file_round_trip_and_cli(tmp_path, suffix, capsys):
    from prtkit.kinds.registry import load_bake

    out = tmp_path / f"g{suffix}"
    assert (
        cli_main(
            [
                "bake",
                str(BUNNY),
                "-o",
                str(out),
                "--material",
                "glossy",
                "--lobe",
                "blinn:40",
                "--specular",
                "0.6",
                "--diffuse",
                "0.3,0.2,0.1",
                "--order",
                "3",
                "--rays",
                "8",
                "--mode",
                "shadowed",
                "--quiet",
            ]
        )
        == 0
    )
    b = load_bake(out)
    assert b.transfer.shape == (b.n_vertices, 1, 9, 9) and b.order == 3
    mat = b.meta["material"]
    assert mat["lobe"] == "blinn" and mat["phong_exponent"] == 10.0 and mat["diffuse"] == [0.3, 0.2, 0.1]
    res = tmp_path / "r.npz"
    assert (
        cli_main(
            [
                "relight",
                str(out),
                "--light",
                str(hdri_dir() / "lebombo_512.exr"),
                "--view",
                "0,0.1,0.5",
                "-o",
                str(res),
            ]
        )
        == 0
    )
    rad = np.load(res)["radiance"]
    want = relight_glossy(b.transfer, _light(3), b.normals, b.positions, [0, 0.1, 0.5], GlossyMaterial.from_meta(mat))
    np.testing.assert_allclose(rad, want, rtol=1e-4, atol=1e-5)


def _light(order):
    from prtkit.kinds.sh.relight import resolve_light

    return resolve_light(hdri_dir() / "lebombo_512.exr", order)


def test_lobe_factors():
    for e in (3, 65, 300):
        np.testing.assert_allclose(GlossyMaterial("phong", e).lobe_factors(6), sh.phong(6, e), atol=1e-10)
    np.testing.assert_allclose(GlossyMaterial("blinn", 40).lobe_factors(5), sh.phong(5, 10), atol=1e-12)
    mirror = GlossyMaterial("phong", 1e6).lobe_factors(6)  # fast (no e/2-node rule), and a delta: a_l -> 1
    np.testing.assert_allclose(mirror, 1.0, atol=1e-4)


def test_parse_lobe():
    assert parse_lobe("phong:32") == ("phong", 32.0) and parse_lobe("Blinn:7.5") == ("blinn", 7.5)
    for bad in ("phong", "phong:", "phong:-1", "ward:3", "phong:nan", "phong:1e9", "phong:inf", ""):
        with pytest.raises(ValueError, match="^lobe: expected phong:EXPONENT"):
            parse_lobe(bad)


@pytest.fixture(scope="module")
def small_glossy(tmp_path_factory):
    p = tmp_path_factory.mktemp("g") / "g.npz"
    assert (
        cli_main(["bake", str(BUNNY), "-o", str(p), "--material", "glossy", "--order", "3", "--rays", "4", "--quiet"])
        == 0
    )
    return p


@pytest.mark.parametrize(
    "argv,message",
    [
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--lobe", "phong"], "--lobe: expected"),
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--lobe", "gauss:3"], "--lobe: expected"),
        (
            ["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--order", "2"],
            "--order: a glossy bake needs 3..10",
        ),
        (
            ["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--order", "11"],
            "--order: must be 1..10",
        ),
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--specular", "1.5"], "--specular"),
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--lobe", "phong:8"], "--lobe applies to --material glossy"),
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--mode", "subsurface"], "mode: a glossy bake"),
        (["bake", "{bunny}", "-o", "{t}/o.npz", "--material", "glossy", "--albedo", "0.5"], "--albedo"),
        (["relight", "{g}", "--light", "{hdri}", "-o", "{t}/o.npz"], "--view: a glossy bake is view-dependent"),
        (["relight", "{g}", "--light", "{hdri}", "--view", "1,2", "-o", "{t}/o.npz"], "--view"),
    ],
)
def test_cli_bad_input_one_line(argv, message, small_glossy, tmp_path, capsys):
    hdri = hdri_dir() / "lebombo_512.exr"
    args = [a.format(bunny=BUNNY, t=tmp_path, g=small_glossy, hdri=hdri) for a in argv]
    try:
        rc = cli_main(args)
    except SystemExit as exc:  # argparse type errors
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert message in err[-1]
    assert not (tmp_path / "o.npz").exists()


def test_cli_render_glossy(small_glossy, tmp_path):
    out = tmp_path / "g.png"
    assert (
        cli_main(
            [
                "render",
                str(small_glossy),
                "--light",
                str(hdri_dir() / "lebombo_512.exr"),
                "--size",
                "64",
                "--samples",
                "1",
                "-q",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    from prtkit.io.images import read_image

    img = read_image(out).pixels
    assert img.shape[:2] == (64, 64) and img.std() > 0.01
