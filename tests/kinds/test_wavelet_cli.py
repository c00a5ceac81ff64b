"""Wavelet PRT from the command line and its files (issue 14, phase 2): bake -> light -> relight -> info."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from hostile import Result, assert_refused
from prtkit.cli import main
from prtkit.geometry import finish_mesh
from prtkit.io.images import write_image
from prtkit.io.npz import NpzReader, deterministic_npz
from prtkit.kinds.registry import load_any_bake, load_bake, save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.kinds.wavelet.relight import relight_wavelet_bake
from prtkit.lights import load_environment
from prtkit.lights.wavelet import load_wavelet_light, project_wavelet
from prtkit.relight.wavelet import relight_wavelet
from prtkit.transfer import BakeOptions

#: The occluder: a box 1 x 0.2 x 1 centred 1 above the plane (y from 0.9 to 1.1).
BOX_HALF, BOX_LOW = 0.5, 0.9


def run(args, capsys):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return Result(rc, out, err)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("wscene")
    corners = np.array([[-2, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2.0]])
    v, f = trimesh.remesh.subdivide_to_size(corners, np.array([[0, 2, 1], [0, 3, 2]]), 0.25)
    trimesh.Trimesh(v, f, process=False).export(d / "plane.obj")
    box = trimesh.creation.box(extents=(1, 0.2, 1), transform=trimesh.transformations.translation_matrix([0, 1, 0]))
    box.export(d / "occ.obj")
    # Equirect map (row 0 = +Y): dim sky, a sun in the two top rows (polar angle < 5.625 degrees).
    img = np.full((64, 128, 3), 0.05, np.float32)
    img[:2] = 50.0
    write_image(d / "sun.hdr", img)
    rng = np.random.default_rng(1)
    write_image(d / "env.hdr", rng.uniform(0.0, 2.0, (32, 64, 3)).astype(np.float32))
    return d


def small_mesh():
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    return finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))


@pytest.mark.parametrize("bits", [6, 8, 16, 32])
def test_npz_round_trip_is_bit_exact(tmp_path, bits):
    b = bake_wavelet_mesh(small_mesh(), BakeOptions(mode="shadowed", channels=3), cube_size=8, bits=bits)
    save_bake(tmp_path / "a.npz", b)
    c = load_any_bake(tmp_path / "a.npz")
    for f in ("indptr", "rows", "values", "step"):
        x, y = getattr(b.transfer, f), getattr(c.transfer, f)
        assert x.dtype == y.dtype and np.array_equal(x, y), f
    assert (c.cube_size, c.bits, c.channels, c.mode) == (8, bits, 3, "shadowed")
    assert c.meta["basis"] == "wavelet" and c.meta["cube_size"] == 8 and c.meta["bits"] == bits
    np.testing.assert_array_equal(c.positions, b.positions.astype(np.float32))
    save_bake(tmp_path / "b.npz", c)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with pytest.raises(Exception, match="wavelet bake"):
        load_bake(tmp_path / "a.npz")  # the SH loader refuses it in one line
    with pytest.raises(Exception, match="unknown bake format"):
        save_bake(tmp_path / "a.ply", c)


def test_cli_bake_light_relight_equals_library(scene, tmp_path, capsys):
    bake, light = tmp_path / "b.npz", tmp_path / "l.npz"
    r = run(["bake", scene / "plane.obj", "--basis", "wavelet", "--cube-size", 8, "--mode", "shadowed",
             "--blocker", scene / "occ.obj", "--bits", 7, "--quiet", "-o", bake], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = run(["light", scene / "env.hdr", "--basis", "wavelet", "--cube-size", 8, "--terms", 50,
             "--weighting", "none", "--rotate", "30,10,0", "-q", "-o", light], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    wb = load_any_bake(bake)
    env = load_environment(scene / "env.hdr")
    want = relight_wavelet(wb.transfer, project_wavelet(env, 8, (30, 10, 0)).terms(50, "none"))
    assert load_wavelet_light(light).terms == 50
    for src, extra in ((light, []), (scene / "env.hdr", ["--terms", 50, "--weighting", "none", "--rotate", "30,10,0"])):
        out = tmp_path / "r.npz"
        r = run(["relight", bake, "--light", src, *extra, "-o", out], capsys)
        assert r.returncode == 0, r.stderr
        np.testing.assert_array_equal(np.load(out)["radiance"], want)
    # transport weighting ranks by the bake's own transfer
    r = run(["relight", bake, "--light", scene / "env.hdr", "--weighting", "transport", "-o", tmp_path / "t.npz"],
            capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    want_t = relight_wavelet_bake(wb, project_wavelet(env, 8).terms(200, "transport", wb.transfer.column_weights()))
    np.testing.assert_array_equal(np.load(tmp_path / "t.npz")["radiance"], want_t)
    for suffix in (".ply", ".glb"):
        assert run(["relight", bake, "--light", light, "-o", tmp_path / f"r{suffix}"], capsys).returncode == 0
    info = json.loads(run(["info", bake, "--json"], capsys).stdout)
    assert info["basis"] == "wavelet" and info["cube_size"] == 8 and info["bits"] == 7
    assert 0 < info["nonzero_fraction"] <= 1 and info["transfer_bytes"] > 0
    assert json.loads(run(["info", light, "--json"], capsys).stdout)["terms"] == 50


def test_sun_behind_occluder_shadows_where_geometry_says(scene, tmp_path, capsys):
    bake, out = tmp_path / "b.npz", tmp_path / "r.npz"
    r = run(["bake", scene / "plane.obj", "--basis", "wavelet", "--cube-size", 16, "--mode", "shadowed",
             "--blocker", scene / "occ.obj", "--quiet", "-o", bake], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = run(["relight", bake, "--light", scene / "sun.hdr", "--terms", 300, "-o", out], capsys)
    assert r.returncode == 0, r.stderr
    p, rad = np.load(out)["positions"], np.load(out)["radiance"][:, 0]
    # The sun (polar < 5.6 deg) spreads over the N = 16 texels it touches: polar < atan(2/16) = 7.2 deg.
    # Seen from (x, 0, z) a ray at polar angle < 7.2 deg meets the box's bottom (y = 0.9) within
    # 0.9 tan(7.2 deg) = 0.11 of (x, z): fully shadowed where max(|x|, |z|) < 0.5 - 0.11.
    # It clears the box (top y = 1.1) when the horizontal distance to the box exceeds 1.1 tan(7.2 deg).
    reach = np.tan(np.arctan(2 / 16))
    inside = np.max(np.abs(p[:, [0, 2]]), axis=1) < BOX_HALF - BOX_LOW * reach - 0.02
    gap = np.linalg.norm(np.maximum(np.abs(p[:, [0, 2]]) - BOX_HALF, 0.0), axis=1)
    outside = gap > 1.1 * reach + 0.02
    assert inside.sum() >= 5 and outside.sum() >= 100
    lit, dark = np.median(rad[outside]), rad[inside].max()
    sky_only = 0.05  # the dim sky alone on a white plane: about its radiance
    assert lit > 10 * sky_only
    assert dark < 0.1 * lit, (dark, lit)


REFUSALS = [
    (["bake", "{plane}", "--basis", "wavelet", "--cube-size", 8, "--order", 3], "--order"),
    (["bake", "{plane}", "--basis", "wavelet", "--cube-size", 12], "power of two"),
    (["bake", "{plane}", "--basis", "wavelet", "--material", "glossy", "--mode", "interreflected"], "or shadowed"),
    (["bake", "{plane}", "--basis", "wavelet", "--mode", "subsurface"], "subsurface"),
    (["bake", "{plane}", "--cube-size", 8], "--basis wavelet only"),
    (["light", "{env}", "--basis", "wavelet", "--cube-size", 8, "--terms", 0], "--terms"),
    (["light", "{env}", "--basis", "wavelet", "--cube-size", 8, "--terms", 385], "--terms"),
    (["light", "{env}", "--basis", "wavelet", "--cube-size", 6], "power of two"),
    (["light", "{env}", "--basis", "wavelet", "--order", 3], "--order"),
    (["relight", "{wbake}", "--light", "{shlight}"], "SH light"),
    (["relight", "{wbake}", "--light", "{l16}"], "cube size 16"),
    (["relight", "{wbake}", "--light", "{env}", "--terms", 0], "--terms"),
    (["relight", "{wbake}", "--light", "{env}", "--terms", 385], "--terms"),
    (["relight", "{wbake}", "--light", "{l8}", "--rotate", "10"], "rotate"),
    (["relight", "{wbake}", "--light", "{l8}", "--terms", 300], "holds 200 terms"),
    (["relight", "{shbake}", "--light", "{l8}"], "wavelet light"),
    (["relight", "{shbake}", "--light", "{env}", "--terms", 5], "--terms"),
    (["compress", "{wbake}"], "wavelet bake"),
    (["render", "{wbake}", "--light", "{shlight}"], "SH light"),
    (["render", "{wbake}", "--light", "{env}", "--set", "shadowed"], "--set"),
]


@pytest.fixture(scope="module")
def files(scene, tmp_path_factory):
    d = tmp_path_factory.mktemp("wfiles")
    w = bake_wavelet_mesh(small_mesh(), BakeOptions(mode="unshadowed"), cube_size=8)
    save_bake(d / "w.npz", w)
    assert main(["bake", str(scene / "plane.obj"), "--mode", "unshadowed", "--order", "2", "--quiet",
                 "-o", str(d / "sh.npz")]) == 0  # fmt: skip
    assert main(["light", str(scene / "env.hdr"), "-q", "-o", str(d / "sh.json")]) == 0
    for n in (8, 16):
        assert main(["light", str(scene / "env.hdr"), "--basis", "wavelet", "--cube-size", str(n), "-q",
                     "-o", str(d / f"l{n}.npz")]) == 0  # fmt: skip
    return {"plane": scene / "plane.obj", "env": scene / "env.hdr", "wbake": d / "w.npz", "shbake": d / "sh.npz",
            "shlight": d / "sh.json", "l8": d / "l8.npz", "l16": d / "l16.npz"}  # fmt: skip


@pytest.mark.parametrize("args, message", REFUSALS)
def test_mismatches_are_one_line_refusals(files, tmp_path, capsys, args, message):
    out = tmp_path / ("o.png" if args[0] == "render" else "o.npz")
    full = [str(a).format(**files) for a in args] + ["-o", str(out)]
    assert_refused(run(full, capsys), tmp_path, [out], message)


def corrupt(src, dst, **changes):
    with NpzReader(src) as z:
        arrays = {k: z.read(k) for k in z.names}
    for k, fn in changes.items():
        arrays[k] = fn(arrays[k])
    dst.write_bytes(deterministic_npz(arrays))


CORRUPTIONS = {
    "indptr not monotone": (dict(wavelet_indptr=lambda a: np.r_[a[:5], a[6] + 1, a[6:]]), "wavelet_indptr"),
    "rows out of range": (
        dict(wavelet_rows=lambda a: np.where(np.arange(a.size) == 3, 10**6, a).astype(a.dtype)),
        "row index",
    ),  # fmt: skip
    "huge claimed size": (dict(wavelet_indptr=lambda a: np.r_[a[:-1], 10**15]), "claims"),
    "indptr wrong length": (dict(wavelet_indptr=lambda a: a[:-1]), "wavelet_indptr"),
    "cube size not a power of two": (dict(cube_size=lambda a: np.array(12)), "power of two"),
    "step of wrong length": (dict(wavelet_step=lambda a: a[:-1]), "wavelet_step"),
    "values of wrong type": (dict(wavelet_values=lambda a: a.astype(np.float64)), "wavelet_values"),
    "unknown basis": (dict(basis=lambda a: np.array("zonal")), "basis"),
}


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_corrupt_wavelet_npz_is_refused(files, tmp_path, capsys, name):
    changes, message = CORRUPTIONS[name]
    bad = tmp_path / "bad.npz"
    corrupt(files["wbake"], bad, **changes)
    out = tmp_path / "o.npz"
    assert_refused(run(["relight", bad, "--light", files["env"], "-o", out], capsys), tmp_path, [out], message)
    assert_refused(run(["info", bad], capsys), tmp_path, [], message)


# ------------------------------------------------------------------------------ render


def test_render_pixels_at_vertices_match_relight_wavelet(scene, tmp_path, capsys):
    from prtkit.runtimes import gl as render
    from render_checks import visible_vertices

    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    mesh = finish_mesh("ico", np.asarray(m.vertices), np.asarray(m.faces))
    wb = bake_wavelet_mesh(mesh, BakeOptions(mode="unshadowed", channels=3), cube_size=8, bits=16)
    light = project_wavelet(load_environment(scene / "env.hdr"), 8).terms(100)
    rad = relight_wavelet(wb.transfer, light)
    ev, size = 0.5, 96
    with render.OffscreenRenderer(size, size, samples=1) as r:
        cm = render.ColorMesh(r, wb.positions, wb.faces)
        cam = render.orbit_camera(wb.positions, size, size, yaw=25.0, pitch=20.0)
        img, depth = r.render(cm, rad, cam, exposure=ev, background=(0, 0, 0), depth=True)
        cm.release()
    vis, i, j = visible_vertices(cam, wb.positions, depth, tol=0.05)
    assert vis.sum() > 100
    err = np.abs(img[i[vis], j[vis]].astype(int) - render.tone_map(rad[vis], ev).astype(int))
    # The radiance varies smoothly over the sphere: a sub-pixel offset moves it by a step or two.
    assert np.median(err) <= 1 and err.max() <= 6, (np.median(err), err.max())
    # The CLI path: bake -> render (also a turntable with a rotated light), through the same mesh class.
    bake = tmp_path / "w.npz"
    save_bake(bake, wb)
    for extra, out in (([], "a.png"), (["--turntable", 3, "--rotate-light", "40,10,0"], "t.gif")):
        res = run(["render", bake, "--light", scene / "env.hdr", "--size", "48x48", *extra, "-q", "-o",
                   tmp_path / out], capsys)  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert (tmp_path / out).stat().st_size > 0


def test_render_terms_and_weighting(scene, files, tmp_path, capsys):
    # --terms K reaches the render: 5 terms and all 384 (N = 8) give different pictures; the flags are
    # wavelet-only, and K outside 1..6N^2 is refused in one line.
    from prtkit.io.images import read_image

    imgs = {}
    for k in (5, 384):
        out = tmp_path / f"k{k}.exr"
        args = ["render", files["wbake"], "--light", scene / "env.hdr", "--size", "32x32", "--terms", k]
        res = run([*args, "--weighting", "none", "-q", "-o", out], capsys)
        assert res.returncode == 0, res.stderr
        imgs[k] = read_image(out).pixels
    assert np.abs(imgs[5] - imgs[384]).max() > 1e-3
    out = tmp_path / "bad.png"
    assert_refused(run(["render", files["wbake"], "--light", scene / "env.hdr", "--terms", 0, "-o", out], capsys),
                   tmp_path, [out], "terms")  # fmt: skip
    out = tmp_path / "sh.png"
    assert_refused(run(["render", files["shbake"], "--light", files["env"], "--terms", 10, "-o", out], capsys),
                   tmp_path, [out], "wavelet bakes only")  # fmt: skip
