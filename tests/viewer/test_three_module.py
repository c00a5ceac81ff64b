"""The three.js module (issue 25; docs/runtime.md "three.js module"): a prtkit bake in a plain three.js page.

``viewer/lib`` is built here with Vite's library mode (``lib/vite.config.ts``, three.js external) into a
temporary folder, and ``viewer/examples/three-prt.html`` (a plain three.js scene: renderer, camera, the object
that ``loadPrtkit`` returns, ``setLight`` every frame) is served as it stands in the repository, its import map
resolving ``three`` to viewer/node_modules and ``prtkit-three`` to that build.  Headless Chromium (SwiftShader,
tests/browser.py) screenshots it for every kind the module draws: small bakes of a bumpy icosphere (order 3:
dense diffuse shadowed, CPCA-compressed, glossy, a texture-space bake drawn per texel; a cube-8 wavelet bake
relit from the map with K terms) and LDPRT's bending tube (test_viewer_ldprt.py) posed at a time, under an
environment and a sun, the light turned through the page's ``rot=`` (``setLight(light, [yaw, pitch, roll])``
each frame), and with the object itself turned in the scene (``object.rotation.y`` about its bounding centre,
the light turned alike: the module must draw with the world matrix, turn the world light into the mesh's frame
and put the glossy eye there; LDPRT's joints carry the turn), and each picture is compared with ``prtkit
render`` of the same camera (30, 15, or turned back for the turned object), light, rotation, time (``--time``)
and K (``--terms``), with the tolerances of the viewer's tests (tests/viewer/test_viewer.py,
test_viewer_ldprt.py): over the object mean |d| < 3/255 and p99 < 20/255, the background (black) < 1/255.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import io
import re
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
import trimesh

from browser import CHROMIUM, NODE, VIEWER, read_png, run_page
from meshes import grid_plane
from prtkit.cli import main as prtkit_main
from prtkit.geometry import finish_mesh
from prtkit.geometry.mesh import combine
from prtkit.kinds.ldprt.glb import save_ldprt_glb
from prtkit.kinds.ldprt.model import fit_ldprt
from prtkit.kinds.ldprt.skin_files import bending_tube
from prtkit.kinds.probes import bake_probes, probe_irradiance, relight_probes
from prtkit.kinds.probes.glb import load_probes_glb
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.lights.analytic import constant, directional
from prtkit.lights.io import load_light, save_light
from prtkit.resources import hdri_dir
from prtkit.sh import euler_yxz, rotate
from prtkit.transfer import BakeOptions

MEAN_TOL, P99_TOL, BG_TOL = 3.0, 20.0, 1.0
SIZE = 256
EXAMPLE = VIEWER / "examples" / "three-prt.html"
#: (shot, bake, light, light rotation): every SH kind the module draws, both lights, turned and not.
SHOTS = [
    ("diffuse_env", "ball.glb", "venice.json", (0, 0, 0)),
    ("diffuse_sun_rot", "ball.glb", "sun.json", (60, 20, 0)),
    ("cpca_env_rot", "cpca.glb", "venice.json", (60, 20, 0)),
    ("glossy_sun", "glossy.glb", "sun.json", (0, 0, 0)),
    ("glossy_env_rot", "glossy.glb", "venice.json", (-70, 10, 0)),
    ("texture_env_rot", "tex.glb", "venice.json", (60, 20, 0)),
]
#: The mesh turned in the scene (three.js rotation.y, degrees, about its bounding centre) with the light turned
#: alike: (shot, bake, light, turn); prtkit render sees the unturned scene from camera yaw 30 - turn.
TURNED = [
    ("diffuse_sun_turned", "ball.glb", "sun.json", 50),
    ("glossy_sun_turned", "glossy.glb", "sun.json", -40),
    ("texture_sun_turned", "tex.glb", "sun.json", 35),
]
#: LDPRT (the bending tube of test_viewer_ldprt.py, 4 joints, a 2 s loop) posed at a time (the page's time=, prtkit
#: render --time): (shot, light, light rotation, time, turn of the group).
LDPRT = [
    ("ldprt_env_t10", "venice.json", (0, 0, 0), 1.0, 0),
    ("ldprt_sun_t03_rot", "sun.json", (60, 20, 0), 0.3, 0),
    ("ldprt_sun_t15_turned", "sun.json", (40, 0, 0), 1.5, 40),
]
#: Wavelet (the bumpy ball, cube 8, shadowed, relit on the CPU from the map): (shot, light rotation, K, turn).
WAVELET = [("wavelet_k200_rot", (60, 20, 0), 200, 0), ("wavelet_k60_turned", (40, 0, 0), 60, 40)]
#: A reference only: the sun shot's light not turned, which the page's turned picture must not match.
UNTURNED = ("diffuse_sun", "ball.glb", "sun.json", (0, 0, 0))

#: The page needs Chromium, node and viewer/node_modules (three, vite, playwright-core), not the built viewer.
needs_page = pytest.mark.skipif(
    not CHROMIUM.exists() or NODE is None or not (VIEWER / "node_modules" / "three").is_dir(),
    reason="needs /usr/bin/chromium, node and viewer/node_modules (cd viewer && npm ci)",
)


def _prtkit(args) -> None:
    """``prtkit ARGS`` run by its entry point in this process (the same parse and code, no 2 s of start-up)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert prtkit_main([str(a) for a in args]) == 0, (args, err.getvalue())


def _bumpy_ball(path: Path) -> None:
    """An icosphere stretched and with a bump, so that the camera, the light and the shadows all show."""
    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    v = np.asarray(m.vertices) * [1.3, 1.0, 0.85]
    n = np.asarray(m.vertices)
    bump = np.exp(-np.sum((n - [0.6, 0.5, 0.62]) ** 2, axis=1) / 0.08)
    trimesh.Trimesh(v + 0.45 * bump[:, None] * n, m.faces, process=False).export(path)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    t = tmp_path_factory.mktemp("three_module")
    data = t / "data"
    data.mkdir()
    _bumpy_ball(t / "ball.ply")
    for args in (
        ["bake", t / "ball.ply", "-o", data / "ball.glb", "--order", "3", "--rays", "32", "--mode", "shadowed",
         "--channels", "3"],
        ["bake", t / "ball.ply", "-o", data / "ball.npz", "--order", "3", "--rays", "32", "--mode", "shadowed",
         "--channels", "3"],
        ["compress", data / "ball.npz", "-o", data / "cpca.glb", "--clusters", "4", "--pca", "3", "--bits", "8",
         "--seed", "0", "-q"],
        ["bake", t / "ball.ply", "-o", data / "glossy.glb", "--order", "3", "--rays", "32", "--mode", "shadowed",
         "--material", "glossy", "--lobe", "phong:8", "--diffuse", "0.3", "--specular", "0.6"],
        ["bake", t / "ball.ply", "-o", data / "tex.glb", "--texture", "64", "--order", "3", "--rays", "32",
         "--mode", "shadowed", "--channels", "3"],
        ["light", "venice_sunset", "--order", "3", "-o", data / "venice.json", "-q"],
        ["light", "--sun", "0.6,0.5,0.6", "--order", "3", "-o", data / "sun.json", "-q"],
    ):  # fmt: skip
        _prtkit(args)
    pos, faces, skin = bending_tube(rings=20, around=16, n_joints=4)
    sh = bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=3, rays=64, max_distance=0.3))
    save_ldprt_glb(data / "tube.glb", fit_ldprt(sh, 2, iterations=10), skin)
    ball = trimesh.load(t / "ball.ply", process=False)
    wav = bake_wavelet_mesh(finish_mesh("ball", ball.vertices, ball.faces), BakeOptions(mode="shadowed"), cube_size=8)
    save_bake(data / "wavelet.glb", wav)
    shutil.copyfile(hdri_dir() / "venice_sunset_512.exr", data / "venice.exr")
    # The library as `npm run build:lib` builds it (its JavaScript; the declarations are checked by npm run lint).
    lib = t / "lib"
    r = subprocess.run(
        [NODE or "node", "node_modules/vite/bin/vite.js", "build", "--config", "lib/vite.config.ts",
         "--outDir", str(lib), "--logLevel", "warn"],
        cwd=VIEWER, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert r.returncode == 0 and (lib / "prtkit-three.js").is_file(), r.stderr[-3000:]
    return t, data, lib


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The repository's layout as the example's import map expects it, the library and the bakes from tmp."""

    routes: dict[str, Path] = {}

    def translate_path(self, path: str) -> str:
        path = path.split("?", 1)[0].split("#", 1)[0]
        for prefix, folder in self.routes.items():
            if path.startswith(prefix) and ".." not in path:
                return str(folder / path[len(prefix) :])
        return "/nonexistent"

    def log_message(self, *args) -> None:  # quiet
        pass


@pytest.fixture(scope="module")
def server(site):
    _, data, lib = site
    routes = {
        "/viewer/examples/": VIEWER / "examples",
        "/viewer/node_modules/three/": VIEWER / "node_modules" / "three",
        "/src/prtkit/data/viewer/lib/": lib,
        "/data/": data,
    }
    handler = type("Handler", (_Handler,), {"routes": routes})
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(handler))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


PAGE = """
  await page.setViewportSize({ width: cfg.size, height: cfg.size });
  res.states = {};
  for (const shot of cfg.shots) {
    await page.goto(shot.url);
    await page.waitForFunction(() => window.prt !== undefined, null, { timeout: 60000 });
    if (shot.turn) {
      // The mesh turned by Ry(turn) about its bounding centre (which the camera looks at) and the light by the
      // same yaw (rot=): the whole scene turned, as prtkit render's camera turned the other way.
      await page.evaluate((a) => {
        const m = window.prt.object, c = window.prt.centre;
        m.rotation.y = (a * Math.PI) / 180;
        m.position.copy(c).sub(c.clone().applyEuler(m.rotation));
      }, shot.turn);
    }
    // Three animation frames: the light of the page's rot= set and drawn.
    await page.evaluate(() => new Promise((done) => {
      let n = 0;
      const tick = () => (++n >= 3 ? done() : requestAnimationFrame(tick));
      requestAnimationFrame(tick);
    }));
    await page.locator("canvas").screenshot({ path: join(cfg.out, `${shot.name}.png`) });
    res.states[shot.name] = await page.evaluate(() => ({
      kind: window.prt.kind(), time: window.prt.mixer?.time, terms: window.prt.terms?.(), order: window.prt.order,
      channels: window.prt.channels, sets: window.prt.sets,
      isMesh: window.prt.mesh.isMesh, material: window.prt.mesh.material.type,
      canvas: [document.querySelector("canvas").width, document.querySelector("canvas").height],
    }));
  }
"""


def test_example_page_is_about_ten_lines():
    """The user code of the example (its module script, comments and blank lines aside) stays short."""
    html = EXAMPLE.read_text()
    script = re.search(r'<script type="module">(.*?)</script>', html, re.S).group(1)
    lines = [ln for ln in script.splitlines() if ln.strip() and not ln.strip().startswith("//")]
    assert 10 <= len(lines) <= 20, lines
    assert 'from "prtkit-three"' in script and "loadPrtkit(" in script and "setLight(" in script


@needs_page
def test_three_module_example_renders_like_prtkit_render(site, server):
    t, data, _ = site
    # (reference, bake, light, light rotation, camera yaw, extra prtkit render arguments)
    jobs = (
        [(name, bake, light, rot, 30, []) for name, bake, light, rot in SHOTS + [UNTURNED]]
        + [(name, bake, light, (0, 0, 0), 30 - turn, []) for name, bake, light, turn in TURNED]
        + [(name, "tube.glb", light, (rot[0] - turn, *rot[1:]), 30 - turn, ["--time", str(time)])
           for name, light, rot, time, turn in LDPRT]
        + [("ldprt_sun_t10_rot", "tube.glb", "sun.json", (60, 20, 0), 30, ["--time", "1.0"])]
        + [(name, "wavelet.glb", "venice.exr", (rot[0] - turn, *rot[1:]), 30 - turn,
            ["--terms", str(k), "--weighting", "area"]) for name, rot, k, turn in WAVELET]
    )  # fmt: skip
    for name, bake, light, rot, yaw, extra in jobs:
        _prtkit(["render", data / bake, "--light", data / light, f"--camera={yaw},15",
                 f"--rotate-light={','.join(map(str, rot))}", *extra, "--background", "0,0,0",
                 "--size", f"{SIZE}x{SIZE}", "-q", "-o", t / f"ref_{name}.png"])  # fmt: skip
    shots = [
        {"name": name, "url": f"{server}/viewer/examples/three-prt.html?model=/data/{bake}&light=/data/{light}"
         f"&rot={','.join(map(str, rot))}"}
        for name, bake, light, rot in SHOTS
    ] + [
        {"name": name, "turn": turn,
         "url": f"{server}/viewer/examples/three-prt.html?model=/data/{bake}&light=/data/{light}&rot={turn},0,0"}
        for name, bake, light, turn in TURNED
    ] + [
        {"name": name, "turn": turn,
         "url": f"{server}/viewer/examples/three-prt.html?model=/data/tube.glb&light=/data/{light}"
         f"&rot={','.join(map(str, rot))}&time={time}"}
        for name, light, rot, time, turn in LDPRT
    ] + [
        {"name": name, "turn": turn,
         "url": f"{server}/viewer/examples/three-prt.html?model=/data/wavelet.glb&light=/data/venice.exr"
         f"&rot={','.join(map(str, rot))}&terms={k}"}
        for name, rot, k, turn in WAVELET
    ]  # fmt: skip
    res = run_page(PAGE, {"shots": shots, "size": SIZE}, t, "three_module", timeout=240)
    st = res["states"]
    assert st["diffuse_env"]["kind"] == "diffuse" and st["cpca_env_rot"]["kind"] == "cpca", st
    assert st["glossy_sun"]["kind"] == "glossy" and st["texture_env_rot"]["kind"] == "texture", st
    assert all(s["isMesh"] and s["material"] == "RawShaderMaterial" for s in st.values()), st
    assert all(s["order"] == 3 for n, s in st.items() if not n.startswith("wavelet")), st
    assert st["wavelet_k60_turned"]["kind"] == "wavelet" and st["wavelet_k60_turned"]["terms"] == 60, st
    assert all(s["canvas"] == [SIZE, SIZE] for s in st.values()), st
    assert st["ldprt_env_t10"]["kind"] == "ldprt" and st["ldprt_env_t10"]["time"] == 1.0, st
    assert st["diffuse_env"]["channels"] == 3 and st["glossy_sun"]["channels"] == 1, st
    stats = {}
    for name, *_ in SHOTS + TURNED + LDPRT + WAVELET:
        a, b = read_png(t / f"{name}.png"), read_png(t / f"ref_{name}.png")
        assert a.shape == b.shape, (a.shape, b.shape)
        d = np.abs(a - b).max(axis=2)
        obj = (a.max(axis=2) > 0) | (b.max(axis=2) > 0)  # drawn over black: the object's pixels in either
        stats[name] = tuple(
            round(x, 3)
            for x in (float(d[obj].mean()), float(np.percentile(d[obj], 99)), float(d[~obj].mean()),
                      float(b[obj].mean()), float(obj.mean()))
        )  # fmt: skip
    print(f"\nthree.js module vs prtkit render (8-bit over the object: mean, p99; background mean; "
          f"reference mean; object share): {stats}")  # fmt: skip
    for name, (mean, p99, bg, ref_mean, share) in stats.items():
        assert ref_mean > 20 and share > 0.1, f"{name}: the reference is dark or empty ({ref_mean}, {share})"
        assert mean < MEAN_TOL and p99 < P99_TOL and bg < BG_TOL, f"{name}: {stats[name]} (in {t})"
    # The light's rotation shows: the page's turned sun differs from prtkit render's unturned one, far beyond the
    # tolerance.
    a, b = read_png(t / "diffuse_sun_rot.png"), read_png(t / "ref_diffuse_sun.png")
    assert np.abs(a - b).max(axis=2).mean() > 3 * MEAN_TOL
    # And the pose: the page's tube at 0.3 s differs in shape from prtkit render's at 1.0 s (the time is not ignored).
    a, b = read_png(t / "ldprt_sun_t03_rot.png"), read_png(t / "ref_ldprt_sun_t10_rot.png")
    assert ((a.max(axis=2) > 0) != (b.max(axis=2) > 0)).mean() > 0.02


PROBE_PAGE = """
  await page.setViewportSize({ width: 128, height: 128 });
  await page.goto(cfg.url);
  await page.waitForFunction(() => window.probes !== undefined, null, { timeout: 60000 });
  await page.evaluate(() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done))));
  res.ball = await page.evaluate(() => {
    // After a frame: the ball where the example's loop moved it and drew it, re-shaded there (onBeforeRender).
    return new Promise((done) => requestAnimationFrame(() => {
      const g = window.ball.geometry;
      done({
        moved: window.ball.position.toArray(),
        local: Array.from(g.getAttribute("position").array),
        normals: Array.from(g.getAttribute("normal").array),
        colours: Array.from(g.getAttribute("aColor").array),
        material: window.ball.material.type,
      });
    }));
  });
  res.points = await page.evaluate((c) => Array.from(window.probes.irradianceOf(c.points, c.normals)), cfg);
  res.one = await page.evaluate((c) => window.probes.irradianceAt(c.points.slice(0, 3), c.normals.slice(0, 3)), cfg);
  res.kind = await page.evaluate(() => window.probes.kind());
"""


@needs_page
def test_probe_grid_lights_a_users_mesh_as_python(site, server):
    """PrtkitProbeGrid (three-probes.html): irradianceAt / irradianceOf and a moving mesh's shading against
    prtkit.kinds.probes.probe_irradiance of the same light (turned by the page's rot=) relit in Python."""
    t, data, _ = site
    floor = grid_plane(8, 4.0)
    box = trimesh.creation.box((0.8, 0.8, 0.8))
    crate = finish_mesh("crate", np.asarray(box.vertices) + [0.5, 0.4, 0.0], np.asarray(box.faces))
    pos, faces, _ = combine([floor, crate])
    bake = bake_probes(finish_mesh("room", pos, faces), (4, 2, 4), bounds=((-2, 0.05, -2), (2, 1.5, 2)), order=3,
                       rays=64)  # fmt: skip
    save_bake(data / "probes.glb", bake)
    save_light(data / "sky.json", constant(0.3, 3) + directional([0.5, 1.0, 0.2], 2.0, order=3))
    rot = (70, 15, 0)
    rng = np.random.default_rng(0)
    points = rng.uniform((-1.9, 0.1, -1.9), (1.9, 1.45, 1.9), (40, 3))
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    cfg = {
        "url": f"{server}/viewer/examples/three-probes.html?grid=/data/probes.glb&light=/data/sky.json"
        f"&rot={','.join(map(str, rot))}",
        "points": points.ravel().tolist(),
        "normals": normals.ravel().tolist(),
    }
    res = run_page(PROBE_PAGE, cfg, t, "three_probes", timeout=120)
    assert res["kind"] == "probes" and res["ball"]["material"] == "RawShaderMaterial", res
    grid = load_probes_glb(data / "probes.glb")  # what the page reads: float32 positions and depth
    incident = relight_probes(grid, rotate(load_light(data / "sky.json"), euler_yxz(*rot)))
    ref = probe_irradiance(grid, incident, points, normals)
    got = np.asarray(res["points"]).reshape(-1, 3)
    scale = np.abs(ref).max()
    assert scale > 0.1 and np.abs(got - ref).max() < 1e-4 * scale, np.abs(got - ref).max() / scale
    assert np.abs(np.asarray(res["one"]) - ref[0]).max() < 1e-4 * scale
    ball = res["ball"]
    # The moving ball: albedo 0.8 x E / pi at its world vertices (a translation: normals unchanged), off the centre.
    assert abs(ball["moved"][0]) > 1e-3, ball["moved"]
    world = np.asarray(ball["local"]).reshape(-1, 3) + ball["moved"]
    n = np.asarray(ball["normals"]).reshape(-1, 3)
    want = 0.8 * probe_irradiance(grid, incident, world, n / np.linalg.norm(n, axis=1, keepdims=True)) / np.pi
    colours = np.asarray(ball["colours"]).reshape(-1, 3)
    assert np.abs(colours - want).max() < 1e-4 * np.abs(want).max(), np.abs(colours - want).max()


#: A dynamic scene (`prtkit animate SCENE.glb -o scene.glb`; test_viewer_dynamic.py's, smaller): a floor, a moving
#: ball, a turning box and a point light, shaded with blocker spheres (OL) and with shadow fields.  ``prtkit render``
#: does not draw dynamic scenes, so the module's per-vertex radiance (PrtkitDynamic.radiance(), after the example
#: page drew the pose of its time=) is compared with ``prtkit animate ... -o OUT.npz`` (shade_frame) at that time.
DYN_TIMES = [0.0, 0.5, 1.0]  # --frames 3 --fps 2
DYN_ROT = (60, 20, 0)
DYN_TURN = 40

DYNAMIC_PAGE = """
  await page.setViewportSize({ width: 128, height: 128 });
  res.shots = {};
  for (const shot of cfg.shots) {
    await page.goto(shot.url);
    await page.waitForFunction(() => window.prt !== undefined, null, { timeout: 60000 });
    if (shot.turn) {
      await page.evaluate((a) => {
        const m = window.prt.object, c = window.prt.centre;
        m.rotation.y = (a * Math.PI) / 180;
        m.position.copy(c).sub(c.clone().applyEuler(m.rotation));
      }, shot.turn);
    }
    await page.evaluate(() => new Promise((done) => {
      let n = 0;
      const tick = () => (++n >= 3 ? done() : requestAnimationFrame(tick));
      requestAnimationFrame(tick);
    }));
    await page.locator("canvas").screenshot({ path: join(cfg.out, `${shot.name}.png`) });
    res.shots[shot.name] = await page.evaluate(() => {
      const r = window.prt.radiance();
      return { kind: window.prt.kind(), method: window.prt.method, time: r.time, duration: window.prt.duration,
               meshes: window.prt.meshes.length, material: window.prt.mesh.material.type,
               radiance: Array.from(r.radiance), positions: Array.from(r.positions) };
    });
  }
"""


@pytest.fixture(scope="module")
def dynamic_site(site):
    from meshes import icosphere
    from prtkit.io.gltf_scene import NodeSpec, scene_glb

    t, data, _ = site
    plane, ball = grid_plane(8, 4.0), icosphere(1, 0.5)
    box = trimesh.creation.box((0.5, 0.8, 0.5))
    q = [[0, np.sin(a / 2), 0, np.cos(a / 2)] for a in (0.0, 1.0, 2.0)]
    lamp = {"type": "point", "color": [1.0, 0.8, 0.6], "intensity": 4.0}
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 0.6, 0.3), translation=(-1, 1.0, 0),
                 times=np.array([0.0, 1.0]), translations=[[-1, 1.0, 0], [0.3, 1.0, 0.4]]),
        NodeSpec("box", np.asarray(box.vertices), np.asarray(box.faces), color=(0.5, 0.8, 1),
                 translation=(0.6, 0.45, 0), times=np.array([0.0, 0.5, 1.0]), rotations=q),
        NodeSpec("lamp", light=lamp, translation=(0, 2.5, 0), times=np.array([0.0, 1.0]),
                 translations=[[0.0, 2.5, 0.0], [2.0, 2.0, 1.0]]),
    ]  # fmt: skip
    (t / "scene.glb").write_bytes(scene_glb(specs))
    sky = constant(0.3, 3) + directional([0.4, 1.0, 0.3], 2.0, order=3)
    save_light(data / "sky.json", sky)
    save_light(t / "sky_rot.json", rotate(sky, euler_yxz(*DYN_ROT)))
    common = ["--order", "3", "--spheres", "1", "--rays", "32", "--mode", "unshadowed", "--frames", "3", "--fps", "2"]
    for shadows in ("spheres", "fields"):
        runs = ((data / f"dyn_{shadows}.glb", data / "sky.json"), (t / f"dyn_{shadows}.npz", data / "sky.json"),
                (t / f"dyn_{shadows}_rot.npz", t / "sky_rot.json"))  # fmt: skip
        for out, light in runs:
            args = ["animate", t / "scene.glb", "--light", light, *common, "--shadows", shadows, "-o", out]
            _prtkit(args)
    return t, data, plane


@needs_page
def test_three_module_shades_a_dynamic_scene_as_prtkit_animate(dynamic_site, server):
    """PrtkitDynamic through loadPrtkit and the example page: the radiance of every vertex at time= (and with the
    light turned by rot=, and with the whole group and light turned in the scene) against prtkit animate's frames."""
    t, data, plane = dynamic_site
    shots = []
    for shadows in ("spheres", "fields"):
        url = f"{server}/viewer/examples/three-prt.html?model=/data/dyn_{shadows}.glb&light=/data/sky.json"
        shots += [{"name": f"dyn_{shadows}_t{f}", "url": f"{url}&time={time}"} for f, time in enumerate(DYN_TIMES)]
        shots.append({"name": f"dyn_{shadows}_rot", "url": f"{url}&time=1&rot={','.join(map(str, DYN_ROT))}"})
        shots.append({"name": f"dyn_{shadows}_turned", "turn": DYN_TURN, "url": f"{url}&time=0.5&rot={DYN_TURN},0,0"})
    res = run_page(DYNAMIC_PAGE, {"shots": shots}, t, "three_dynamic", timeout=300)["shots"]
    errs = {}
    for shadows, method in (("spheres", "ol"), ("fields", "fields")):
        with np.load(t / f"dyn_{shadows}.npz") as z, np.load(t / f"dyn_{shadows}_rot.npz") as zr:
            ref, ref_pos, times, ref_rot = z["radiance"], z["positions"], z["times"], zr["radiance"]
        assert np.allclose(times, DYN_TIMES)
        cases = [(f"dyn_{shadows}_t{f}", ref[f], ref_pos[f]) for f in range(len(DYN_TIMES))]
        cases += [(f"dyn_{shadows}_rot", ref_rot[-1], ref_pos[-1]), (f"dyn_{shadows}_turned", ref[1], None)]
        for name, want, want_pos in cases:
            s = res[name]
            assert s["kind"] == "dynamic" and s["method"] == method and s["meshes"] == 3, s
            assert s["duration"] == 1.0 and s["material"] == "RawShaderMaterial", s
            got = np.asarray(s["radiance"]).reshape(-1, 3)
            assert got.shape == want.shape, (got.shape, want.shape)
            pos = np.asarray(s["positions"]).reshape(-1, 3)
            if want_pos is not None:
                assert np.abs(pos - want_pos).max() < 1e-5, name
            else:  # the group turned in the scene: its world positions turned with it, the radiance not
                assert np.abs(pos - ref_pos[1]).max() > 0.5, name
            errs[name] = float(np.abs(got - want).max() / np.abs(want).max())
            png = read_png(t / f"{name}.png")
            assert (png.max(axis=2) > 0).mean() > 0.1 and png.mean() > 5, f"{name}: the picture is dark or empty"
        assert np.abs(ref[0] - ref[2]).max() > 0.05 * np.abs(ref).max(), "the animation changed nothing"
        assert np.abs(ref[-1] - ref_rot[-1]).max() > 0.05 * np.abs(ref).max(), "the light's turn changed nothing"
    print(f"\nthree.js module vs prtkit animate (max |dB| / max B): {errs}")
    assert max(errs.values()) < 1e-4, errs
    # The floor is shadowed by the ball under it (the pose, not only the light, reaches the shading).
    floor = np.asarray(res["dyn_spheres_t0"]["radiance"]).reshape(-1, 3)[: plane.n_vertices, 0]
    assert floor.min() < 0.9 * np.median(floor)
