"""Probe grids in the viewer (issue 26; docs/probes.md "Viewer"): viewer/src/kinds/probes/.

A room (a floor and a closed crate) with a 4 x 2 x 4 probe grid baked in it, written as the probe .glb
carrying the room's mesh.  In headless Chromium (playwright-core):

1. the page loads with no page or console error and names the kind ``probes``;
2. the ball the page shades (window.prtkit.ball(): its world vertices, normals, the irradiance per vertex
   and the rotated light) against ``prtkit.kinds.probes.probe_irradiance`` of the same light relit in
   Python (``relight_probes``) at the same vertices: the same leak-aware trilinear rule and irradiance,
   float64 on both sides from the same float32 file, bound 1e-4 of the ball's largest irradiance; the
   page's light turned by (yaw, pitch, roll) against ``prtkit.sh.rotate`` (1e-5), after a moveBall and
   after a real mouse drag of the ball, which must keep its height (the floor plane) and move;
3. the probe-sphere toggle hides the spheres (state and pixels: the screenshot changes where they were,
   and comes back when they are shown again);
4. the reader's node tests (viewer/tests/probes.test.mjs): closed forms on a .glb built in JS, and this
   room's .glb against ``probe_irradiance`` at random points and normals (1e-6: Python rounds the
   incident SH to float32, as ``relight_probes`` returns it; measured 2e-8);
5. ``prtkit view PROBES.npz --scene MESH`` serves the probe .glb with that mesh; ``--scene`` on a missing
   file is refused in one line.
"""

from __future__ import annotations

import json
import os
import selectors
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import trimesh

from browser import needs_browser, read_png, run_page
from hostile import assert_refused, run_prtkit
from meshes import grid_plane
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh, load_mesh
from prtkit.geometry.mesh import combine
from prtkit.kinds.probes import bake_probes, probe_irradiance, relight_probes, save_probes_npz
from prtkit.kinds.probes.glb import is_probes_glb, load_probes_glb, load_probes_scene
from prtkit.kinds.registry import save_bake
from prtkit.lights.analytic import constant, directional
from prtkit.lights.io import load_light, save_light
from prtkit.sh import euler_yxz, rotate

ORDER = 3
NODE = shutil.which("node")
VIEWER = Path(__file__).resolve().parents[2] / "viewer"
ROT = (70.0, 15.0, 0.0)
BALL = (-1.0, 0.35, 0.7)


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    t = tmp_path_factory.mktemp("probes_view")
    floor = grid_plane(8, 4.0)
    box = trimesh.creation.box((0.8, 0.8, 0.8))
    crate = finish_mesh("crate", np.asarray(box.vertices) + [0.5, 0.4, 0.0], np.asarray(box.faces))
    pos, faces, _ = combine([floor, crate])
    scene = finish_mesh("room", pos, faces)
    bake = bake_probes(scene, (4, 2, 4), bounds=((-2, 0.05, -2), (2, 1.5, 2)), order=ORDER, rays=128)
    save_probes_npz(t / "probes.npz", bake)
    save_bake(t / "probes.glb", bake, scene=scene)
    trimesh.Trimesh(scene.positions, scene.faces, process=False).export(t / "room.ply")
    save_light(t / "sky.json", constant(0.3, ORDER) + directional([0.5, 1.0, 0.2], 2.0, order=ORDER))
    return t, bake


PAGE = """
  await page.goto(cfg.url);
  await ready(page);
  res.error = await page.evaluate(() => window.prtkitError);
  if (!res.error) {
    res.kind = await page.evaluate(() => window.prtkitKind);
    res.state = await page.evaluate(() => window.prtkit.state());
    await page.evaluate((c) => window.prtkit.moveBall(c), cfg.ball);
    await page.evaluate((r) => window.prtkit.setLightRotation(...r), cfg.rot);
    res.moved = await page.evaluate(() => window.prtkit.ball());
    const canvas = await page.$("canvas");
    await page.evaluate(() => window.prtkit.frame());
    await canvas.screenshot({ path: cfg.on });
    await page.evaluate(() => window.prtkit.setSpheres(false));
    res.off = await page.evaluate(() => window.prtkit.state());
    await canvas.screenshot({ path: cfg.off });
    await page.keyboard.press("p");
    await page.evaluate(() => window.prtkit.frame());
    res.back = await page.evaluate(() => window.prtkit.state());
    await canvas.screenshot({ path: cfg.back });
    // A real drag of the ball with the mouse, 40 px to the right, on the floor plane.
    const [x, y] = await page.evaluate(() => window.prtkit.ballOnScreen());
    await page.mouse.move(x, y);
    await page.mouse.move(x + 1, y);
    await page.mouse.down();
    await page.mouse.move(x + 40, y, { steps: 5 });
    await page.mouse.up();
    await page.evaluate(() => window.prtkit.frame());
    res.dragged = await page.evaluate(() => window.prtkit.ball());
    res.help = await page.evaluate(() => document.getElementById("help").textContent);
  }
"""


def _check_ball(bake, got, light):
    """The page's ball irradiance against probe_irradiance of the page's light relit here."""
    pos = np.asarray(got["positions"]).reshape(-1, 3)
    nrm = np.asarray(got["normals"]).reshape(-1, 3)
    e = np.asarray(got["irradiance"]).reshape(-1, 3)
    page_light = np.asarray(got["light"]).reshape(-1, 3)
    assert np.abs(page_light - light).max() < 1e-5 * np.abs(light).max(), "the page turned the light otherwise"
    ref = probe_irradiance(bake, relight_probes(bake, page_light), pos, nrm)
    err = float(np.abs(e - ref).max() / np.abs(ref).max())
    assert np.linalg.norm(pos.mean(0) - got["centre"]) < 1e-3 * got["radius"] + 1e-6
    return err, ref


@needs_browser
def test_the_page_shades_the_ball_as_python_and_toggles_the_spheres(room):
    t, _ = room
    bake = load_probes_glb(t / "probes.glb")  # what the page reads: float32 positions and depth
    with vs.ViewerServer(t / "probes.glb", t / "sky.json", port=0).start() as server:
        shots = {n: str(t / f"{n}.png") for n in ("on", "off", "back")}
        cfg = {"url": server.page_url(size="320x240", camera="30,25", ui=0, loop=0), "ball": list(BALL),
               "rot": list(ROT), **shots}  # fmt: skip
        res = run_page(PAGE, cfg, t, "probes", timeout=240)

    # 1. The page and its kind.
    assert res["kind"] == "probes" and res["state"]["basis"] == "probes", res["state"]
    assert res["state"]["probes"] == 32 and res["state"]["scene"] == bake_scene_vertices(t)
    assert "Drag the ball" in res["help"] and "probe spheres" in res["help"]

    # 2. The ball against Python's shading, moved and dragged.
    light = rotate(load_light(t / "sky.json"), euler_yxz(*ROT))
    err_moved, ref = _check_ball(bake, res["moved"], light)
    assert np.allclose(res["moved"]["centre"], BALL)
    err_dragged, _ = _check_ball(bake, res["dragged"], light)
    c0, c1 = np.asarray(res["moved"]["centre"]), np.asarray(res["dragged"]["centre"])
    print(f"\nball irradiance, page vs probe_irradiance (max |dE| / max E): moved {err_moved:.2e}, "
          f"dragged {err_dragged:.2e}; E range {ref.min():.3f}..{ref.max():.3f}; drag {c0} -> {c1}")  # fmt: skip
    assert max(err_moved, err_dragged) < 1e-4
    assert abs(c1[1] - c0[1]) < 1e-6 and np.hypot(*(c1 - c0)[[0, 2]]) > 0.05, (c0, c1)

    # 3. The toggle: state and pixels.
    assert res["state"]["spheres"] and not res["off"]["spheres"] and res["back"]["spheres"]
    on, off, back = (read_png(t / f"{n}.png") for n in ("on", "off", "back"))
    changed = np.abs(on - off).max(2) > 8
    assert changed.sum() > 20, "hiding the probe spheres changed no pixel"
    assert np.abs(on - back).max() <= 2, "the spheres did not come back"


def bake_scene_vertices(t) -> int:
    got = load_probes_scene(t / "probes.glb")
    assert got is not None
    return len(got[0])


@needs_browser  # the built viewer, which the server needs
def test_view_scene_serves_the_grid_with_the_mesh(room, tmp_path):
    t, bake = room
    proc = subprocess.Popen(
        [sys.executable, "-m", "prtkit", "view", str(t / "probes.npz"), "--scene", str(t / "room.ply"),
         "--no-open", "--port", "0", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ},
    )  # fmt: skip
    try:
        with selectors.DefaultSelector() as sel:  # the page URL once the server is up (no sleep, bounded wait)
            sel.register(proc.stdout, selectors.EVENT_READ)
            url = proc.stdout.readline().strip() if sel.select(timeout=120) else ""
        assert url.startswith("http://127.0.0.1:"), proc.stderr.read() if proc.poll() is not None else url
        origin = url.split("/?")[0]
        with urllib.request.urlopen(f"{origin}/data/model.glb", timeout=30) as r:
            (tmp_path / "served.glb").write_bytes(r.read())
    finally:
        proc.terminate()
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
    assert is_probes_glb(tmp_path / "served.glb")
    served = load_probes_glb(tmp_path / "served.glb")
    assert np.array_equal(served.transfer, bake.transfer)
    pos, _, faces = load_probes_scene(tmp_path / "served.glb")
    room_mesh = load_mesh(t / "room.ply")  # as prtkit view reads it (the crate's edges split by the crease angle)
    assert np.array_equal(pos, room_mesh.positions.astype(np.float32)) and np.array_equal(faces, room_mesh.faces)
    r = run_prtkit(["view", str(t / "probes.npz"), "--scene", str(tmp_path / "none.ply"), "--no-open", "--port", "0"])
    assert_refused(r, message="none.ply")


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_the_readers_node_tests_shade_as_python(room, tmp_path, rng):
    t, _ = room
    bake = load_probes_glb(t / "probes.glb")
    shutil.copy(t / "probes.glb", tmp_path / "room.glb")
    lo, hi = np.asarray(bake.bounds)
    points = rng.uniform(lo - 0.3, hi + 0.3, (200, 3))  # outside the probes' box too (clamped)
    normals = rng.normal(size=(200, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    light = rotate(load_light(t / "sky.json"), euler_yxz(*ROT))
    e = probe_irradiance(bake, relight_probes(bake, light), points, normals)
    doc = {
        "file": "room.glb", "counts": list(bake.counts), "valid": int(bake.valid.sum()),
        "sceneVertices": bake_scene_vertices(t), "light": light.ravel().tolist(), "points": points.ravel().tolist(),
        "normals": normals.ravel().tolist(), "irradiance": e.ravel().tolist(),
    }  # fmt: skip
    (tmp_path / "cases.json").write_text(json.dumps(doc))
    r = subprocess.run(
        [NODE, "--test", "tests/probes.test.mjs"], cwd=VIEWER, capture_output=True, text=True, timeout=120,
        env={**os.environ, "PRTKIT_PROBES_DIR": str(tmp_path)},
    )  # fmt: skip
    print("\n" + "\n".join(line for line in r.stdout.splitlines() if "probe_irradiance vs" in line))
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "# fail 0" in r.stdout and "# pass 6\n" in r.stdout and "# skipped 0" in r.stdout, r.stdout[-2000:]
