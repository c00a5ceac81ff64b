"""Shadow fields in the dynamic viewer (issue 28; docs/dynamic.md, "Shadow fields").

The .glb carries each distinct occlusion field (``dynamic_scene_glb(prepared, fields)``, method "fields"), and
the page's worker looks the blockers up, rotates and multiplies them (viewer/src/kinds/dynamic/dynamic_fields.js,
a port of prtkit.relight.shadow_field).  In headless Chromium (playwright-core):

1. at two times of a turning, moving box over a floor the page's per-vertex radiance (window.prtkit.radiance())
   equals :func:`prtkit.kinds.dynamic.fields.shade_frame_fields` of the same prepared scene and fields
   (float32 coefficients on both sides, float64 math: bound 1e-4 of the frame's largest radiance);
2. moving the box (window.prtkit.moveObject, what a drag does) moves its shadow: the page equals
   ``shade_frame_fields`` of the scene with the box's node at the new place, and a real mouse drag of the box
   changes the floor's shadow again.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from browser import frame_arrays, needs_browser, view_page
from meshes import grid_plane
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.animate_glb import dynamic_scene_glb
from prtkit.kinds.dynamic.fields import prepare_fields, shade_frame_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.lights.analytic import constant, directional
from prtkit.lights.io import load_light, save_light
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions

ORDER, RAYS = 4, 32
TIMES = [0.0, 1.0]
MOVED = (-0.9, 0.7, 0.6)
FIELD = FieldOptions(order=ORDER, shells=6, n_theta=9, n_phi=16, rays=64)


def _specs(box_translation=None):
    plane = grid_plane(12, 4.0)
    box = trimesh.creation.box((0.8, 0.3, 0.6))
    q = [[0, np.sin(a / 2), 0, np.cos(a / 2)] for a in (0.0, 0.8)]
    keys = [[0.3, 0.6, 0.0], [-0.2, 0.8, 0.3]]
    if box_translation is not None:  # the box held where the page moved it (its rotation keys kept)
        keys = [list(box_translation)] * 2
    return [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("box", np.asarray(box.vertices), np.asarray(box.faces), color=(0.5, 0.8, 1),
                 translation=tuple(keys[0]), times=np.array(TIMES), translations=keys, rotations=q),
    ]  # fmt: skip


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    t = tmp_path_factory.mktemp("fields_view")
    (t / "scene.glb").write_bytes(scene_glb(_specs()))
    save_light(t / "sky.json", constant(0.4, ORDER) + directional([0.4, 1.0, 0.3], 2.0, order=ORDER))
    ps = prepare_scene(t / "scene.glb", BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS), spheres=1)
    fields = prepare_fields(ps, FIELD)
    (t / "scene_fields.glb").write_bytes(dynamic_scene_glb(ps, fields))
    return t, ps, fields


def test_glb_carries_each_distinct_field(scene):
    import pygltflib

    t, ps, fields = scene
    g = pygltflib.GLTF2().load(str(t / "scene_fields.glb"))
    info = g.extras["prtkit_dynamic"]
    assert info["method"] == "fields" and len(info["fields"]) == 1
    assert info["meshes"][0]["field"] == -1 and info["meshes"][1]["field"] == 0  # the open floor casts nothing
    f = info["fields"][0]
    assert f["grid"] == list(fields[1].coeffs.shape) and np.allclose(f["radii"], fields[1].radii)
    acc = g.accessors[f["coeffs"]]
    assert acc.count == fields[1].coeffs.size and acc.componentType == 5126


PAGE = """
  if (await opened(page, cfg.url)) {
    res.frames = await framesAt(page, cfg.times);
    await page.evaluate(() => window.prtkit.setTime(0));
    await page.evaluate((c) => window.prtkit.moveObject(1, c), cfg.moved);
    res.moved = await shaded(page);
    res.dragged = await dragged(page, 1, 60);
  }
"""


@needs_browser
def test_viewer_shades_shadow_fields_and_the_shadow_follows_a_drag(scene):
    t, ps, fields = scene
    res = view_page(t / "scene_fields.glb", t / "sky.json", PAGE, t, "fields", times=TIMES, moved=list(MOVED))
    light = load_light(t / "sky.json")
    errs = []
    for k, time in enumerate(TIMES):
        rad, got_pos = frame_arrays(res["frames"][k])
        ref, pos = shade_frame_fields(ps, fields, light, time, lights=[])
        assert rad.shape == ref.shape
        assert np.abs(got_pos - pos).max() < 1e-5
        errs.append(float(np.abs(rad - ref).max() / np.abs(ref).max()))
    print(f"\nviewer vs shade_frame_fields (max |dB| / max B) at t = {TIMES}: {errs}")
    assert max(errs) < 1e-4, errs

    # The box moved by the page: against shade_frame_fields of the scene with the box's node there.
    (t / "moved.glb").write_bytes(scene_glb(_specs(MOVED)))
    moved_ps = prepare_scene(t / "moved.glb", BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS), spheres=1)
    ref_moved, _ = shade_frame_fields(moved_ps, fields, light, 0.0, lights=[])
    moved = frame_arrays(res["moved"])[0]
    err_moved = float(np.abs(moved - ref_moved).max() / np.abs(ref_moved).max())
    v = ps.objects[0].mesh.n_vertices
    before = frame_arrays(res["frames"][0])[0][:v, 0]
    dragged = frame_arrays(res["dragged"])[0][:v, 0]
    change = float(np.abs(dragged - moved[:v, 0]).max() / np.abs(moved[:v, 0]).max())
    print(f"moved box: vs shade_frame_fields {err_moved:.2e}; the drag changed the floor by {change:.3f} (relative)")
    assert err_moved < 1e-4, err_moved
    assert np.abs(moved[:v, 0] - before).max() > 0.02 * before.max(), "moving the box changed no shadow"
    assert change > 0.02, "the drag changed no shadow"
