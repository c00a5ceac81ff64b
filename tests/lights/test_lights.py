"""prtkit.lights and `prtkit light`, against references built independently in this file.

References: pixel directions from the formulas of docs/environment-maps.md
written out here (equirect angles, the OpenGL cube-face table with three.js's
x flip), Funk-Hecke factors by Gauss-Legendre quadrature, cone and
hemisphere coefficients by quadrature of their indicator functions, and map
rotation by resampling the image.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from prtkit import lights as L
from prtkit import sh
from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.lights.envmap import cross_to_faces, faces_to_cross
from prtkit.resources import hdri_dir

ROOT = Path(__file__).resolve().parents[2]
HDRI = hdri_dir()
RNG = np.random.default_rng(2024)


# ----------------------------------------------------------- reference helpers


def ref_equirect_dirs(h):
    w = 2 * h
    theta = math.pi * (np.arange(h) + 0.5) / h
    alpha = 2 * math.pi * ((np.arange(w) + 0.5) / w - 0.5)
    t, a = np.meshgrid(theta, alpha, indexing="ij")
    return np.stack([np.sin(t) * np.cos(a), np.cos(t), np.sin(t) * np.sin(a)], -1)


def ref_cube_dirs(s):
    """OpenGL cube table (sc, tc, ma per face) inverted, then glTF d = (-gx, gy, gz)."""
    c = (np.arange(s) + 0.5) / s * 2 - 1
    a, b = np.meshgrid(c, c, indexing="xy")
    one = np.ones_like(a)
    gl = [(one, -b, -a), (-one, -b, a), (a, one, b), (a, -one, -b), (a, -b, one), (-a, -b, -one)]
    out = []
    for gx, gy, gz in gl:
        d = np.stack([-gx, gy, gz], -1)
        out.append(d / np.linalg.norm(d, axis=-1, keepdims=True))
    return np.stack(out)


def ref_funk_hecke_cosine(order):
    """A_l = 2 pi int_0^1 t P_l(t) dt by Gauss-Legendre (exact for these polynomials)."""
    x, w = np.polynomial.legendre.leggauss(64)
    t, w = 0.5 * (x + 1), 0.5 * w
    return np.array([2 * math.pi * np.sum(w * t * np.polynomial.legendre.Legendre.basis(l)(t)) for l in range(order)])


def ref_irradiance(coeffs, normals):
    order = int(round(math.sqrt(coeffs.shape[0])))
    a = ref_funk_hecke_cosine(order)
    scale = a[sh.bands(order)]
    return sh.eval_basis(normals, order) @ (coeffs * scale[:, None])


def frame(axis):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 0, 1.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u), axis


def cap_quadrature(axis, cos_lo, cos_hi, order, n=96):
    """Project the indicator of {cos_lo <= w.axis <= cos_hi} by Gauss-Legendre x uniform azimuth."""
    x, w = np.polynomial.legendre.leggauss(n)
    t = 0.5 * (cos_hi - cos_lo) * x + 0.5 * (cos_hi + cos_lo)
    w = w * 0.5 * (cos_hi - cos_lo)
    nphi = 2 * order + 8
    phi = (np.arange(nphi) + 0.5) * 2 * math.pi / nphi
    u, v, a = frame(axis)
    tt, pp = np.meshgrid(t, phi, indexing="ij")
    st = np.sqrt(1 - tt**2)
    d = (st * np.cos(pp))[..., None] * u + (st * np.sin(pp))[..., None] * v + tt[..., None] * a
    ww = np.repeat(w, nphi) * (2 * math.pi / nphi)
    return sh.project(np.ones(ww.size), d.reshape(-1, 3), ww, order)


def band_limited(order, channels=3):
    c = RNG.normal(size=(order * order, channels))
    c[0] += 6.0  # keep it mostly positive, like radiance (not required)
    return c


def write_exr(path, rgb):
    with OpenEXR.File(
        {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
        {"RGB": np.ascontiguousarray(rgb, np.float32)},
    ) as f:
        f.write(str(path))


# --------------------------------------------------------------- mappings


def test_equirect_directions_match_doc_and_three_js():
    d = L.equirect_directions(64)
    np.testing.assert_allclose(d, ref_equirect_dirs(64), atol=1e-12)
    # three.js equirectUv: u = atan(z, x)/2pi + 0.5, v_up = asin(y)/pi + 0.5 (v_up = 1 at the top row).
    u = np.arctan2(d[..., 2], d[..., 0]) / (2 * math.pi) + 0.5
    v_up = np.arcsin(d[..., 1]) / math.pi + 0.5
    np.testing.assert_allclose(u, ((np.arange(128) + 0.5) / 128)[None, :].repeat(64, 0), atol=1e-12)
    np.testing.assert_allclose(1 - v_up, ((np.arange(64) + 0.5) / 64)[:, None].repeat(128, 1), atol=1e-12)
    # centre column looks along +X; three quarters across, +Z.
    assert np.allclose(
        L.equirect_directions(2, 4)[0:2, 2].mean(0) / np.linalg.norm(L.equirect_directions(2, 4)[0:2, 2].mean(0)),
        [math.cos(math.pi / 4), 0, math.sin(math.pi / 4)],
    )


def test_cube_directions_match_gl_table_and_round_trip():
    s = 16
    d = L.cube_directions(s)
    np.testing.assert_allclose(d, ref_cube_dirs(s), atol=1e-12)
    f, u, v = L.direction_to_cube(d)
    assert np.all(f == np.arange(6)[:, None, None])
    grid = (np.arange(s) + 0.5) / s
    np.testing.assert_allclose(u, np.broadcast_to(grid[None, None, :], u.shape), atol=1e-12)
    np.testing.assert_allclose(v, np.broadcast_to(grid[None, :, None], v.shape), atol=1e-12)
    # three.js CubeTexture convention: the "px" image lies toward glTF -X.
    assert d[0, s // 2, s // 2, 0] < -0.99 and d[4, s // 2, s // 2, 2] > 0.99


@pytest.mark.parametrize("kind", ["cross-h", "cross-v"])
def test_cross_layout_seams_are_continuous(kind):
    s = 32
    cross = faces_to_cross(L.cube_directions(s), kind, fill=np.nan)
    step = 2.5 * (2.0 / s)  # a texel at a face centre spans 2/s radians; allow edges
    for a, b in ((cross[:, :-1], cross[:, 1:]), (cross[:-1], cross[1:])):
        ok = np.isfinite(a[..., 0]) & np.isfinite(b[..., 0])
        ang = np.arccos(np.clip(np.sum(a * b, -1)[ok], -1, 1))
        assert ang.max() < step
    np.testing.assert_array_equal(cross_to_faces(cross, kind), L.cube_directions(s))


def test_solid_angles_are_exact():
    assert L.equirect_row_solid_angles(100).sum() * 200 == pytest.approx(4 * math.pi, rel=1e-13)
    assert L.cube_texel_solid_angles(37).sum() * 6 == pytest.approx(4 * math.pi, rel=1e-13)
    # One texel, against 2D quadrature of dA / (1 + x^2 + y^2)^(3/2) on the face plane.
    s = 8
    x, w = np.polynomial.legendre.leggauss(40)
    lo, hi = -1 + 2 * 5 / s, -1 + 2 * 6 / s
    lo2, hi2 = -1 + 2 * 2 / s, -1 + 2 * 3 / s
    px, py = 0.5 * (hi - lo) * x + 0.5 * (hi + lo), 0.5 * (hi2 - lo2) * x + 0.5 * (hi2 + lo2)
    gx, gy = np.meshgrid(px, py, indexing="xy")
    ref = np.sum(np.outer(w, w) * 0.25 * (hi - lo) * (hi2 - lo2) / (1 + gx**2 + gy**2) ** 1.5)
    assert L.cube_texel_solid_angles(s)[2, 5] == pytest.approx(ref, rel=1e-12)
    # Equirect rows against the band-area formula, and not uniform.
    w_rows = L.equirect_row_solid_angles(8)
    assert w_rows[0] < w_rows[3] and w_rows[0] == pytest.approx((1 - math.cos(math.pi / 8)) * 2 * math.pi / 16)


# ------------------------------------------------------------- projection


@pytest.mark.parametrize("order", [1, 3, 6, 10])
def test_band_limited_equirect_projects_back(order):
    c = band_limited(order)
    h = 192
    img = sh.reconstruct(c, ref_equirect_dirs(h).reshape(-1, 3)).reshape(h, 2 * h, 3)
    got = L.project_environment(img, order)
    np.testing.assert_allclose(got, c, atol=2e-3 * np.abs(c).max())


@pytest.mark.parametrize("order", [1, 4, 8])
def test_band_limited_cubemap_projects_back(order):
    c = band_limited(order)
    s = 96
    faces = sh.reconstruct(c, ref_cube_dirs(s).reshape(-1, 3)).reshape(6, s, s, 3)
    got = L.project_environment(faces, order)
    np.testing.assert_allclose(got, c, atol=2e-3 * np.abs(c).max())


def test_separable_projection_equals_direct_quadrature():
    img = RNG.random((24, 48, 3))
    w = np.repeat(
        (np.cos(math.pi * np.arange(24) / 24) - np.cos(math.pi * np.arange(1, 25) / 24)) * 2 * math.pi / 48, 48
    )
    ref = sh.project(img.reshape(-1, 3), ref_equirect_dirs(24).reshape(-1, 3), w, 7)
    np.testing.assert_allclose(L.project_equirect(img, 7), ref, rtol=1e-12, atol=1e-12)


def test_white_furnace():
    n = sh.fibonacci(50).dirs
    for env in (np.full((64, 128, 3), 0.7), np.full((6, 32, 32, 3), 0.7)):
        c = L.project_environment(env, 5)
        # Exact solid angles make c_0 exact; the point-sampled higher bands are
        # zero only up to the midpoint rule's O(1/H^2) error.
        np.testing.assert_allclose(c[0], 0.7 * 2 * math.sqrt(math.pi), rtol=1e-13)
        np.testing.assert_allclose(ref_irradiance(c, n), math.pi * 0.7, rtol=2e-4)
        np.testing.assert_allclose(L.diffuse_exit_radiance(c, n), 0.7, rtol=2e-4)
    np.testing.assert_allclose(L.diffuse_exit_radiance(L.constant([1, 2, 3], 6), n), [[1, 2, 3]] * 50, rtol=1e-12)


def test_equirect_and_cubemap_of_one_environment_agree():
    env = L.load_environment(HDRI / "venice_sunset_512.exr")
    cube = L.Environment("cube", L.to_cube(env, 192), "resampled")
    a = L.project_environment(env, 4)
    b = L.project_environment(cube, 4)
    # Bilinear resampling blurs the sun; the low bands barely notice.
    np.testing.assert_allclose(b, a, atol=0.03 * np.abs(a[0]).max())
    np.testing.assert_allclose(b[0], a[0], rtol=0.01)


def test_cross_and_face_files_load_like_faces(tmp_path):
    c = band_limited(3)
    c[0] += 30.0  # positive everywhere: the reader clamps negative radiance
    s = 48
    faces = sh.reconstruct(c, ref_cube_dirs(s).reshape(-1, 3)).reshape(6, s, s, 3).astype(np.float32)
    want = L.project_environment(faces, 3)
    for kind in ("cross-h", "cross-v"):
        p = tmp_path / f"{kind}.exr"
        write_exr(p, faces_to_cross(faces, kind))
        env = L.load_environment(p)
        assert env.layout == "cube"
        np.testing.assert_allclose(L.project_environment(env, 3), want, rtol=1e-6, atol=1e-6)
    d = tmp_path / "faces"
    d.mkdir()
    for name, face in zip(L.FACE_NAMES, faces):
        write_exr(d / f"{name}.exr", face)
    np.testing.assert_allclose(L.project_environment(L.load_environment(d), 3), want, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(
        L.project_environment(L.load_environment(str(d / "{face}.exr")), 3), want, rtol=1e-6, atol=1e-6
    )


def test_bundled_hdris_load_and_project():
    for p in sorted(HDRI.glob("*.exr")):
        env = L.load_environment(p)
        assert env.layout == "equirect" and env.pixels.shape == (256, 512, 3)
        assert env.n_clamped > 0  # DWAB ringing (see assets/hdri/README.md)
        assert L.project_environment(env, 3)[0].min() > 0


# ------------------------------------------------------------------ rotation


def test_rotating_the_map_equals_rotating_the_coefficients():
    r = sh.euler_yxz(35.0, -20.0, 10.0)
    order, h = 4, 128
    c = band_limited(order)
    img = sh.reconstruct(c, ref_equirect_dirs(h).reshape(-1, 3)).reshape(h, 2 * h, 3)
    # L'(w) = L(R^T w): resample the image at R^T w (row vectors: w @ R).
    look = ref_equirect_dirs(h) @ r
    rotated_img = L.sample_equirect(img, look)
    a = L.project_environment(rotated_img, order)
    b = L.rotate_light(L.project_environment(img, order), r)
    np.testing.assert_allclose(a, b, atol=5e-3 * np.abs(c).max())
    np.testing.assert_allclose(L.rotate_light(c, (35.0, -20.0, 10.0)), sh.rotate(c, r), atol=1e-12)


def test_rotating_a_real_map():
    env = L.load_environment(HDRI / "lebombo_512.exr")
    r = sh.euler_yxz(90.0, 30.0, 0.0)
    look = ref_equirect_dirs(256) @ r
    a = L.project_environment(L.sample_equirect(env.pixels, look), 3)
    b = L.rotate_light(L.project_environment(env, 3), r)
    np.testing.assert_allclose(a, b, atol=0.01 * a[0].max())


def test_rotated_directional_light_points_along_r_d():
    d = np.array([0.2, 0.9, -0.4])
    r = sh.euler_yxz(60.0, 15.0, -30.0)
    np.testing.assert_allclose(L.rotate_light(L.directional(d, 1.0, 6), r), L.directional(r @ d, 1.0, 6), atol=1e-12)


def test_window():
    c = band_limited(6)
    w = L.window_light(c, "hanning", 6)
    f = 0.5 * (1 + np.cos(math.pi * np.arange(6) / 6))
    np.testing.assert_allclose(w, c * f[sh.bands(6)][:, None])
    assert L.parse_window("lanczos:4.5") == ("lanczos", 4.5)
    assert L.parse_window("hanning") == ("hanning", None)
    with pytest.raises(ValueError):
        L.parse_window("gauss:3")


# ------------------------------------------------------------------ analytic


@pytest.mark.parametrize("order", list(range(1, 17)))
def test_directional_normalisation_white_diffuse_facing_is_one(order):
    d = np.array([0.3, -0.5, 0.8])
    d /= np.linalg.norm(d)
    c = L.directional(d, [1.0, 2.0, 0.5], order)
    exit_radiance = ref_irradiance(c, d[None])[0] / math.pi
    np.testing.assert_allclose(exit_radiance, [1.0, 2.0, 0.5], rtol=1e-10)
    # and it is the projection of a delta, Y(d), times a scalar
    np.testing.assert_allclose(c[:, 0] / c[0, 0], sh.eval_basis(d, order) / sh.eval_basis(d, order)[0])


def test_directional_matches_d3dx_cosine_weight_integral():
    # D3DX: coeffs = Y(d) * pi / CosWtInt(order), CosWtInt = 0.75, 17/16, 17/16, 31/32, 31/32 for 2..6.
    d = np.array([0.0, 0.0, 1.0])
    for order, cw in zip(range(2, 7), (0.75, 1.0625, 1.0625, 0.96875, 0.96875)):
        np.testing.assert_allclose(
            L.directional(d, 1.0, order)[:, 0], sh.eval_basis(d, order) * math.pi / cw, rtol=1e-12
        )


@pytest.mark.parametrize("half_angle", [5.0, 30.0, 90.0, 135.0, 180.0])
def test_cone_closed_form_matches_quadrature(half_angle):
    axis = np.array([-0.4, 0.3, 0.85])
    order = 12
    ref = cap_quadrature(axis, math.cos(math.radians(half_angle)), 1.0, order)
    got = L.cone(axis, half_angle, [2.0, 1.0, 0.5], order)
    np.testing.assert_allclose(got[:, 0], 2.0 * ref, atol=1e-10)
    np.testing.assert_allclose(got[:, 2], 0.5 * ref, atol=1e-10)


def test_sphere_light_normalised_and_tends_to_directional():
    d = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    for order in (2, 3, 5, 9):
        s = L.sphere_light(d, 20.0, 3.0, order)
        assert ref_irradiance(s, d[None])[0, 0] / math.pi == pytest.approx(3.0, rel=1e-10)
        np.testing.assert_allclose(L.sphere_light(d, 0.01, 1.0, order), L.directional(d, 1.0, order), rtol=1e-6)


def test_hemisphere_matches_quadrature():
    order = 9
    upper = cap_quadrature([0, 1, 0], 0.0, 1.0, order)
    lower = cap_quadrature([0, 1, 0], -1.0, 0.0, order)
    got = L.hemisphere([1.0, 0.5, 2.0], [0.2, 0.1, 0.0], order)
    np.testing.assert_allclose(got, np.outer(upper, [1.0, 0.5, 2.0]) + np.outer(lower, [0.2, 0.1, 0.0]), atol=1e-10)
    # A surface facing up sees exactly the sky (odd A_l vanish where the hemisphere is non-zero).
    np.testing.assert_allclose(L.diffuse_exit_radiance(got, [[0, 1.0, 0]]), [[1.0, 0.5, 2.0]], rtol=1e-10)


def test_analytic_argument_errors():
    with pytest.raises(ValueError):
        L.directional([0, 0, 0])
    with pytest.raises(ValueError):
        L.cone([0, 1, 0], 0.0)
    with pytest.raises(ValueError):
        L.directional([0, 1, 0], 1.0, 17)
    with pytest.raises(ValueError):
        L.constant([1, 2])


# ------------------------------------------------------------- bad environments


def test_wrong_aspect_ratio(tmp_path):
    p = tmp_path / "odd.exr"
    write_exr(p, np.ones((70, 100, 3)))
    with pytest.raises(InputError, match=r"odd\.exr: image is 100 x 70, which fits no environment layout"):
        L.load_environment(p)
    q = tmp_path / "cross.exr"
    write_exr(q, np.ones((48, 64, 3)))
    with pytest.raises(InputError, match=r"cross\.exr: image is 64 x 48; an equirect map needs"):
        L.load_environment(q, layout="equirect")


def test_faces_of_different_sizes(tmp_path):
    for name in L.FACE_NAMES:
        write_exr(tmp_path / f"{name}.exr", np.ones((16, 16, 3)))
    write_exr(tmp_path / "pz.exr", np.ones((8, 8, 3)))
    with pytest.raises(InputError) as e:
        L.load_environment(tmp_path)
    assert str(e.value).startswith(str(tmp_path / "pz.exr")) and "same size" in str(e.value)
    write_exr(tmp_path / "pz.exr", np.ones((16, 8, 3)))
    with pytest.raises(InputError, match="must be square"):
        L.load_environment(tmp_path)
    (tmp_path / "nz.exr").unlink()
    with pytest.raises(InputError, match="no cube face nz"):
        L.load_environment(tmp_path)


# ------------------------------------------------------------------ JSON


def test_light_json_round_trip_is_exact(tmp_path):
    c = band_limited(5)
    p = tmp_path / "l.json"
    L.save_light(p, c, {"note": "test"})
    doc = json.loads(p.read_text())
    assert doc["order"] == 5 and doc["convention"] == L.CONVENTION and len(doc["coefficients"]) == 25
    np.testing.assert_array_equal(L.load_light(p), c)
    assert [f.name for f in tmp_path.iterdir()] == ["l.json"]  # no temp files left


@pytest.mark.parametrize(
    "mutate,problem",
    [
        (lambda d: d.update(coefficients=d["coefficients"][:-1]), "has 8 coefficient rows but order 3 needs 9"),
        (lambda d: d.update(convention="z-up, Condon-Shortley"), "is not prtkit's"),
        # the short name bakes record: the message gives the whole string the light file needs
        (lambda d: d.update(convention="prtkit-sh-v1"), "expected exactly 'prtkit-sh-v1: real orthonormal"),
        (lambda d: d.pop("convention"), 'missing "convention"'),
        (lambda d: d.update(order=0), '"order" must be'),
        (lambda d: d["coefficients"].__setitem__(2, [1, 2]), "row 2 is not [r, g, b]"),
    ],
)
def test_light_json_errors(tmp_path, mutate, problem):
    p = tmp_path / "bad.json"
    L.save_light(p, band_limited(3))
    doc = json.loads(p.read_text())
    mutate(doc)
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError) as e:
        L.load_light(p)
    msg = str(e.value)
    assert msg.startswith(str(p)) and problem in msg and "\n" not in msg


@pytest.mark.parametrize("token", ["NaN", "Infinity", "1e999"])
def test_light_json_nan(tmp_path, token):
    p = tmp_path / "nan.json"
    L.save_light(p, band_limited(2))
    text = p.read_text()
    p.write_text(text.replace(json.dumps(json.loads(text)["coefficients"][1][1]), token, 1))
    with pytest.raises(InputError) as e:
        L.load_light(p)
    assert str(e.value).startswith(str(p))
    p.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        L.load_light(p)


# ------------------------------------------------------------------ CLI


def test_cli_environment_to_json_and_preview(tmp_path, capsys):
    out, prev = tmp_path / "light.json", tmp_path / "prev.png"
    rc = main(
        [
            "light",
            str(HDRI / "studio_small_03_512.exr"),
            "-o",
            str(out),
            "--order",
            "4",
            "--rotate=-90,10,0",
            "--window",
            "hanning:6",
            "--exposure",
            "1",
            "--preview",
            str(prev),
            "--preview-height",
            "64",
        ]
    )
    assert rc == 0
    env = L.load_environment(HDRI / "studio_small_03_512.exr")
    want = 2.0 * L.window_light(L.rotate_light(L.project_environment(env, 4), (-90, 10, 0)), "hanning", 6)
    np.testing.assert_allclose(L.load_light(out, order=4), want, rtol=1e-12)
    from PIL import Image

    with Image.open(prev) as im:
        assert im.size == (3 * 128, 64 + 20)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["light.json", "prev.png"]


def test_cli_analytic_lights(tmp_path):
    out = tmp_path / "sun.json"
    assert (
        main(
            [
                "light",
                "--sun",
                "0,1,1",
                "--intensity",
                "2",
                "--sky",
                "0.5:0.1",
                "--constant",
                "0.1,0.2,0.3",
                "--order",
                "5",
                "-o",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    want = L.directional([0, 1, 1], 2.0, 5) + L.hemisphere(0.5, 0.1, 5) + L.constant([0.1, 0.2, 0.3], 5)
    np.testing.assert_allclose(L.load_light(out), want, rtol=1e-12)


def _bad_tree(tmp_path):
    trunc = tmp_path / "cut.exr"
    full = (HDRI / "lebombo_512.exr").read_bytes()
    trunc.write_bytes(full[: len(full) // 3])
    odd = tmp_path / "odd.exr"
    write_exr(odd, np.ones((30, 50, 3)))
    nan = tmp_path / "nan.exr"
    a = np.ones((8, 16, 3))
    a[3, 4] = np.nan
    write_exr(nan, a)
    return trunc, odd, nan


@pytest.mark.parametrize(
    "case", ["truncated", "aspect", "nan", "missing", "order", "nothing", "window", "sun", "intensity", "outdir"]
)
def test_cli_errors_one_line_exit_2_no_output(tmp_path, capfd, case):
    trunc, odd, nan = _bad_tree(tmp_path)
    out = tmp_path / "out" / "l.json"
    out.parent.mkdir()
    args = {
        "truncated": ([str(trunc)], str(trunc)),
        "aspect": ([str(odd)], "fits no environment layout"),
        "nan": ([str(nan)], "NaN or Inf"),
        "missing": ([str(tmp_path / "nope.hdr")], "no such file"),
        "order": ([str(HDRI / "lebombo_512.exr"), "--order", "17"], "--order"),
        "nothing": ([], "no light given"),
        "window": ([str(HDRI / "lebombo_512.exr"), "--window", "box:3"], "--window"),
        "sun": (["--sun", "1,0"], "--sun"),
        "intensity": (["--constant", "1", "--intensity", "3"], "--intensity"),
        "outdir": (["--constant", "1", "-o", str(tmp_path / "no" / "dir.json")], "does not exist"),
    }[case]
    argv = ["light", *args[0]]
    if case != "outdir":
        argv += ["-o", str(out), "--preview", str(tmp_path / "out" / "p.png")]
    capfd.readouterr()
    assert main(argv) == 2
    o, e = capfd.readouterr()
    assert o == ""
    assert e.count("\n") == 1 and e.startswith("prtkit: error: ") and args[1] in e
    assert list(out.parent.iterdir()) == []
