"""Lamps in the wavelet-fields page (issue 28; docs/dynamic.md, "Wavelet source fields", "In the viewer").

``prtkit animate SCENE --shadows fields --basis wavelet -o OUT.glb`` writes each emissive mesh's wavelet source field
(three channel fields of radiance, prtkit.kinds.dynamic.wavelet_fields_glb) and its glow (``_selfLight``); the page's
worker plans the lamps' look-ups beside the blockers' (viewer/src/kinds/dynamic/dynamic_wavelet.js) and the GPU adds
sum_q S_qc V_q T_q per receiver and lamp (dynamic_wavelet_gpu.ts), V the blockers other than the lamp.  In headless
Chromium (SwiftShader) on the shaded lamp of test_srf_scene (an emissive box in a shade open at the bottom, moving
and turning) with a plate between it and the 441-vertex floor, under a dim sky:

1. at t = 0 and t = 1 the page's per-vertex radiance against ``prtkit animate ... -o OUT.npz`` of the same scene and
   map (its lamps shaded by prtkit.kinds.dynamic.wavelet_sources, plus the glow of self_light): over the floor's
   peak, 95 % of the floor to float32 rounding, its total light, and its largest difference within the rare
   neighbouring-texel read of the bulb in float32 (FLIP); the lamp's and plate's vertices (the bulb's glow) to
   float32 rounding; while the floor itself changes by far more between the two times (the pool of light moves and
   turns with the lamp);
2. the lamp moved by the page (moveObject, what a drag does) against shade_frame_wavelet + shade_frame_wavelet_sources
   + scene_self_light of the scene with the lamp there, the same bounds;
3. the plate takes a large share of the lamp's light on the floor (so the visibility of the blockers but the lamp,
   which the page keeps per lamp, is exercised).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import trimesh

from browser import frame_arrays, needs_browser, view_page
from hostile import run_prtkit
from meshes import grid_plane
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.images import write_image
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.self_light import scene_self_light
from prtkit.kinds.dynamic.wavelet_fields import default_options, light_cube, prepare_wavelet_fields, shade_frame_wavelet
from prtkit.kinds.dynamic.wavelet_sources import prepare_wavelet_sources, shade_frame_wavelet_sources
from prtkit.transfer import BakeOptions


def _srf_scene():
    """tests/kinds/test_srf_scene.py, the lamp's home (not on this folder's import path)."""
    spec = importlib.util.spec_from_file_location(
        "srf_scene", Path(__file__).parents[1] / "kinds" / "test_srf_scene.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SRF = _srf_scene()
N, TERMS, FIELD_TERMS = 8, 96, 64
TIMES = [0.0, 1.0]
MOVED = (-0.43, 1.0, 0.35)
SKY = 0.005
#: |dB| / max B of the page against Python (float32 sums on the GPU): the 95th percentile over the floor and the lamp's
#: and plate's vertices' max (measured 4e-8 ... 1e-7 and 1e-9 ... 4e-8) ...
TOL = 1e-5
#: ... the floor's total light (measured 1.3e-5 ... 2.1e-4) ...
TOTAL = 2e-3
#: ... and the floor's max: the bulb spans one or two texels at N 8, so the rare sub-texel read whose float32
#: direction falls in the neighbouring texel moves a vertex by up to 1.4 % of the peak (a 1e-6 nudge of the vertex
#: moves the float64 reference as much there, measured).
FLIP = 0.03


def _scene(path, lamp_at=None):
    """test_srf_scene.lamp_scene(blocker=True), or with the lamp standing at ``lamp_at`` (unturned).  Its t = 0
    position is off the floor's grid by (0.03, 0.02): a floor vertex straight below the lamp's centre sits on the
    pole of the field's direction grid, where the frame F(u) turns freely and the nearest-texel reads of float64
    and float32 (or a 1e-6 nudge of the vertex) differ by 10 % of the peak."""
    v, f, bulb = SRF.lamp()
    plane = grid_plane(20, 4.0)
    keys_t = [[0.03, 1.1, 0.02], [0.45, 0.95, -0.3]] if lamp_at is None else [list(lamp_at)] * 2
    keys_r = [SRF.quat((1, 0, 0), 0), SRF.quat((1, 0, 0.6), 35)] if lamp_at is None else [SRF.quat((1, 0, 0), 0)] * 2
    plate = trimesh.creation.box(extents=(0.5, 0.04, 0.5))
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("lamp", v, f, times=np.array(TIMES), translations=keys_t, rotations=keys_r),
        NodeSpec("plate", plate.vertices, plate.faces, translation=(0.3, 0.5, 0.1)),
    ]
    path.write_bytes(SRF.edit_glb(scene_glb(specs), lambda doc: SRF.make_emissive(doc, 1, bulb, 6.0)))
    return path


FLAGS = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", N, "--terms", TERMS, "--field-terms", FIELD_TERMS]

PAGE = """
  if (await opened(page, cfg.url)) {
    res.frames = await framesAt(page, cfg.times);
    res.stages = await page.evaluate(() => window.prtkit.state().stages);
    await page.evaluate(() => window.prtkit.setTime(0));
    await page.evaluate((c) => window.prtkit.moveObject(1, c), cfg.moved);
    res.moved = await shaded(page);
  }
"""


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _errors(got, want, n: int) -> dict:
    """The page ``got`` against ``want`` (V, 3), the floor its first ``n`` vertices: each over the floor's peak but
    the rest's (over their own peak)."""
    peak = np.abs(want[:n]).max()
    d = np.abs(got - want)
    return {
        "floor max": float(d[:n].max() / peak),
        "floor p95": float(np.quantile(d[:n], 0.95) / peak),
        "floor total": float(abs(got[:n].sum() / want[:n].sum() - 1)),
        "others max": _rel(got[n:], want[n:]),
    }


def _check(e: dict) -> None:
    assert e["floor max"] < FLIP and e["floor p95"] < TOL and e["floor total"] < TOTAL and e["others max"] < TOL, e


@needs_browser
def test_viewer_shades_the_lamps_wavelet_source_fields_as_prtkit_animate(tmp_path):
    t = tmp_path
    _scene(t / "scene.glb")
    write_image(t / "sky.exr", np.full((32, 64, 3), SKY, np.float32))
    for out, more in (("view.glb", []), ("ref.npz", ["--frames", 2, "--fps", 1])):
        r = run_prtkit(
            ["animate", t / "scene.glb", *FLAGS, "--light", t / "sky.exr", "-o", t / out, *more], timeout=300
        )
        assert r.returncode == 0, r.stderr
        assert "warning" not in r.stderr, r.stderr  # the page shades the lamp: nothing to warn of
    res = view_page(t / "view.glb", t / "sky.exr", PAGE, t, "wlamps", size="128x128", times=TIMES, moved=list(MOVED))
    ref = np.load(t / "ref.npz")
    assert np.allclose(ref["times"], TIMES)
    ps = prepare_scene(t / "scene.glb", BakeOptions(mode="unshadowed", order=1), cache=False)
    n = ps.objects[0].mesh.n_vertices
    lamp_v = slice(n, n + ps.objects[1].mesh.n_vertices)
    errs = []
    for k in range(len(TIMES)):
        got = frame_arrays(res["frames"][k])[0]
        want = ref["radiance"][k].astype(np.float64)
        assert got.shape == want.shape
        errs.append(_errors(got, want, n))
        assert _rel(got[lamp_v], want[lamp_v]) < TOL  # the lamp: its glow and the sky
    moves = _rel(ref["radiance"][1][:n], ref["radiance"][0][:n])
    print(f"\nviewer vs prtkit animate -o OUT.npz at t = {TIMES}: {errs}")
    print(f"the floor moves {moves:.3f} between the times; stages (ms) {res['stages']}")
    for e in errs:
        _check(e)
    assert moves > 10 * FLIP, "the lamp's light does not move between the times"
    # the floor is lit by the lamp, far beyond the sky (the page's lamp is not a small correction)
    assert ref["radiance"][0][:n, 0].max() > 5 * SKY
    assert np.allclose(ref["radiance"][0][n : n + 8], [6.0, 5.0, 3.0], rtol=1e-3)  # the bulb glows in the npz

    # The lamp where the page moved it: the Python frame of the scene with the lamp there.
    opt = default_options(N, FIELD_TERMS)
    ws = prepare_wavelet_fields(ps, opt, cache=True)  # the CLI's cached fields and lamps
    lamps = prepare_wavelet_sources(ps, opt, cache=True)
    assert ws.stats["fields"] == "hit" and ps.stats["sources"] == "hit"
    moved_ps = prepare_scene(_scene(t / "moved.glb", MOVED), BakeOptions(mode="unshadowed", order=1), cache=False)
    sun, _ = shade_frame_wavelet(moved_ps, ws, light_cube(t / "sky.exr", N), 0.0, TERMS)
    want_moved = sun + shade_frame_wavelet_sources(moved_ps, ws, lamps, 0.0) + scene_self_light(moved_ps)
    got_moved = frame_arrays(res["moved"])[0]
    e = _errors(got_moved, want_moved, n)
    shift = _rel(want_moved[:n], ref["radiance"][0][:n])
    print(f"moved lamp: {e}; the move changed the floor by {shift:.3f}")
    _check(e)
    assert shift > 10 * FLIP, "moving the lamp moved no light"
    # The plate shadows the lamp's light on the floor (so the page's V of the blockers but the lamp is tested).
    lit = shade_frame_wavelet_sources(ps, ws, lamps, 0.0)[:n]
    ws.fields[2] = None
    unshadowed = shade_frame_wavelet_sources(ps, ws, lamps, 0.0)[:n]
    print(f"the plate takes {_rel(lit, unshadowed):.3f} of the lamp's light on the floor (max |dB| / max B)")
    assert _rel(lit, unshadowed) > 10 * FLIP, "the plate casts no shadow of the lamp"
