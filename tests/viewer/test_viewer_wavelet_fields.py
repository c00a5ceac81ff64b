"""Wavelet shadow fields in the dynamic viewer (issue 28; docs/dynamic.md, "Wavelet shadow fields").

``prtkit animate SCENE --shadows fields --basis wavelet -o OUT.glb`` writes the fields' sparse Haar samples and the
receivers' transfer rows (prtkit.kinds.dynamic.wavelet_fields_glb); the page inverse-transforms them once, its worker
makes each frame's look-up plan and receivers' lights (viewer/src/kinds/dynamic/dynamic_wavelet.js, float64) and the
GPU runs the texel loop (dynamic_wavelet_gpu.ts, float32: the resampling reads, the product of the blockers, the
texel sum).  In headless Chromium (SwiftShader) on a plate turning and moving over a 625-vertex floor, with a cube
above both (two blockers of two fields: the product of the blockers, and the plate shadowed by the cube), under a sun:

1. at t = 0 and t = 1 the page's per-vertex radiance (window.prtkit.radiance()) against ``prtkit animate ... -o
   OUT.npz`` of the same scene and light, max |dB| / max B bounded (float32 sums and nearest-texel reads whose
   float32 direction can fall in the neighbouring texel), and the reference itself changes between the two times
   by far more than that bound (the shadow moves: a wrong look-up could not follow it);
2. the plate moved by the page (window.prtkit.moveObject, what a drag does) and then the light turned
   (setLightRotation, the page's light drag) against ``shade_frame_wavelet`` of the scene with the plate there and
   the map projected with that rotation; a real mouse drag of the plate changes the floor's shadow again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from browser import frame_arrays, needs_browser, view_page
from hostile import run_prtkit
from meshes import grid_plane
from prtkit import wavelet
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.images import write_image
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.wavelet_fields import default_options, light_cube, prepare_wavelet_fields, shade_frame_wavelet
from prtkit.lights import load_environment
from prtkit.lights.wavelet import project_wavelet
from prtkit.transfer import BakeOptions

N, TERMS, FIELD_TERMS = 8, 96, 64
TIMES = [0.0, 1.0]
MOVED = (0.5, 0.6, 0.3)
TURN = (40.0, 15.0, 0.0)
SUN = np.array([0.35, 1.0, 0.2]) / np.linalg.norm([0.35, 1.0, 0.2])
#: max |dB| / max B of the page against Python (measured: see the printed line).
TOL = 2e-3


def _sun_map(path):
    """An equirect 128 x 64: a 10 degree disc of radiance 30 at SUN in a sky of 0.2 (y up, prtkit's convention)."""
    h, w = 64, 128
    th = (np.arange(h) + 0.5) / h * np.pi
    ph = ((np.arange(w) + 0.5) / w - 0.5) * 2 * np.pi
    t, p = np.meshgrid(th, ph, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1)
    pix = np.full((h, w, 3), 0.2, np.float32)
    pix[d @ SUN > math.cos(math.radians(10.0))] = 30.0
    write_image(path, pix)


def _quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def _specs(plate_at=None):
    b = trimesh.creation.box(extents=(1.2, 0.06, 1.2))
    keys_t = [[0.2, 0.55, -0.1], [-0.35, 0.7, 0.25]] if plate_at is None else [list(plate_at)] * 2
    keys_r = [_quat((1, 0, 0.3), 25), _quat((0.2, 1, 0.5), 60)]
    plane = grid_plane(24, 3.0)
    cube = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    return [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("plate", np.asarray(b.vertices), np.asarray(b.faces), color=(0.9, 0.8, 0.7),
                 times=np.array(TIMES), translations=keys_t, rotations=keys_r),
        NodeSpec("cube", np.asarray(cube.vertices), np.asarray(cube.faces), color=(0.5, 0.9, 0.5),
                 translation=(-0.6, 1.3, 0.4)),
    ]  # fmt: skip


FLAGS = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", N, "--terms", TERMS, "--field-terms", FIELD_TERMS]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    t = tmp_path_factory.mktemp("wfields_view")
    (t / "scene.glb").write_bytes(scene_glb(_specs()))
    _sun_map(t / "sun.exr")
    for out, more in (("view.glb", []), ("ref.npz", ["--frames", 2, "--fps", 1])):
        r = run_prtkit(
            ["animate", t / "scene.glb", *FLAGS, "--light", t / "sun.exr", "-o", t / out, *more], timeout=300
        )
        assert r.returncode == 0, r.stderr
    return t


PAGE = """
  if (await opened(page, cfg.url)) {
    res.frames = await framesAt(page, cfg.times);
    res.stages = await page.evaluate(() => window.prtkit.state().stages);
    await page.evaluate(() => window.prtkit.setTime(0));
    await page.evaluate((c) => window.prtkit.moveObject(1, c), cfg.moved);
    res.moved = await shaded(page);
    await page.evaluate((r) => window.prtkit.setLightRotation(...r), cfg.turn);
    res.turned = await shaded(page);
    res.timing = [];
    for (let k = 0; k < 3; k++) {  // re-shades of the same pose, for the ms per frame
      await page.evaluate((k) => window.prtkit.setLightRotation(40 + k, 15, 0), k);
      res.timing.push(await page.evaluate(() => window.prtkit.state().stages));
    }
    await page.evaluate(() => window.prtkit.setLightRotation(0, 0, 0));
    res.before = await shaded(page);
    res.dragged = await dragged(page, 1, 60);
  }
"""


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@needs_browser
def test_viewer_shades_wavelet_fields_on_the_gpu_and_the_shadow_follows(scene):
    t = scene
    cfg = {"times": TIMES, "moved": list(MOVED), "turn": list(TURN)}
    res = view_page(t / "view.glb", t / "sun.exr", PAGE, t, "wfields", **cfg)
    ref = np.load(t / "ref.npz")
    assert np.allclose(ref["times"], TIMES)
    v = 625
    errs = []
    for k in range(len(TIMES)):
        got, pos = frame_arrays(res["frames"][k])
        want = ref["radiance"][k].astype(np.float64)
        assert got.shape == want.shape
        assert np.abs(pos - ref["positions"][k]).max() < 1e-5
        errs.append(_rel(got, want))
    moves = _rel(ref["radiance"][1][:v], ref["radiance"][0][:v])
    print(
        f"\nviewer vs prtkit animate -o OUT.npz (max |dB| / max B) at t = {TIMES}: {errs}; reference moves {moves:.3f}"
    )
    print(f"stages (ms: worker light cube, plan; GPU): {res['stages']}; re-shades {res['timing']}")
    assert max(errs) < TOL, errs
    assert moves > 50 * TOL, "the shadow does not move between the times"

    # The plate where the page moved it, then the light turned: shade_frame_wavelet of that scene.
    (t / "moved.glb").write_bytes(scene_glb(_specs(MOVED)))
    ps = prepare_scene(t / "scene.glb", BakeOptions(mode="unshadowed", order=1), cache=False)
    ws = prepare_wavelet_fields(ps, default_options(N, FIELD_TERMS), cache=True)  # the CLI's cached fields
    assert ws.stats["fields"] == "hit"
    moved_ps = prepare_scene(t / "moved.glb", BakeOptions(mode="unshadowed", order=1), cache=False)
    want_moved, _ = shade_frame_wavelet(moved_ps, ws, light_cube(t / "sun.exr", N), 0.0, TERMS)
    turned = wavelet.wavelet_to_cube(project_wavelet(load_environment(t / "sun.exr"), N, rotate=TURN).coeffs, N)
    want_turned, _ = shade_frame_wavelet(moved_ps, ws, turned.reshape(3, -1), 0.0, TERMS)
    got_moved, got_turned = (frame_arrays(res[k])[0] for k in ("moved", "turned"))
    e_moved, e_turned = _rel(got_moved, want_moved), _rel(got_turned, want_turned)
    before, dragged = (frame_arrays(res[k])[0][:v, 0] for k in ("before", "dragged"))
    change = _rel(dragged, before)
    print(f"moved plate {e_moved:.2e}, light turned {e_turned:.2e}; the drag changed the floor by {change:.3f}")
    assert e_moved < TOL and e_turned < TOL, (e_moved, e_turned)
    assert _rel(want_moved[:v], ref["radiance"][0][:v]) > 50 * TOL, "moving the plate moved no shadow"
    assert _rel(want_turned[:v], want_moved[:v]) > 50 * TOL, "turning the light moved no shadow"
    assert change > 0.02, "the drag changed no shadow"
