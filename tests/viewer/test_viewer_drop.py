"""Another bake dropped on the page or picked with "open bake..." (issue 29; viewer/src/core/bake_files.ts).

Headless Chromium (tests/browser.py) on small bakes written here:

* on an SH bake's page, a dropped file that is no bake (a text file) and a corrupt bake (a wavelet .glb cut
  short) each show an error naming the file, and the SH bake stays drawn: the same pixels, the same page;
* a dropped wavelet bake replaces it: the kind shown is wavelet, and the picture equals ``prtkit render`` of
  that bake with the carried light, rotation and camera direction (the tolerances of test_viewer.py);
  a reload shows it again (the file is kept in the browser);
* a page started with no bake (``model=``) waits, ready, and a wavelet bake picked with its file input
  is shown, matching the same reference; a ``drop=ID`` the browser no longer keeps says so on that page.
"""

from __future__ import annotations

import base64
import subprocess

import numpy as np
import pytest
import trimesh

import children
from browser import needs_browser, read_png, run_page
from meshes import grid_plane
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions
from small_bakes import small_bake

HDRI = hdri_dir() / "venice_sunset_512.exr"
#: Screenshot vs prtkit render (8-bit display values, all pixels), as tests/viewer/test_viewer.py.
MEAN_TOL, P99_TOL = 3.0, 20.0
SIZE, CAMERA, ROT, TERMS = "256x256", "30,15", (60, 20, 0), 200

pytestmark = needs_browser

PAGE = """
  const hash = () => page.evaluate(async () => {
    await window.prtkit.frame();
    const c = document.querySelector("#stage canvas");
    const t = document.createElement("canvas");
    t.width = c.width; t.height = c.height;
    const g = t.getContext("2d");
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, t.width, t.height).data;
    let h = 2166136261, sum = 0;
    for (let i = 0; i < d.length; i++) { h = Math.imul(h ^ d[i], 16777619) >>> 0; sum += d[i]; }
    return [h, sum / d.length];
  });
  const drop = (name, b64) => page.evaluate(([name, b64]) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const dt = new DataTransfer();
    dt.items.add(new File([bytes], name));
    const ev = new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true });
    document.querySelector("#stage canvas").dispatchEvent(ev);
  }, [name, b64]);
  const shown = () => page.evaluate(() => ({ kind: window.prtkitKind, file: window.prtkitFile, url: location.href,
    row: document.getElementById("bake-name").textContent, error: window.prtkitError, ready: window.prtkitReady,
    basis: window.prtkit?.state?.().basis ?? null, help: document.getElementById("help").textContent }));
  const refused = async (name, b64) => {
    await page.evaluate(() => { window.prtkitError = null; });
    await drop(name, b64);
    await page.waitForFunction(() => window.prtkitError, null, { timeout: 30000 });
    return { ...(await shown()), pixels: await hash() };
  };
  const showWavelet = async (file) => {
    await ready(page);
    await page.evaluate(async ([k, r]) => {
      await window.prtkit.setTerms(k);
      await window.prtkit.setLightRotation(...r);
    }, [cfg.terms, cfg.rot]);
    await page.locator("canvas").screenshot({ path: join(cfg.out, file) });
    return shown();
  };

  // 1. The SH bake, then a text file and a corrupt bake dropped: refused, the SH bake still drawn.
  await page.goto(cfg.sh);
  await ready(page);
  res.sh = { ...(await shown()), pixels: await hash() };
  res.txt = await refused("notes.txt", cfg.txtB64);
  res.broken = await refused("broken.glb", cfg.brokenB64);
  // Those two errors were the point: the page logs each shown error on the console.
  res.problems = res.problems.filter((p) => !/notes\\.txt|broken\\.glb/.test(p));

  // 2. A wavelet bake dropped: the page reloads on it.
  await Promise.all([page.waitForURL(/[?&]drop=/, { timeout: 60000 }), drop("wave.glb", cfg.waveB64)]);
  res.dropped = await showWavelet("dropped.png");
  res.navigation = await page.evaluate(() => performance.getEntriesByType("navigation")[0].type);
  await page.reload();
  await ready(page);
  res.reloaded = await shown();

  // 3. No bake, then one picked with "open bake...".
  await page.goto(cfg.empty);
  await ready(page);
  res.empty = await shown();
  await Promise.all([page.waitForURL(/[?&]drop=/, { timeout: 60000 }), page.setInputFiles("#bakefile", cfg.wave)]);
  res.picked = await showWavelet("picked.png");

  // 4. A dropped bake no longer kept (another browser, or pruned): said so, on the page that waits for one.
  await page.goto(cfg.empty.replace("model=", "drop=000000000000000-gone"));
  await ready(page);
  res.gone = await shown();
  res.problems = res.problems.filter((p) => !p.includes("000000000000000-gone"));
"""


def _wavelet_bake(path):
    """A ball over a ground grid (a hard shadow): a shadowed wavelet bake on an 8x8 cube, 8 bits."""
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    ground = grid_plane(n=12, size=3.0, y=-0.6)
    pos = np.vstack([ball.vertices, ground.positions])
    faces = np.vstack([ball.faces, ground.faces + len(ball.vertices)])
    save_bake(
        path, bake_wavelet_mesh(finish_mesh("scene", pos, faces), BakeOptions(mode="shadowed"), cube_size=8, bits=8)
    )
    return path


@pytest.fixture(scope="module")
def dropped(tmp_path_factory):
    t = tmp_path_factory.mktemp("viewer_drop")
    sh, wave = small_bake(t / "sh.glb"), _wavelet_bake(t / "wave.glb")
    render = children.start(
        [*children.PRTKIT, "render", str(wave), "--light", str(HDRI), f"--camera={CAMERA}",
         f"--rotate-light={','.join(map(str, ROT))}", "--terms", str(TERMS), "--weighting", "area",
         "--background", "0,0,0", "--size", SIZE, "-q", "-o", str(t / "ref.png")],
        stderr=subprocess.PIPE,
    )  # fmt: skip
    wave_bytes = wave.read_bytes()
    b64 = lambda b: base64.b64encode(b).decode()  # noqa: E731
    with vs.ViewerServer(sh, HDRI, port=0).start() as srv:
        view = {"size": SIZE, "camera": CAMERA, "ui": 0, "loop": 0, "bg": "0,0,0"}
        cfg = {
            "sh": srv.page_url(**view),
            "empty": srv.page_url(model="", **view),
            "wave": str(wave),
            "waveB64": b64(wave_bytes),
            "brokenB64": b64(wave_bytes[: len(wave_bytes) // 2]),
            "txtB64": b64(b"these are notes, not a bake\n"),
            "terms": TERMS,
            "rot": list(ROT),
        }
        res = run_page(PAGE, cfg, t, "drop", timeout=240)
    assert render.wait(timeout=120) == 0, render.stderr.read().decode() if render.stderr else ""
    return res, t


def _compare(t, name):
    a, b = read_png(t / name), read_png(t / "ref.png")
    assert a.shape == b.shape, (a.shape, b.shape)
    d = np.abs(a - b).max(axis=2)
    mean, p99 = float(d.mean()), float(np.percentile(d, 99))
    print(f"\n{name} vs prtkit render (8-bit): mean {mean:.2f}, p99 {p99:.1f}, reference mean {b.mean():.1f}")
    assert b.mean() > 5, "the reference is black"
    assert mean < MEAN_TOL and p99 < P99_TOL, f"{name}: mean {mean:.2f}, p99 {p99:.1f} (shots in {t})"


def test_a_file_that_is_no_bake_is_refused_and_the_bake_stays(dropped):
    res, _ = dropped
    sh = res["sh"]
    assert sh["kind"] == "sh" and sh["file"] == "model.glb" and sh["error"] is None and "model.glb · sh" in sh["row"]
    assert "Another bake: drop any .glb" in sh["help"]
    for name, r in (("notes.txt", res["txt"]), ("broken.glb", res["broken"])):
        print(f"\n{name}: {r['error']}")
        assert name in r["error"] and "\n" not in r["error"], r["error"]
        assert r["kind"] == "sh" and r["url"] == sh["url"] and r["ready"], r  # no reload: the same page
        assert r["pixels"] == sh["pixels"] and sh["pixels"][1] > 1, (name, r["pixels"], sh["pixels"])


def test_a_dropped_wavelet_bake_replaces_the_sh_bake(dropped):
    res, t = dropped
    d = res["dropped"]
    assert d["kind"] == "wavelet" and d["basis"] == "wavelet" and d["file"] == "wave.glb", d
    assert d["error"] is None and "wave.glb · wavelet" in d["row"] and "drop=" in d["url"], d
    assert res["navigation"] == "navigate"  # a fresh page: the SH page's loop and listeners are gone
    assert res["reloaded"]["kind"] == "wavelet" and res["reloaded"]["error"] is None, res["reloaded"]
    _compare(t, "dropped.png")


def test_a_page_without_a_bake_opens_a_picked_one(dropped):
    res, t = dropped
    e = res["empty"]
    assert e["ready"] and e["kind"] is None and e["error"] is None and "no bake open" in e["row"], e
    assert "No bake is open" in e["help"], e
    p = res["picked"]
    assert p["kind"] == "wavelet" and p["file"] == "wave.glb" and p["error"] is None, p
    _compare(t, "picked.png")
    g = res["gone"]
    assert g["kind"] is None and g["ready"] and "gone" in g["error"] and "drop the file again" in g["error"], g
