"""The viewer as a newcomer meets it (issue 29; docs/viewer.md "The panel", "Files and lights", "Slow machines").

Headless Chromium (tests/browser.py) on small bakes written here:

* the panel collapses (a button, remembered in localStorage) and at 800x500 fits the window (it scrolls;
  no element runs past its edges, the readouts and the Transfer labels fit); collapsed by default at
  1024x768, open on a wide window;
* each kind's page (SH diffuse, glossy, wavelet, dynamic) shows its own help naming its controls, with
  the keyboard shortcuts;
* the wavelet K slider is logarithmic (steps of 1-2 near 200) with a number box;
* an .hdr dropped on the page or picked with "open map..." lights the bake: the pixels change and the
  page's SH projection equals prtkit.lights.project_environment of the same file;
* auto exposure (key A) on the bundled lebombo map cuts the share of blown-out pixels;
* a drag in a dynamic scene moves the ball on the floor plane (its height kept), alt+drag keeps it above
  the floor, and the draggable under the pointer is picked (not the floor);
* under a slow-frame stub (?slowframe=MS) the resolution drops while dragging, says so, and comes back;
* the screenshot key downloads a PNG, and the copied view URL reproduces the view.
"""

from __future__ import annotations

import base64

import numpy as np
import pytest
import trimesh

from browser import needs_browser, run_page
from hostile import run_prtkit
from meshes import grid_plane, icosphere
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.images import write_image
from prtkit.kinds.registry import save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.lights import load_environment, project_environment
from prtkit.lights.analytic import constant
from prtkit.lights.io import save_light
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions

HDRI = hdri_dir() / "venice_sunset_512.exr"
ORDER = 3

pytestmark = needs_browser

# Page helpers: pixel statistics of the canvas and the panel's layout, evaluated in the page.
HELPERS = """
  const stats = (page) => page.evaluate(() => {
    const c = document.querySelector("#stage canvas");
    const t = document.createElement("canvas");
    t.width = c.width; t.height = c.height;
    const g = t.getContext("2d");
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, t.width, t.height).data;
    let bright = 0, sum = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.max(d[i], d[i + 1], d[i + 2]) >= 250) bright++;
      sum += d[i] + d[i + 1] + d[i + 2];
    }
    return { bright: bright / (d.length / 4), mean: sum / (0.75 * d.length), w: t.width, h: t.height };
  });
  const layout = (page) => page.evaluate(() => {
    const panel = document.getElementById("panel"), pr = panel.getBoundingClientRect();
    const bad = [];
    for (const el of panel.querySelectorAll("*")) {
      if (el.offsetParent === null && el.tagName !== "OPTION") continue;
      if (el.tagName === "OPTION") continue;
      const r = el.getBoundingClientRect();
      if (r.width === 0) continue;
      if (r.right > pr.right + 1 || r.left < pr.left - 1) bad.push(`${el.tagName}#${el.id}: ${r.left}..${r.right}`);
      const text = el.tagName === "OUTPUT" || el.id === "fps";
      if (text && el.scrollWidth > el.clientWidth + 1) bad.push(`${el.id} text overflows`);
    }
    const sel = document.getElementById("set"), g = document.createElement("canvas").getContext("2d");
    g.font = getComputedStyle(sel).font;
    const labels = [...sel.options].map((o) => [o.text, g.measureText(o.text).width]);
    const tooWide = sel.offsetParent === null ? [] : labels.filter(([, w]) => w > sel.clientWidth - 20);
    return { panel: [pr.left, pr.top, pr.right, pr.bottom], vw: innerWidth, vh: innerHeight, bad, labels, tooWide,
      scrolls: panel.scrollHeight > panel.clientHeight,
      collapsed: document.body.classList.contains("panel-collapsed") };
  });
  const help = (page) => page.evaluate(() => document.getElementById("help").textContent);
  const dropFile = (page, name, b64) => page.evaluate(([name, b64]) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const dt = new DataTransfer();
    dt.items.add(new File([bytes], name));
    const drop = new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true });
    document.querySelector("#stage canvas").dispatchEvent(drop);
  }, [name, b64]);
  const source = (page, s) => page.waitForFunction((s) => window.prtkit.state().source === s, s, { timeout: 20000 });
"""


def _small_hdr(path, seed):
    """A 32x16 equirect .hdr: a bright warm patch on a dim sky (different per seed)."""
    rng = np.random.default_rng(seed)
    img = np.full((16, 32, 3), 0.2, np.float32) + rng.uniform(0, 0.1, (16, 32, 3)).astype(np.float32)
    x = 4 + 8 * seed
    img[3:7, x : x + 6] = [6.0, 3.0, 1.0] if seed == 0 else [0.5, 1.0, 5.0]
    write_image(path, img)
    return path


@pytest.fixture(scope="module")
def bakes(tmp_path_factory):
    t = tmp_path_factory.mktemp("viewer_ux")
    trimesh.creation.icosphere(subdivisions=2, radius=1.0).export(t / "ball.ply")
    for name, extra in (("sh.glb", ["--store-all"]), ("glossy.glb", ["--material", "glossy", "--mode", "shadowed"])):
        r = run_prtkit(["bake", t / "ball.ply", "-o", t / name, "--order", str(ORDER), "--rays", "16", *extra])
        assert r.returncode == 0, r.stderr
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    ground = grid_plane(n=8, size=3.0, y=-0.6)
    pos = np.vstack([ball.vertices, ground.positions])
    faces = np.vstack([ball.faces, ground.faces + len(ball.vertices)])
    wave = bake_wavelet_mesh(finish_mesh("scene", pos, faces), BakeOptions(mode="shadowed"), cube_size=8, bits=8)
    save_bake(t / "wave.glb", wave)
    plane, sphere = grid_plane(8, 4.0), icosphere(1, 0.5)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", sphere.positions, sphere.faces, color=(1, 0.6, 0.3), translation=(0, 1.0, 0)),
        NodeSpec("lamp", light={"type": "point", "color": [1.0, 0.9, 0.5], "intensity": 3.0},
                 translation=(1.5, 2.0, 0)),
    ]  # fmt: skip
    (t / "scene.glb").write_bytes(scene_glb(specs))
    save_light(t / "const.json", constant(1.0, 4))
    r = run_prtkit(["animate", t / "scene.glb", "--light", t / "const.json", "--order", "4", "--spheres", "1",
                    "--rays", "16", "--mode", "unshadowed", "-o", t / "dyn.glb"])  # fmt: skip
    assert r.returncode == 0, r.stderr
    _small_hdr(t / "small.hdr", 0)
    _small_hdr(t / "other.hdr", 1)
    return t


SH_PAGE = """
  (res.t ??= []).push(Date.now());
  // 1. The panel at 800x500: collapsed by default (no room beside the model), opened by its button, fits.
  await page.setViewportSize({ width: 800, height: 500 });
  await page.goto(cfg.sh);
  await ready(page);
  res.collapsed = await layout(page);
  await page.click("#panel-toggle");
  res.open = await layout(page);
  res.stored = await page.evaluate(() => localStorage.getItem("prtkit.viewer.panel"));
  await page.reload();
  await ready(page);
  res.reopened = await layout(page);
  res.helpSh = await help(page);
  await page.evaluate(() => localStorage.clear());
  await page.setViewportSize({ width: 1024, height: 768 });
  await page.reload();
  await ready(page);
  res.at1024 = await layout(page);
  await page.setViewportSize({ width: 1600, height: 800 });
  await page.reload();
  await ready(page);
  res.at1600 = await layout(page);
  await page.setViewportSize({ width: 640, height: 480 });
  await page.evaluate(() => localStorage.clear());

  (res.t ??= []).push(Date.now());
  // 2. A dropped .hdr and a picked one light the bake.
  await page.goto(cfg.sh + "&size=160x160&camera=30,15");
  await ready(page);
  res.beforeDrop = await stats(page);
  await dropFile(page, "small.hdr", cfg.hdrB64);
  await source(page, "drop:small.hdr");
  await page.evaluate(() => window.prtkit.frame());
  res.afterDrop = await stats(page);
  res.dropState = await page.evaluate(() => window.prtkit.state());
  await page.setInputFiles("#envfile", cfg.other);
  await source(page, "drop:other.hdr");
  await page.evaluate(() => window.prtkit.frame());
  res.afterPick = await stats(page);
  res.envOptions = await page.$$eval("#env option", (os) => os.map((o) => o.value));
  await page.evaluate(() => window.prtkit.setEnvironment("user"));
  res.backState = await page.evaluate(() => window.prtkit.state());

  (res.t ??= []).push(Date.now());
  // 3. Auto exposure on lebombo (key A).
  await page.goto(cfg.sh.replace("env=user", "env=lebombo_512") + "&size=160x160&camera=30,15");
  await ready(page);
  await page.evaluate(() => window.prtkit.frame());
  res.lebombo0 = await stats(page);
  await page.keyboard.press("a");
  await page.waitForFunction(() => window.prtkit.state().exposure !== 0);
  await page.evaluate(() => window.prtkit.frame());
  res.lebomboAuto = await stats(page);
  res.autoEv = await page.evaluate(() => window.prtkit.state().exposure);

  (res.t ??= []).push(Date.now());
  // 4. Slow frames: the resolution drops while dragging, and comes back.
  await page.goto(cfg.sh + "&slowframe=120");
  await ready(page);
  res.slowBefore = await page.evaluate(() => [window.prtkitTools.resolutionScale(), window.prtkit.state().canvas]);
  await page.mouse.move(400, 240);
  await page.mouse.down();
  for (let i = 1; i <= 8; i++) await page.mouse.move(400 + 10 * i, 240);
  await page.waitForTimeout(300);
  await page.mouse.move(480, 250);
  res.slowDuring = await page.evaluate(() => [window.prtkitTools.resolutionScale(), window.prtkit.state().canvas,
    document.getElementById("notice").hidden ? "" : document.getElementById("notice").textContent]);
  await page.mouse.up();
  await page.waitForFunction(() => window.prtkitTools.resolutionScale() === 1, null, { timeout: 10000 });
  await page.evaluate(() => window.prtkit.frame());
  res.slowAfter = await page.evaluate(() => [window.prtkitTools.resolutionScale(), window.prtkit.state().canvas,
    document.getElementById("notice").hidden]);

  (res.t ??= []).push(Date.now());
  // 5. Screenshot (key S) and the view URL.
  await page.goto(cfg.sh + "&size=128x96");
  await ready(page);
  const [dl] = await Promise.all([page.waitForEvent("download"), page.keyboard.press("s")]);
  res.download = dl.suggestedFilename();
  await dl.saveAs(cfg.out + "/shot.png");
  await page.evaluate(() => window.prtkit.setCamera(40, 20, 3));
  await page.evaluate(() => window.prtkit.setLightRotation(30, 10, 0));
  await page.evaluate(() => window.prtkit.setSet("unshadowed"));
  await page.evaluate(() => window.prtkit.setExposure(-1));
  res.urlFrom = await page.evaluate(() => window.prtkit.state());
  res.url = await page.evaluate(() => window.prtkitTools.viewUrl());
  await page.goto(res.url);
  await ready(page);
  res.urlTo = await page.evaluate(() => window.prtkit.state());

  (res.t ??= []).push(Date.now());
  // 6. The glossy page's help.
  await page.goto(cfg.glossy);
  await ready(page);
  res.helpGlossy = await help(page);
  res.t.push(Date.now());
"""


@pytest.fixture(scope="module")
def sh_page(bakes):
    t = bakes
    sh, glossy = vs.ViewerServer(t / "sh.glb", HDRI, port=0), vs.ViewerServer(t / "glossy.glb", HDRI, port=0)
    with sh.start() as srv, glossy.start() as gsrv:
        cfg = {"sh": srv.page_url(), "glossy": gsrv.page_url(), "other": str(t / "other.hdr"),
               "hdrB64": base64.b64encode((t / "small.hdr").read_bytes()).decode()}  # fmt: skip
        res = run_page(HELPERS + SH_PAGE, cfg, t, "ux_sh", timeout=180)
        print("SH page steps (s):", np.diff(res["t"]) / 1000)
        return res, t


def _fits(lay):
    left, top, right, bottom = lay["panel"]
    return left >= 0 and top >= 0 and right <= lay["vw"] and bottom <= lay["vh"] and not lay["bad"]


def test_panel_collapses_remembers_and_fits_at_800x500(sh_page):
    res, _ = sh_page
    assert res["collapsed"]["collapsed"] and _fits(res["collapsed"]), res["collapsed"]
    assert not res["open"]["collapsed"] and _fits(res["open"]), res["open"]
    assert res["open"]["scrolls"], res["open"]  # taller than 500 px: it scrolls instead of running off
    assert not res["open"]["tooWide"] and len(res["open"]["labels"]) == 2, res["open"]["labels"]
    assert res["stored"] == "open" and not res["reopened"]["collapsed"]
    assert res["at1024"]["collapsed"] and not res["at1600"]["collapsed"] and _fits(res["at1600"])


def test_help_differs_per_kind_and_lists_shortcuts(sh_page, wavelet_page, dynamic_page):
    sh, glossy = sh_page[0]["helpSh"], sh_page[0]["helpGlossy"]
    wave, dyn = wavelet_page["help"], dynamic_page["help"]
    assert len({sh, glossy, wave, dyn}) == 4
    assert "Diffuse PRT" in sh and "interreflected" in sh
    assert "view-dependent" in glossy and "orbit" in glossy
    assert "K (wavelet terms" in wave and "logarithmic" in wave
    assert "Drag a ball" in dyn and "lamp" in dyn and "yellow" in dyn and "above the floor" in dyn
    assert "Space" in dyn and "play / pause" in dyn
    for h in (sh, glossy, wave, dyn):
        assert "screenshot (PNG)" in h and "copy the view URL" in h and "show / hide this panel" in h


def test_dropped_and_picked_hdr_light_the_bake(sh_page):
    res, t = sh_page
    assert res["dropState"]["source"] == "drop:small.hdr"
    assert abs(res["afterDrop"]["mean"] - res["beforeDrop"]["mean"]) > 5, (res["beforeDrop"], res["afterDrop"])
    assert abs(res["afterPick"]["mean"] - res["afterDrop"]["mean"]) > 2, (res["afterDrop"], res["afterPick"])
    assert {"drop:small.hdr", "drop:other.hdr", "env:user"} <= set(res["envOptions"])
    assert res["backState"]["source"] == "env:user"
    # The page's projection of the dropped map equals prtkit's (load_environment + project_environment).
    ref = project_environment(load_environment(t / "small.hdr"), ORDER)
    got = np.asarray(res["dropState"]["lightCoeffs"]).reshape(-1, 3)
    assert np.abs(got - ref).max() < 1e-4 * np.abs(ref).max(), (got, ref)


def test_auto_exposure_tames_a_blown_out_map(sh_page):
    res, _ = sh_page
    b0, b1 = res["lebombo0"]["bright"], res["lebomboAuto"]["bright"]
    print(f"lebombo: {100 * b0:.0f} % of pixels >= 250 at 0 EV, {100 * b1:.0f} % at auto {res['autoEv']} EV")
    assert res["autoEv"] < 0 and b0 > 0.3 and b1 < b0 / 3, (b0, b1, res["autoEv"])


def test_resolution_drops_on_slow_frames_while_dragging(sh_page):
    res, _ = sh_page
    (s0, c0), (s1, c1, notice), (s2, c2, hidden) = res["slowBefore"], res["slowDuring"], res["slowAfter"]
    assert s0 == 1 and c0 == [640, 480]
    assert s1 < 1 and c1[0] < 640 and "resolution lowered" in notice, res["slowDuring"]
    assert s2 == 1 and c2 == [640, 480] and hidden


def test_screenshot_downloads_a_png_and_the_view_url_reproduces_the_view(sh_page):
    import imageio.v3 as iio

    res, t = sh_page
    assert res["download"] == "model.png"
    assert np.asarray(iio.imread(t / "shot.png")).shape[:2] == (96, 128)
    a, b = res["urlFrom"], res["urlTo"]
    assert np.allclose(a["camera"], b["camera"], atol=1e-3), (a["camera"], b["camera"], res["url"])
    assert b["rot"] == [30, 10, 0] and b["exposure"] == -1 and b["set"] == "unshadowed" and b["source"] == "env:user"


WAVELET_PAGE = """
  await page.goto(cfg.url);
  await ready(page);
  res.help = await help(page);
  res.M = 6 * 8 * 8;
  const setSlider = (s) => page.evaluate((s) => {
    const i = document.getElementById("terms");
    i.value = String(s);
    i.dispatchEvent(new Event("input"));
    return window.prtkit.state().terms;
  }, s);
  res.slider = [];
  for (const s of [0, 1000, 880, 887, 888, 889, 890, 891, 500]) res.slider.push([s, await setSlider(s)]);
  res.box = await page.evaluate(() => {
    const b = document.getElementById("terms-box");
    b.value = "37";
    b.dispatchEvent(new Event("change"));
    return [window.prtkit.state().terms, Number(document.getElementById("terms").value)];
  });
  await page.evaluate(() => window.prtkit.setTerms(200));
  res.before = await stats(page);
  await page.setInputFiles("#envfile", cfg.hdr);
  await source(page, "drop:small.hdr");
  await page.evaluate(() => window.prtkit.setLightRotation(0, 0, 0));
  res.after = await stats(page);
  res.readout = await page.evaluate(() => document.getElementById("fps").textContent);
"""


@pytest.fixture(scope="module")
def wavelet_page(bakes):
    t = bakes
    with vs.ViewerServer(t / "wave.glb", HDRI, port=0).start() as srv:
        cfg = {"url": srv.page_url(size="160x160", camera="30,20"), "hdr": str(t / "small.hdr")}
        return run_page(HELPERS + WAVELET_PAGE, cfg, t, "ux_wavelet", timeout=120)


def test_wavelet_k_slider_is_logarithmic_with_a_box(wavelet_page):
    res = wavelet_page
    m = res["M"]
    got = dict(res["slider"])
    assert got[0] == 1 and got[1000] == m
    assert got[500] == round(np.sqrt(m))  # the middle of a log scale
    near = [got[s] for s in (887, 888, 889, 890, 891)]
    assert 190 <= near[0] <= 210 and all(0 <= b - a <= 2 for a, b in zip(near, near[1:])), near
    assert res["box"][0] == 37 and res["box"][1] == round(1000 * np.log(37) / np.log(m))
    assert abs(res["after"]["mean"] - res["before"]["mean"]) > 2, (res["before"], res["after"])
    assert "fps" in res["readout"] and "relight" in res["readout"], res["readout"]


DYNAMIC_PAGE = """
  await page.goto(cfg.url);
  await ready(page);
  res.help = await help(page);
  const ball = () => page.evaluate(() => window.prtkit.radiance().positions);
  const [x, y] = await page.evaluate(() => window.prtkit.screenOf(1));
  res.picked = await page.evaluate(([x, y]) => [window.prtkit.pickAt(x, y), window.prtkit.pickAt(x, y + 70)], [x, y]);
  const drag = async (dx, dy) => {
    await page.mouse.move(x, y);
    await page.mouse.down();
    await page.mouse.move(x + dx, y + dy, { steps: 5 });
    await page.mouse.up();  // applied on pointerup (dynamic_drag.ts); setLightRotation waits for its shading
    await page.evaluate(() => window.prtkit.setLightRotation(0, 0, 0));
  };
  await drag(40, 50); // toward the camera and down the screen: stays at its height on the floor plane
  res.dragged = await ball();
  const [x2, y2] = await page.evaluate(() => window.prtkit.screenOf(1));
  await page.keyboard.down("Alt");
  await page.mouse.move(x2, y2);
  await page.mouse.down();
  await page.mouse.move(x2, y2 + 150, { steps: 5 });
  await page.mouse.up();
  await page.keyboard.up("Alt");
  await page.evaluate(() => window.prtkit.setLightRotation(0, 0, 0));  // waits for the shading of this state
  res.lowered = await ball();
"""


@pytest.fixture(scope="module")
def dynamic_page(bakes):
    t = bakes
    with vs.ViewerServer(t / "dyn.glb", t / "const.json", port=0).start() as srv:
        cfg = {"url": srv.page_url(size="256x256", camera="30,25", loop=0, time=0)}
        return run_page(HELPERS + DYNAMIC_PAGE, cfg, t, "ux_dynamic", timeout=120)


def test_drag_moves_on_the_floor_plane_and_stays_above_the_floor(dynamic_page):
    res = dynamic_page
    assert res["picked"][0] == 1 and res["picked"][1] is None, res["picked"]  # the ball; the floor is not draggable
    n_floor = 9 * 9
    p = np.asarray(res["dragged"]).reshape(-1, 3)[n_floor : n_floor + 42]  # icosphere(1): 42 vertices
    c = p.mean(axis=0)
    assert abs(c[1] - 1.0) < 1e-4 and np.hypot(c[0], c[2]) > 0.3, c  # moved, height kept
    q = np.asarray(res["lowered"]).reshape(-1, 3)[n_floor : n_floor + 42]
    assert q[:, 1].min() >= -1e-4 and q.mean(axis=0)[1] < 0.9, q.mean(axis=0)  # lowered, not under the floor
