"""prtkit bake --texture, relight, info and render of texture bakes; the .glb through the Khronos validator."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from gltf_validator import validate
from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere
from prtkit.geometry import finish_mesh
from prtkit.geometry.texels import bilinear
from prtkit.kinds.registry import load_any_bake, save_bake
from prtkit.kinds.texture.model import bake_texture_mesh, lightmap, relight_texture_bake
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
FAST = ["--rays", "16", "--order", "2", "--seed", "0", "--threads", "1", "--quiet"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("tex")
    trimesh.creation.icosphere(subdivisions=1).export(d / "ico.ply")
    r = run_prtkit(["bake", d / "ico.ply", "--texture", "32", "-o", d / "a.npz", *FAST], cwd=d)
    assert r.returncode == 0, r.stderr
    r = run_prtkit(["bake", d / "ico.ply", "--texture", "32", "-o", d / "a.glb", "--channels", "3", *FAST], cwd=d)
    assert r.returncode == 0, r.stderr
    save_light(d / "light.json", np.eye(4, 3))
    return d


def test_npz_layout(files):
    with np.load(files / "a.npz") as z:
        keys = set(z.files)
        assert {"texture_size", "texel_index", "texel_positions", "texel_normals", "transfer", "uvs"} <= keys
        w, h = z["texture_size"]
        n = len(z["texel_index"])
        assert (w, h) == (32, 32) and z["texel_index"].dtype.kind == "i"
        assert z["transfer"].shape == (n, 1, 4) and z["texel_positions"].shape == (n, 3)
        assert z["uvs"].shape == (len(z["positions"]), 2)
        # Sample points lie on the unit icosphere's faces: within the sphere, near its surface.
        r = np.linalg.norm(z["texel_positions"], axis=1)
        assert r.max() <= 1.0 + 1e-6 and r.min() > 0.75


def test_glb_round_trip_and_info(files):
    a = load_any_bake(files / "a.glb")
    assert a.texture_size == (32, 32) and a.channels == 3
    r = run_prtkit(["info", files / "a.npz", "--json"])
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["kind"] == "PRT texture bake" and info["texture_size"] == [32, 32] and info["texels"] > 100


def test_relight_writes_radiance_and_lightmaps(files):
    for out in ("r.npz", "lm.exr", "lm.png"):
        r = run_prtkit(["relight", files / "a.npz", "--light", files / "light.json", "-o", files / out])
        assert r.returncode == 0, r.stderr
    bake = load_any_bake(files / "a.npz")
    with np.load(files / "r.npz") as z:
        rad = z["radiance"]
        assert rad.shape == (bake.n_texels, 3)
    light = np.eye(4, 3)
    expect = np.einsum("nk,kc->nc", bake.transfer[:, 0, :], light)
    np.testing.assert_allclose(rad, expect, rtol=1e-5, atol=1e-7)
    from prtkit.io.images import read_image

    img = read_image(files / "lm.exr", clamp_negative=False).pixels
    assert img.shape == (32, 32, 3)
    c, r = bake.texel_index[:, 0], bake.texel_index[:, 1]
    np.testing.assert_allclose(img[r, c], expect, rtol=1e-5, atol=1e-6)


def test_glb_passes_the_khronos_validator(files):
    r = validate([files / "a.glb"])[str(files / "a.glb")]
    # Infos only: the validator does not know PRTKIT_texture_transfer, so the transfer textures, which only
    # the extension refers to, look unused to it.
    assert r["errors"] == 0 and r["warnings"] == 0, r
    assert set(r["codes"]) <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, r


def test_render_shades_per_pixel_from_the_textures(tmp_path):
    """Each pixel of the plane equals the CPU bilinear lightmap at that pixel's UV (found by the test's own ray)."""
    from prtkit.runtimes import gl as render

    plane = grid_plane(2, 4.0)
    plane = finish_mesh("plane", plane.positions, plane.faces, uvs=(plane.positions[:, [0, 2]] + 2.0) / 4.0)
    bake = bake_texture_mesh(
        plane,
        32,
        BakeOptions(order=3, rays=64, seed=0),
        atlas="uv0",
        padding=2,
        blockers=[icosphere(2, 0.6, (0, 0.8, 0))],
    )
    light = np.random.default_rng(2).uniform(0.2, 1.0, size=(9, 3))
    rad = relight_texture_bake(bake, light)
    size = 96
    try:
        r = render.OffscreenRenderer(size, size, samples=1)
    except Exception as exc:  # no GL here
        pytest.skip(f"no offscreen GL: {exc}")
    with r:
        cam = render.orbit_camera(bake.positions, size, size, 20.0, 60.0, 2.2, 40.0)
        img = r.render(render.upload_any_bake(r, bake), light, cam, background=(0, 0, 0), linear=True)
    inv = np.linalg.inv(cam.view_projection)
    j, i = np.meshgrid(np.arange(size), np.arange(size))
    ndc = np.stack([(j + 0.5) / size * 2 - 1, 1 - (i + 0.5) / size * 2], -1).reshape(-1, 2)
    near = np.c_[ndc, -np.ones(len(ndc)), np.ones(len(ndc))] @ inv.T
    far = np.c_[ndc, np.ones(len(ndc)), np.ones(len(ndc))] @ inv.T
    near, far = near[:, :3] / near[:, 3:], far[:, :3] / far[:, 3:]
    t = near[:, 1] / (near[:, 1] - far[:, 1])
    hit = near + t[:, None] * (far - near)
    uv = (hit[:, [0, 2]] + 2.0) / 4.0
    inside = np.all((uv > 0.01) & (uv < 0.99), axis=1)
    assert inside.sum() > 2000
    expect = bilinear(lightmap(bake, rad), uv[inside])
    got = img.reshape(-1, 3)[inside]
    err = np.abs(got - expect)
    assert np.percentile(err, 99) < 4e-3 and err.max() < 2e-2, (np.percentile(err, 99), err.max())
    # The shadow of the blocker shows: the textures carry per-texel detail.
    assert expect.min() < 0.8 * expect.max()


def test_render_cli_and_refusals(files, tmp_path):
    r = run_prtkit(
        ["render", files / "a.glb", "--light", files / "light.json", "-o", tmp_path / "x.png", "--size", "48x48"]
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "x.png").stat().st_size > 100


def _uv_glb(path, overlap):
    tri_uv = [[0.1, 0.1], [0.8, 0.2], [0.3, 0.9]]
    second = tri_uv if overlap else [[0.85, 0.3], [0.95, 0.3], [0.9, 0.95]]
    m = trimesh.Trimesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [2, 0, 0], [3, 0, 0], [2, 0, 1.0]]),
        np.array([[0, 2, 1], [3, 5, 4]]),
        process=False,
    )
    m.visual = trimesh.visual.TextureVisuals(uv=np.array(tri_uv + second) * (1, -1) + (0, 1))
    m.export(path)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--texture", "8"], "--texture: must be 16..8192"),
        (["--texture", "9000"], "--texture: must be 16..8192"),
        (["--texture", "32", "--atlas", "uv0"], "texture coordinates overlap"),
        (["--texture", "32", "--store-all"], "not supported with --texture"),
        (["--atlas", "uv0"], "--atlas applies to --texture SIZE only"),
    ],
)
def test_bad_texture_bakes_are_refused(tmp_path, extra, message):
    _uv_glb(tmp_path / "o.glb", overlap=True)
    out = tmp_path / "out.npz"
    assert_refused(run_prtkit(["bake", tmp_path / "o.glb", "-o", out, *FAST, *extra]), tmp_path, [out], message)


def test_uv0_without_uvs_and_xatlas_failing_are_refused(tmp_path):
    trimesh.creation.box().export(tmp_path / "box.ply")
    out = tmp_path / "out.npz"
    r = run_prtkit(["bake", tmp_path / "box.ply", "--texture", "32", "--atlas", "uv0", "-o", out, *FAST])
    assert_refused(r, tmp_path, [out], "no texture coordinates")
    # Only zero-area triangles: xatlas makes no chart of them.
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 2, 0.0]])
    trimesh.Trimesh(v, np.array([[0, 1, 2], [0, 3, 4]]), process=False).export(tmp_path / "flat.ply")
    r = run_prtkit(["bake", tmp_path / "flat.ply", "--texture", "32", "-o", out, *FAST])
    assert_refused(r, tmp_path, [out], "xatlas")


def test_a_good_uv0_bake_and_a_vertex_command_refusing_it(tmp_path):
    _uv_glb(tmp_path / "ok.glb", overlap=False)
    out = tmp_path / "ok.npz"
    r = run_prtkit(["bake", tmp_path / "ok.glb", "--texture", "32", "--atlas", "uv0", "-o", out, *FAST])
    assert r.returncode == 0, r.stderr
    b = load_any_bake(out)
    assert b.meta["atlas"] == "uv0"
    r = run_prtkit(["compress", out, "-o", tmp_path / "c.npz", "--clusters", "2", "--quiet"])
    assert_refused(r, tmp_path, [tmp_path / "c.npz"], "is a texture bake")
    save_bake(tmp_path / "again.glb", b)
    assert load_any_bake(tmp_path / "again.glb").n_texels == b.n_texels


def test_viewer_reads_the_texture_glb(files):
    """viewer/src/kinds/texture/texture_bake.js (PNG-16 inflate and unfilter in JavaScript) against numpy's layers."""
    from prtkit.kinds.texture.model import transfer_image
    from prtkit.runtimes.gl.texture_gl import transfer_layers

    node = shutil.which("node")
    if node is None or not (VIEWER / "node_modules" / "three").is_dir():
        pytest.skip("node or viewer/node_modules/three is missing")
    script = VIEWER / "tests" / ".texture_bake_tmp.mjs"
    script.write_text(
        'import { readFileSync } from "node:fs";\n'
        'import { readTextureBake, halfToFloat } from "../src/kinds/texture/texture_bake.js";\n'
        "const b = readFileSync(process.argv[2]);\n"
        "const t = await readTextureBake(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), 'a.glb');\n"
        "console.log(JSON.stringify({ size: [t.texture.width, t.texture.height, t.texture.layers], order: t.order,\n"
        "  channels: t.channels, mode: t.meta.mode, n: t.nVertices, uv0: Array.from(t.uvs.slice(0, 4)),\n"
        "  values: Array.from(t.texture.data, halfToFloat) }));\n"
    )
    try:
        res = subprocess.run([node, str(script), str(files / "a.glb")], capture_output=True, text=True, cwd=VIEWER)
    finally:
        script.unlink(missing_ok=True)
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    bake = load_any_bake(files / "a.glb")
    layers = transfer_layers(transfer_image(bake)).astype(np.float32)
    assert got["size"] == [32, 32, len(layers)] and got["order"] == 2 and got["channels"] == 3
    assert got["n"] == bake.n_vertices
    np.testing.assert_allclose(got["uv0"], bake.uvs.ravel()[:4], rtol=1e-6)
    values = np.asarray(got["values"], np.float32).reshape(layers.shape)
    # Valid texels: the file's half floats exactly; gutters: dilated again here from those halves.
    c, r = bake.texel_index[:, 0], bake.texel_index[:, 1]
    np.testing.assert_array_equal(values[:, r, c], layers[:, r, c])
    np.testing.assert_allclose(values, layers, atol=2e-3)


SHOT = """
import { chromium } from "playwright-core";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
const [url, out] = process.argv.slice(2);
const ctx = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "prtkit-tex-")), {
  executablePath: "/usr/bin/chromium", headless: true, viewport: { width: 400, height: 400 },
  args: ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
});
const page = await ctx.newPage();
await page.goto(url);
await page.waitForFunction(() => window.prtkitReady || window.prtkitError, null, { timeout: 90000 });
const error = await page.evaluate(() => window.prtkitError);
await page.locator("canvas").screenshot({ path: out });
console.log(JSON.stringify({ error }));
await ctx.close();
"""


def test_viewer_draws_a_texture_bake_as_prtkit_render_does(tmp_path):
    """The browser (three.js, the same prt_texture GLSL) and the offscreen renderer give the same picture."""
    import subprocess

    node = shutil.which("node")
    dist = ROOT / "src" / "prtkit" / "data" / "viewer" / "index.html"
    if (
        node is None
        or not Path("/usr/bin/chromium").exists()
        or not (VIEWER / "node_modules" / "playwright-core").is_dir()
    ):
        pytest.skip("node, chromium or playwright-core is missing")
    if not dist.is_file():
        pytest.skip("the viewer is not built (cd viewer && npm run build)")
    from PIL import Image

    plane = grid_plane(2, 4.0)
    plane = finish_mesh("plane", plane.positions, plane.faces, uvs=(plane.positions[:, [0, 2]] + 2.0) / 4.0)
    bake = bake_texture_mesh(
        plane,
        64,
        BakeOptions(order=3, rays=64, channels=3),
        atlas="uv0",
        padding=2,
        blockers=[icosphere(2, 0.6, (0, 0.8, 0))],
    )
    save_bake(tmp_path / "plane.glb", bake)
    env = sorted((ROOT / "src" / "prtkit" / "data" / "hdri").glob("*.exr"))[0]
    cam = ["--camera", "20,60,2.2", "--size", "128x128"]
    r = run_prtkit(["render", tmp_path / "plane.glb", "--light", env, "-o", tmp_path / "render.png", *cam])
    assert r.returncode == 0, r.stderr
    server = children.start(  # killed when the test ends
        [*children.PRTKIT, "view", tmp_path / "plane.glb", "--light", env, "--no-open", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    script = VIEWER / "tests" / ".texture_shot_tmp.mjs"
    try:
        url = server.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        script.write_text(SHOT)
        page = url + "&size=128x128&camera=20,60,2.2&ui=0"
        res = subprocess.run(
            [node, str(script), page, str(tmp_path / "view.png")],
            capture_output=True,
            text=True,
            cwd=VIEWER,
            timeout=150,
        )
    finally:
        script.unlink(missing_ok=True)
        server.terminate()
        server.wait(timeout=20)
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads(res.stdout.strip().splitlines()[-1])["error"] is None
    a = np.asarray(Image.open(tmp_path / "view.png").convert("RGB"), float)
    b = np.asarray(Image.open(tmp_path / "render.png").convert("RGB"), float)
    assert a.shape == b.shape
    diff = np.abs(a - b)
    assert diff.mean() < 0.5 and np.percentile(diff, 99) <= 2, (diff.mean(), np.percentile(diff, 99))


def test_same_seed_same_bytes_and_broken_npz_refused(tmp_path):
    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=1).export(mesh)
    for name in ("x.npz", "y.npz", "x.glb", "y.glb"):
        r = run_prtkit(["bake", mesh, "--texture", "32", "-o", tmp_path / name, *FAST])
        assert r.returncode == 0, r.stderr
    assert (tmp_path / "x.npz").read_bytes() == (tmp_path / "y.npz").read_bytes()
    assert (tmp_path / "x.glb").read_bytes() == (tmp_path / "y.glb").read_bytes()
    with np.load(tmp_path / "x.npz") as z:
        good = {k: z[k] for k in z.files}
    from prtkit.io.npz import deterministic_npz

    bad_cases = {
        "outside.npz": ("texel_index", good["texel_index"] + np.array([40, 0], np.int32), "outside the 32x32"),
        "rows.npz": ("transfer", good["transfer"][:-1], "expected"),
        "size.npz": ("texture_size", np.array([8, 8], np.int32), "outside 16..8192"),
        "twice.npz": ("texel_index", np.repeat(good["texel_index"][:1], len(good["texel_index"]), 0), "listed twice"),
    }
    for name, (key, value, message) in bad_cases.items():
        (tmp_path / name).write_bytes(deterministic_npz({**good, key: value}))
        assert_refused(run_prtkit(["info", tmp_path / name]), tmp_path, [], message)
