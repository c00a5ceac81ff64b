"""Offscreen rendering (prtkit.runtimes.gl.gl, prtkit render) against independent references.

* Pixels on visible vertices must show the CPU relight colour
  (prtkit.runtimes.gl.relight, numpy) after the same tone map; vertices are
  projected with numpy from the Camera's matrices.
* The environment background must equal sample_equirect (numpy) along
  camera rays built from the look-at basis (not from the matrices the
  shader inverts).
* CLI input errors: exit 2, one stderr line, no output file.

All GL work runs headless on EGL (Mesa llvmpipe here), 128x128 or smaller.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from prtkit.cli import main as cli_main
from prtkit.cli._args import parse_camera, parse_size
from prtkit.lights import sample_equirect, save_light
from prtkit.lights.ops import rotation_from
from prtkit.relight import relight
from prtkit.resources import hdri_dir
from prtkit.runtimes import gl as render
from render_checks import visible_vertices

ROOT = Path(__file__).resolve().parents[2]
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
HDRI = sorted(hdri_dir().glob("*.exr"))
SIZE = 128


@pytest.fixture(scope="module")
def renderer():
    # MSAA off: a pixel then shows the surface at its centre, which the vertex test needs.
    with render.OffscreenRenderer(SIZE, SIZE, samples=1) as r:
        yield r


def _icosphere(subdivisions=3):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def _affine_transfer(positions, channels, order, rng):
    """Transfer T[v, c, k] = a[c, k] + g[c, k] . p_v: it varies strongly per vertex, channel and
    coefficient (so any layout slip shows), yet the exit radiance is affine in position, so the
    rasteriser's interpolation reproduces it exactly and a pixel next to a vertex differs from the
    vertex only by the (small) gradient times the sub-pixel offset."""
    n2 = order * order
    a = rng.uniform(0.2, 1.0, size=(channels, n2))
    g = rng.uniform(-0.35, 0.35, size=(channels, n2, 3))
    return (a[None] + np.einsum("ckx,vx->vck", g, positions)).astype(np.float32)


def _light_for(transfer, rng, mean=0.35):
    n2 = transfer.shape[2]
    L = rng.uniform(0.0, 1.0, size=(n2, 3))
    return L * (mean / relight(transfer, L).mean(0))


# ------------------------------------------------------------------------------ pure functions


def test_tone_map_is_exposure_clamp_srgb():
    # Hand values of the IEC 61966-2-1 curve: srgb(0.5) = 0.7354 -> 188; 0.18 -> 0.4614 -> 118.
    r = np.array([[0.0, 0.5, 0.18], [2.0, -1.0, 0.25]])
    np.testing.assert_array_equal(render.tone_map(r), [[0, 188, 118], [255, 0, 137]])
    np.testing.assert_array_equal(render.tone_map(r, exposure=1.0)[0], [0, 255, 162])  # 0.36 -> 0.6343 -> 161.7


def test_parse_size_and_camera():
    assert parse_size("640x480") == (640, 480)
    assert parse_size("256") == (256, 256)
    for bad in ("", "0x10", "10x", "axb", "100000x5", "64x64x3", "-5x5"):
        with pytest.raises(ValueError, match="--size"):
            parse_size(bad)
    assert parse_camera("auto") == (render.AUTO_YAW, render.AUTO_PITCH, None)
    assert parse_camera("30,-10,2.5") == (30.0, -10.0, 2.5)
    for bad in ("x", "1", "1,2,3,4", "0,90,1", "0,0,0", "0,0,-1"):
        with pytest.raises(ValueError, match="--camera"):
            parse_camera(bad)


def test_orbit_camera_geometry():
    pos, _ = _icosphere(1)
    pos = pos * 2.0 + [1.0, -3.0, 0.5]  # centre (1,-3,0.5), radius 2
    cam = render.orbit_camera(pos, 200, 100, yaw=90.0, pitch=0.0, dist=4.0)
    # yaw 90 from +Z is +X (a right-handed turn about +Y), distance in bounding radii.
    np.testing.assert_allclose(cam.eye, [1.0 + 8.0, -3.0, 0.5], atol=1e-12)
    xy, z, front = cam.project(np.array([[1.0, -3.0, 0.5], [1.0, -1.0, 0.5], [1.0, -3.0, -1.5]]))
    np.testing.assert_allclose(xy[0], [100.0, 50.0], atol=1e-9)
    assert xy[1, 1] < 50.0  # +Y is up on screen (rows count downward)
    assert xy[2, 0] > 100.0  # looking toward -X with +Y up, -Z is on the right
    assert front.all() and np.all((z > 0) & (z < 1))
    up = render.orbit_camera(pos, 100, 100, yaw=0.0, pitch=30.0, dist=4.0)
    assert up.eye[1] > -3.0  # positive pitch is above the centre
    auto = render.orbit_camera(pos, 160, 90)
    xy, z, _ = auto.project(pos)
    # "auto" frames the whole bounding sphere inside the image (with margin), on both axes.
    assert xy[:, 0].min() > 0 and xy[:, 0].max() < 160 and xy[:, 1].min() > 0 and xy[:, 1].max() < 90
    assert np.all((z > 0) & (z < 1))


def test_shader_files_have_no_version_and_compile_as_glsl_es_300(renderer):
    for f in Path(render.__file__).parent.parent.joinpath("glsl").iterdir():
        if f.suffix in (".vert", ".frag", ".glsl"):
            assert "#version" not in f.read_text(), f.name
    ctx = renderer.ctx
    for defines in ({"PRT_CHANNELS": 1, "PRT_QUADS": 1}, {"PRT_CHANNELS": 3, "PRT_QUADS": 25}):
        ctx.program(
            vertex_shader=render.shader_source("prt_diffuse.vert", "es300", defines),
            fragment_shader=render.shader_source("prt.frag", "es300"),
        ).release()
    ctx.program(
        vertex_shader=render.shader_source("background.vert", "es300"),
        fragment_shader=render.shader_source("background.frag", "es300"),
    ).release()
    src = render.shader_source("background.frag", "gl330")
    assert src.startswith("#version 330") and src.count("vec3 prtLinearToSrgb(") == 1 and "#include" not in src


# ------------------------------------------------------------------------- image vs relight


@pytest.mark.parametrize("channels,order", [(1, 3), (3, 4), (3, 10)])
def test_vertex_pixels_match_relight(renderer, channels, order):
    rng = np.random.default_rng(100 * channels + order)
    pos, faces = _icosphere(3)
    T = _affine_transfer(pos, channels, order, rng)
    L = _light_for(T, rng)
    ev = 0.5
    cam = render.orbit_camera(pos, SIZE, SIZE, yaw=25.0, pitch=20.0)
    mesh = renderer.mesh(pos, faces, T)
    try:
        img, depth = renderer.render(mesh, L, cam, exposure=ev, background=(0, 0, 0), depth=True)
        lin = renderer.render(mesh, L, cam, exposure=ev, background=(0, 0, 0), linear=True)
    finally:
        mesh.release()
    vis, i, j = visible_vertices(cam, pos, depth, tol=0.05)
    assert vis.sum() > 150
    ref = relight(T, L)[vis]
    expect = render.tone_map(ref, ev).astype(int)
    got = img[i[vis], j[vis]].astype(int)
    err = np.abs(got - expect)
    # 8-bit: the pixel centre is within 0.71 px of the vertex; over that the affine radiance moves
    # by < 1/255 here, plus one rounding step.
    assert err.max() <= 2, err.max()
    assert np.mean(err <= 1) >= 0.97
    # Linear output: relative agreement limited by the same sub-pixel offset (float32 otherwise).
    np.testing.assert_allclose(lin[i[vis], j[vis]], ref * 2**ev, rtol=0.02, atol=2e-3)
    assert np.median(np.abs(lin[i[vis], j[vis]] - ref * 2**ev)) < 2e-3


@pytest.fixture(scope="module")
def bunny_bake(tmp_path_factory):
    path = tmp_path_factory.mktemp("bake") / "bunny.npz"
    assert (
        cli_main(["bake", str(BUNNY), "-o", str(path), "--mode", "shadowed", "--rays", "32", "--store-all", "--quiet"])
        == 0
    )
    from prtkit.kinds.registry import load_bake

    return path, load_bake(path)


def _ring_range(faces, values, rings):
    """Per-vertex min and max of ``values`` (V, C) over each vertex's ``rings``-ring neighbourhood."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    lo, hi = values.copy(), values.copy()
    for _ in range(rings):
        nlo, nhi = lo.copy(), hi.copy()
        np.minimum.at(nlo, e[:, 0], lo[e[:, 1]])
        np.maximum.at(nhi, e[:, 0], hi[e[:, 1]])
        lo, hi = nlo, nhi
    return lo, hi


def test_bunny_pixels_match_relight(renderer, bunny_bake):
    """On the bunny, triangles are sub-pixel at 128 px, so the pixel centre near a vertex lies on
    some triangle of its 2-ring: the linear radiance there is a convex combination of those
    vertices' relit colours, and the tone map is monotone per channel, so the pixel must lie within
    the 2-ring's tone-mapped range (+-1 for 8-bit rounding)."""
    _, bake = bunny_bake
    rng = np.random.default_rng(7)
    # A lopsided light so shadowed regions and bright sides both appear.
    L = np.zeros((bake.order**2, 3))
    L[0] = 1.2
    L[1:4] = rng.uniform(-0.8, 0.8, size=(3, 3))
    T = bake.transfer_set("shadowed")
    cam = render.orbit_camera(bake.positions, SIZE, SIZE, yaw=-40.0, pitch=10.0)
    mesh = renderer.mesh(bake.positions, bake.faces, T)
    wrong = renderer.mesh(bake.positions, bake.faces, np.roll(T, 1, axis=0))  # off-by-one vertex
    try:
        img, depth = renderer.render(mesh, L, cam, background=(1, 0, 1), depth=True)
        img_wrong = renderer.render(wrong, L, cam, background=(1, 0, 1))
    finally:
        mesh.release()
        wrong.release()
    vis, i, j = visible_vertices(cam, bake.positions, depth, tol=0.02 * render.bounding_sphere(bake.positions)[1])
    assert vis.sum() > 2000

    def inside(image, radiance):
        tm = render.tone_map(radiance).astype(int)
        lo, hi = _ring_range(bake.faces, tm, 2)
        got = image[i[vis], j[vis]].astype(int)
        return np.all((got >= lo[vis] - 1) & (got <= hi[vis] + 1), axis=1)

    ok = inside(img, relight(T, L))
    assert ok.mean() >= 0.995, ok.mean()
    # The check has teeth: half an EV of exposure, or transfer read one vertex off, fail it.
    assert inside(img, relight(T, L) * 2**0.5).mean() < 0.5
    assert inside(img_wrong, relight(T, L)).mean() < 0.9


def test_light_of_wrong_order_is_refused(renderer):
    pos, faces = _icosphere(1)
    mesh = renderer.mesh(pos, faces, np.ones((len(pos), 1, 9), np.float32))
    try:
        cam = render.orbit_camera(pos, SIZE, SIZE)
        with pytest.raises(ValueError, match="re-project the light at order 3"):
            renderer.render(mesh, np.ones((16, 3)), cam)
    finally:
        mesh.release()


# ---------------------------------------------------------------------------- background


def _rays_from_basis(cam):
    """World directions (H, W, 3) through pixel centres, from the look-at basis and fov directly."""
    eye, target = np.asarray(cam.eye), np.asarray(cam.target)
    f = (target - eye) / np.linalg.norm(target - eye)
    s = np.cross(f, [0.0, 1.0, 0.0])
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    ty = math.tan(math.radians(cam.fov_y) / 2)
    tx = ty * cam.width / cam.height
    x = ((np.arange(cam.width) + 0.5) / cam.width * 2 - 1) * tx
    y = (1 - (np.arange(cam.height) + 0.5) / cam.height * 2) * ty
    d = f + x[None, :, None] * s + y[:, None, None] * u
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize(
    "yaw,pitch,rotate", [(0.0, 0.0, None), (90.0, 60.0, (40.0, -25.0, 10.0)), (-90.0, -70.0, (180.0, 0.0, 0.0))]
)
def test_background_matches_sample_equirect(renderer, yaw, pitch, rotate):
    rng = np.random.default_rng(3)
    # A small noisy map: every texel differs, so an off-by-one texel, a flipped row order, a missing
    # azimuth wrap (yaw 90 looks along -X, the seam) or a wrong rotation would show.
    env = rng.uniform(0.0, 1.0, size=(16, 32, 3)).astype(np.float32)
    pos, _ = _icosphere(0)
    cam = render.orbit_camera(pos, SIZE, SIZE, yaw=yaw, pitch=pitch, dist=3.0, fov_y=100.0)
    R = None if rotate is None else rotation_from(rotate)
    lin = renderer.render(None, None, cam, background=env, env_rotation=R, linear=True)
    w = _rays_from_basis(cam)
    if R is not None:
        w = w @ R  # R^T w for row vectors: the light (and map) was turned by R
    ref = sample_equirect(env, w)
    err = np.abs(lin - ref)
    # float32 trigonometry in the shader vs float64 here: agreement to ~1e-4 of the texel range,
    # except a few pixels where a pole's clamp or a texel edge sits right on the pixel ray.
    assert np.quantile(err, 0.999) < 2e-3, np.quantile(err, 0.999)
    assert err.mean() < 3e-4
    img = renderer.render(None, None, cam, background=env, env_rotation=R, exposure=-0.5)
    tm_err = np.abs(img.astype(int) - render.tone_map(ref, -0.5).astype(int))
    assert np.mean(tm_err <= 1) > 0.999


def test_solid_background_is_display_colour(renderer):
    pos, _ = _icosphere(0)
    cam = render.orbit_camera(pos, SIZE, SIZE)
    img = renderer.render(None, None, cam, background=(0.25, 0.5, 1.0), exposure=3.0)
    np.testing.assert_array_equal(img.reshape(-1, 3).min(0), img.reshape(-1, 3).max(0))
    np.testing.assert_array_equal(img[0, 0], np.round(np.array([0.25, 0.5, 1.0]) * 255))


# ---------------------------------------------------------------------------------- CLI


def _run(argv, capsys):
    rc = cli_main([str(a) for a in argv])
    err = capsys.readouterr().err
    return rc, err


def _files(d: Path):
    return sorted(p.name for p in d.iterdir())


@pytest.fixture(scope="module")
def order3_light(tmp_path_factory):
    p = tmp_path_factory.mktemp("light") / "order3.json"
    L = np.zeros((9, 3))
    L[0], L[2] = 1.5, 0.6
    save_light(p, L)
    return p


@pytest.mark.skipif(not HDRI, reason="no bundled HDRI")
def test_cli_render_compare_and_turntable(bunny_bake, tmp_path):
    import imageio.v3 as iio

    path, bake = bunny_bake
    png, grid, gif = tmp_path / "a.png", tmp_path / "grid.png", tmp_path / "anim.gif"
    cmd = [sys.executable, "-m", "prtkit", "render"]
    # One real subprocess for the installed entry point; the rest run in-process.
    r = subprocess.run(
        cmd + [path, "--light", HDRI[0], "-o", png, "--size", "96x64", "--set", "shadowed"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    im = iio.imread(png)
    assert im.shape == (64, 96, 3)
    assert (
        cli_main(
            [
                "render",
                "--compare",
                f"{path}:unshadowed",
                f"{path}:shadowed",
                "--light",
                str(HDRI[0]),
                "-o",
                str(grid),
                "--size",
                "64x48",
                "-q",
            ]
        )
        == 0
    )
    g = iio.imread(grid)
    assert g.shape[1] == 128 and g.shape[0] > 48
    # Different transfer sets give different pictures; label strips sit below the images.
    assert np.abs(g[:48, :64].astype(int) - g[:48, 64:].astype(int)).max() > 20
    assert (
        cli_main(
            [
                "render",
                str(path),
                "--light",
                str(HDRI[0]),
                "--turntable",
                "4",
                "-o",
                str(gif),
                "--size",
                "48x48",
                "--background",
                "0.1,0.1,0.1",
                "-q",
            ]
        )
        == 0
    )
    frames = iio.imread(gif, index=None)
    assert frames.shape[:3] == (4, 48, 48)
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).max() > 20  # the camera turned
    assert _files(tmp_path) == ["a.png", "anim.gif", "grid.png"]  # no temporary files left


def _check_error(rc, err, out_dir, expect, before):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prtkit: error: "), err
    assert expect in lines[0], lines[0]
    assert _files(out_dir) == before


def test_cli_order_mismatch_says_reproject(bunny_bake, order3_light, tmp_path, capsys):
    path, bake = bunny_bake
    assert bake.order != 3
    rc, err = _run(["render", path, "--light", order3_light, "-o", tmp_path / "x.png"], capsys)
    _check_error(rc, err, tmp_path, f"--order {bake.order}", [])
    assert "re-project" in err


@pytest.mark.parametrize(
    "case",
    [
        "missing_bake",
        "missing_light",
        "no_dir",
        "out_is_dir",
        "bad_size",
        "zero_size",
        "bad_camera",
        "env_background_json",
        "bad_format",
        "gif_without_turntable",
        "mp4",
        "bad_set",
    ],
)
def test_cli_bad_input(case, bunny_bake, order3_light, tmp_path, capsys):
    path, _ = bunny_bake
    light = HDRI[0] if HDRI else order3_light
    out = tmp_path / "x.png"
    args = {
        "missing_bake": ([tmp_path / "nope.npz", "--light", light, "-o", out], "no such file"),
        "missing_light": ([path, "--light", tmp_path / "nope.exr", "-o", out], "nope.exr"),
        "no_dir": ([path, "--light", light, "-o", tmp_path / "sub" / "x.png"], "does not exist"),
        "out_is_dir": ([path, "--light", light, "-o", tmp_path], "directory"),
        "bad_size": ([path, "--light", light, "-o", out, "--size", "big"], "--size"),
        "zero_size": ([path, "--light", light, "-o", out, "--size", "0x64"], "--size"),
        "bad_camera": ([path, "--light", light, "-o", out, "--camera", "1,2,3,4"], "--camera"),
        "env_background_json": ([path, "--light", order3_light, "-o", out, "--background", "env"], "--background"),
        "bad_format": ([path, "--light", light, "-o", tmp_path / "x.bmp"], ".bmp"),
        "gif_without_turntable": ([path, "--light", light, "-o", tmp_path / "x.gif"], "--turntable"),
        "mp4": ([path, "--light", light, "-o", tmp_path / "x.mp4", "--turntable", "2"], ".mp4"),
        "bad_set": ([path, "--light", light, "-o", out, "--set", "glossy"], "glossy"),
    }[case]
    if case == "mp4":
        pytest.importorskip("imageio")
        try:
            import imageio_ffmpeg  # noqa: F401

            pytest.skip("imageio-ffmpeg is installed here, .mp4 is writable")
        except ImportError:
            pass
    before = _files(tmp_path)
    rc, err = _run(["render"] + args[0], capsys)
    _check_error(rc, err, tmp_path, args[1], before)
