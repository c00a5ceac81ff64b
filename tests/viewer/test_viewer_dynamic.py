"""Dynamic scenes in the viewer (issue 16; docs/viewer.md "Dynamic scenes", docs/dynamic.md).

``prtkit animate SCENE -o OUT.glb`` writes the scene for the page, which plays the node animation
(three.js AnimationMixer) and shades every frame itself in a Web Worker from the current node
transforms (viewer/src/kinds/dynamic/dynamic.js, a port of prtkit.kinds.dynamic.scene.shade_frame
--method ol).  In headless Chromium (playwright-core):

1. at fixed times the page's per-vertex radiance (window.prtkit.radiance()) equals ``prtkit animate
   ... -o OUT.npz`` at the same times, and with the light turned it equals ``shade_frame`` of the
   turned light (float32 inputs in the .glb, float64 math on both sides: agreement ~1e-6 relative;
   bound 1e-5 of the frame's largest radiance);
2. moving the ball (window.prtkit.moveObject, what a drag does; the box is first moved far away) moves
   its shadow: under constant
   light the floor of an unshadowed bake reflects 1 - r^2 h / d^3 below a sphere of radius r whose
   centre is at height h (the sphere's form factor, derived in tests/kinds/test_animate.py), so the floor
   must follow that closed form around the *new* position (bound 0.02: the fitted sphere is not the
   exact ball, test_animate measures 0.025), and the darkest floor vertex must lie under the new
   centre, not the old one;
3. a scene with an animated point light and a spot light (KHR_lights_punctual): the page's radiance,
   lights shaded by SH gradients at each object's centre (Annen et al. 2004), equals ``prtkit animate
   ... -o OUT.npz`` (local lights on) at two times, bound 1e-5 relative as in 1; then a light moved by
   window.prtkit.moveLight and one dragged by its marker with the mouse against ``shade_frame`` with
   the lights at the page's positions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from browser import frame_arrays, needs_browser, run_page, served, view_page
from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.scene import prepare_scene, shade_frame
from prtkit.lights.analytic import constant, directional
from prtkit.lights.io import save_light
from prtkit.sh import euler_yxz, rotate
from prtkit.transfer import BakeOptions

ORDER, RAYS, R_BALL, H_BALL = 4, 64, 0.5, 1.0
TIMES = [0.0, 0.5, 1.0]  # --frames 3 --fps 2
ROT = (60.0, 20.0, 0.0)
NEW_CENTRE = (1.0, H_BALL, -0.6)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    t = tmp_path_factory.mktemp("dynamic_view")
    plane, ball = grid_plane(16, 4.0), icosphere(2, R_BALL)
    box = trimesh.creation.box((0.5, 0.8, 0.5))
    q = [[0, np.sin(a / 2), 0, np.cos(a / 2)] for a in (0.0, 1.0, 2.0)]
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 0.6, 0.3), translation=(-1, H_BALL, 0),
                 times=np.array([0.0, 1.0]), translations=[[-1, H_BALL, 0], [0.3, H_BALL, 0.4]]),
        NodeSpec("box", np.asarray(box.vertices), np.asarray(box.faces), color=(0.5, 0.8, 1),
                 translation=(0.6, 0.45, 0), times=np.array([0.0, 0.5, 1.0]), rotations=q),
    ]  # fmt: skip
    (t / "scene.glb").write_bytes(scene_glb(specs))
    save_light(t / "sky.json", constant(0.4, ORDER) + directional([0.4, 1.0, 0.3], 2.0, order=ORDER))
    save_light(t / "const.json", constant(1.0, ORDER))
    common = ["--order", str(ORDER), "--spheres", "1", "--rays", str(RAYS), "--mode", "unshadowed"]
    for out, extra in (("scene_dyn.glb", ["--draw-spheres", str(t / "spheres.glb")]), ("sky.npz", [])):
        r = run_prtkit(["animate", str(t / "scene.glb"), "--light", str(t / "sky.json"), *common, *extra,
                        "--frames", "3", "--fps", "2", "--no-local-lights", "-o", str(t / out)])  # fmt: skip
        assert r.returncode == 0, r.stderr
    return t, plane


def test_glb_holds_the_scene_and_bad_requests_are_refused(scene):
    import pygltflib

    t, plane = scene
    g = pygltflib.GLTF2().load(str(t / "scene_dyn.glb"))
    info = g.extras["prtkit_dynamic"]
    assert info["format"] == "prtkit-dynamic-scene" and info["order"] == ORDER and info["channels"] == 1
    assert [o["node"] for o in info["objects"]] == [0, 1, 2]
    assert info["meshes"][0].get("radii", []) == [] and len(info["meshes"][1]["radii"]) == 1  # the floor casts nothing
    assert g.accessors[g.meshes[0].primitives[0].attributes.POSITION].count == plane.n_vertices
    assert len(info["log_visibility"]["zonal"]) == info["log_visibility"]["size"] * ORDER
    assert len(g.animations[0].channels) == 2
    spheres = pygltflib.GLTF2().load(str(t / "spheres.glb"))  # --draw-spheres: one node per blocker sphere
    assert len(spheres.nodes) == 2
    common = ["--light", str(t / "sky.json"), "--order", str(ORDER), "--rays", "8"]
    r = run_prtkit(["animate", str(t / "scene.glb"), *common, "--method", "hybrid", "-o", str(t / "x.glb")])
    assert_refused(r, message="the viewer shades with --method ol only")
    r = run_prtkit(
        ["animate", str(t / "scene.glb"), *common[:2], "--order", "6", "--rays", "8", "-o", str(t / "y.glb")]
    )
    assert_refused(r, message="the viewer shades orders up to 4")
    save_light(t / "order3.json", constant(1.0, 3))
    r = run_prtkit(["view", str(t / "scene_dyn.glb"), "--light", str(t / "order3.json"), "--no-open", "--port", "0"])
    assert_refused(r, message="light has order 3 but the scene was prepared at order 4")


PAGE = """
  if (await opened(page, cfg.sky)) {
    res.frames = await framesAt(page, cfg.times);
    await page.evaluate((r) => window.prtkit.setLightRotation(...r), cfg.rot);
    res.rotated = await shaded(page);
    const drawn = await page.evaluate(() => window.prtkitFrame);
    await page.evaluate(() => window.prtkit.play(true));
    await page.waitForFunction((n) => window.prtkitFrame >= n + 3, drawn);  // frames drawn while playing
    res.playing = await page.evaluate(() => window.prtkit.state());
    res.readout = await page.evaluate(() => document.getElementById("fps").textContent);
    await opened(page, cfg.constant);
    await page.evaluate(() => window.prtkit.setTime(0));
    await page.evaluate(() => window.prtkit.moveObject(2, [100, 0.45, 100])); // the box out of the way
    res.before = await shaded(page);
    await page.evaluate((c) => window.prtkit.moveObject(1, c), cfg.centre);
    res.moved = await shaded(page);
    res.movedState = await page.evaluate(() => window.prtkit.state());
    res.dragged = await dragged(page, 1, 50);  // a real drag of the ball with the mouse, 50 px to the right
  }
"""


@needs_browser
def test_viewer_shades_the_animation_live_and_shadows_follow_a_moved_object(scene):
    t, plane = scene
    glb = t / "scene_dyn.glb"
    with served((glb, t / "sky.json"), (glb, t / "const.json")) as (sky, const):
        cfg = {"sky": sky, "constant": const, "times": TIMES, "rot": list(ROT), "centre": list(NEW_CENTRE)}
        res = run_page(PAGE, cfg, t, "dynamic", timeout=240)

    # 1. The page's frames against prtkit animate's .npz at the same times, and the turned light.
    with np.load(t / "sky.npz") as z:
        ref_rad, ref_pos, times = z["radiance"], z["positions"], z["times"]
    assert np.allclose(times, TIMES)
    errs = []
    for f, time in enumerate(TIMES):
        got = res["frames"][f]
        assert got["time"] == time
        rad, pos = frame_arrays(got)
        assert rad.shape == ref_rad[f].shape
        assert np.abs(pos - ref_pos[f]).max() < 1e-5
        errs.append(float(np.abs(rad - ref_rad[f]).max() / ref_rad[f].max()))
    frames = [np.asarray(g["radiance"]) for g in res["frames"]]
    assert np.abs(frames[0] - frames[2]).max() > 0.05 * np.abs(frames[0]).max(), "the animation changed nothing"
    prepared = prepare_scene(t / "scene.glb", BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS), spheres=1)
    assert prepared.stats["cache"] == "hit"  # the very bakes the .glb holds
    from prtkit.lights.io import load_light

    light = rotate(load_light(t / "sky.json"), euler_yxz(*ROT))
    ref_rot, _ = shade_frame(prepared, light, TIMES[-1], lights=[])
    rot = frame_arrays(res["rotated"])[0]
    errs.append(float(np.abs(rot - ref_rot).max() / ref_rot.max()))
    print(f"\nviewer vs prtkit animate (max |dB| / max B) at t = {TIMES} and turned: {errs}")
    assert max(errs) < 1e-5, errs
    assert res["playing"]["playing"] and res["playing"]["basis"] == "dynamic", res["playing"]
    assert "ms/frame" in res["readout"], res["readout"]

    # 2. The moved ball's shadow on the floor against the form factor at the new centre.
    v = plane.n_vertices
    before = frame_arrays(res["before"])[0][:v, 0]
    moved_rad, moved_pos = frame_arrays(res["moved"])
    moved, p = moved_rad[:v, 0], moved_pos[:v]
    cx, h, cz = NEW_CENTRE
    ref = 1.0 - R_BALL**2 * h / np.sqrt((p[:, 0] - cx) ** 2 + (p[:, 2] - cz) ** 2 + h * h) ** 3
    err = float(np.abs(moved - ref).max())
    dark_old, dark_new = p[np.argmin(before)], p[np.argmin(moved)]
    spacing = 4.0 / 16
    print(f"moved ball: floor vs 1 - r^2 h/d^3: max abs {err:.4f} (shadow depth {1 - ref.min():.3f}); "
          f"darkest floor vertex {dark_old[[0, 2]]} -> {dark_new[[0, 2]]}")  # fmt: skip
    assert err < 0.02, err
    assert np.hypot(dark_new[0] - cx, dark_new[2] - cz) <= spacing, dark_new
    assert np.hypot(dark_old[0] - cx, dark_old[2] - cz) > 1.0, dark_old  # it was elsewhere before the move
    assert not res["movedState"]["playing"]

    # 3. The mouse drag moved the ball (DragControls, in the camera-facing plane) and its shadow followed.
    dragged, dragged_pos = frame_arrays(res["dragged"])
    dragged, ball = dragged[:v, 0], dragged_pos[v : v + 162]
    c = ball.mean(axis=0)  # the icosphere's vertices are symmetric about its centre
    assert np.linalg.norm(c - NEW_CENTRE) > 0.5, c  # 50 px at this camera: about 1.3 units
    ref = 1.0 - R_BALL**2 * c[1] / np.sqrt((p[:, 0] - c[0]) ** 2 + (p[:, 2] - c[2]) ** 2 + c[1] ** 2) ** 3
    err_drag = float(np.abs(dragged - ref).max())
    print(f"dragged ball to {c}: floor vs 1 - r^2 h/d^3: max abs {err_drag:.4f}")
    assert err_drag < 0.02, err_drag


# 4. Local lights (KHR_lights_punctual point and spot, animated by their nodes), shaded in the page by SH
# gradients (dynamic.js addPointLight, a port of prtkit.lights.gradient.point_light), against prtkit animate.
LIT_TIMES = [0.0, 0.5]  # --frames 2 --fps 2
MOVED_LAMP = (-1.0, 1.5, -1.0)
DOWN_TILTED = (-0.5071911, -0.3803933, 0.0, 0.7733421)  # -Z along (1.5, -2, -0.5): at the floor and the ball


@pytest.fixture(scope="module")
def lit_scene(tmp_path_factory):
    t = tmp_path_factory.mktemp("dynamic_lights")
    plane, ball = grid_plane(12, 4.0), icosphere(2, R_BALL)
    half = [0, np.sin(np.pi / 4), 0, np.cos(np.pi / 4)]
    lamp = {"type": "point", "color": [1.0, 0.8, 0.6], "intensity": 6.0}
    spot = {
        "type": "spot",
        "color": [0.5, 0.7, 1.0],
        "intensity": 9.0,
        "spot": {"innerConeAngle": 0.3, "outerConeAngle": 1.1},
    }
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 0.6, 0.3), translation=(-0.5, H_BALL, 0),
                 times=np.array([0.0, 1.0]), translations=[[-0.5, H_BALL, 0], [0.5, H_BALL, 0.3]],
                 rotations=[[0, 0, 0, 1], half]),
        NodeSpec("lamp", light=lamp, translation=(0, 2.5, 0), times=np.array([0.0, 1.0]),
                 translations=[[0.0, 2.5, 0.0], [3.0, 2.0, 2.0]]),
        NodeSpec("spot", light=spot, translation=(-1.5, 2.0, 0.5), rotation=DOWN_TILTED),
    ]  # fmt: skip
    (t / "lit.glb").write_bytes(scene_glb(specs))
    save_light(t / "dim.json", constant(0.2, ORDER))
    common = ["--order", str(ORDER), "--spheres", "1", "--rays", str(RAYS), "--mode", "unshadowed"]
    runs = (("lit_dyn.glb", []), ("lit.npz", ["--frames", "2", "--fps", "2"]),
            ("unlit.npz", ["--frames", "2", "--fps", "2", "--no-local-lights"]))  # fmt: skip
    for out, extra in runs:
        r = run_prtkit(["animate", str(t / "lit.glb"), "--light", str(t / "dim.json"), *common, *extra,
                        "-o", str(t / out)])  # fmt: skip
        assert r.returncode == 0, r.stderr
    return t, plane


LIT_PAGE = """
  if (await opened(page, cfg.url)) {
    res.frames = await framesAt(page, cfg.times);
    res.info = await page.evaluate(() => document.getElementById("info").textContent);
    await page.evaluate((xyz) => window.prtkit.moveLight(0, xyz), cfg.lamp);
    res.movedLamp = await shaded(page);
    res.movedState = await page.evaluate(() => window.prtkit.state());
    res.dragged = await dragged(page, 3, -30);  // a real mouse drag of the spot's marker, 30 px to the left
    res.draggedState = await page.evaluate(() => window.prtkit.state());
  }
"""


@needs_browser
def test_viewer_shades_the_scenes_moving_point_and_spot_lights(lit_scene):
    import pygltflib

    t, plane = lit_scene
    info = pygltflib.GLTF2().load(str(t / "lit_dyn.glb")).extras["prtkit_dynamic"]
    assert [(lt["node"], lt["kind"]) for lt in info["lights"]] == [(2, "point"), (3, "spot")]
    assert info["lights"][0]["color"] == pytest.approx([6.0, 4.8, 3.6])  # colour x intensity
    res = view_page(t / "lit_dyn.glb", t / "dim.json", LIT_PAGE, t, "dynamic_lights", times=LIT_TIMES,
                    lamp=list(MOVED_LAMP))  # fmt: skip
    assert not res.get("error"), res
    assert "2 local lights" in res["info"], res["info"]
    with np.load(t / "lit.npz") as z, np.load(t / "unlit.npz") as u:
        ref, ref_pos, times, unlit = z["radiance"], z["positions"], z["times"], u["radiance"]
    assert np.allclose(times, LIT_TIMES)
    errs = []
    for f in range(len(LIT_TIMES)):
        rad, pos = frame_arrays(res["frames"][f])
        assert np.abs(pos - ref_pos[f]).max() < 1e-5
        errs.append(float(np.abs(rad - ref[f]).max() / ref[f].max()))
    # The local lights must carry most of the light, and the moving lamp must change the frame.
    assert np.abs(ref - unlit).max() > 0.5 * ref.max()
    assert np.abs(ref[0] - ref[1])[: plane.n_vertices].max() > 0.2 * ref.max()
    print(f"\nviewer with local lights vs prtkit animate (max |dB| / max B) at t = {LIT_TIMES}: {errs}")
    assert max(errs) < 1e-5, errs

    # The lamp moved by the API, then the spot dragged by its marker: against shade_frame with the scene's
    # lights at the page's positions (the spot keeps its direction).
    prepared = prepare_scene(t / "lit.glb", BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS), spheres=1)
    assert prepared.stats["cache"] == "hit"
    from prtkit.kinds.dynamic.scene import scene_lights
    from prtkit.lights.io import load_light

    dim = load_light(t / "dim.json")
    posed = scene_lights(prepared.scene, prepared.scene.world_matrices(LIT_TIMES[-1]))
    spot0 = posed[1].position.copy()
    moved = []
    for key in ("movedState", "draggedState"):
        st = res[key]
        assert not st["playing"]
        lights = [replace(lt, position=np.asarray(p, float)) for lt, p in zip(posed, st["lights"])]
        want, _ = shade_frame(prepared, dim, LIT_TIMES[-1], lights=lights)
        got = frame_arrays(res["movedLamp" if key == "movedState" else "dragged"])[0]
        moved.append(float(np.abs(got - want).max() / want.max()))
    np.testing.assert_allclose(res["movedState"]["lights"][0], MOVED_LAMP, atol=1e-6)
    drag = float(np.linalg.norm(np.asarray(res["draggedState"]["lights"][1]) - spot0))
    print(f"moved lamp, dragged spot ({drag:.2f} units): viewer vs shade_frame {moved}")
    assert drag > 0.2, drag  # the drag moved the spot
    assert max(moved) < 1e-5, moved
