"""Source radiance fields in the dynamic viewer (issue 28; docs/dynamic.md, "Source radiance fields").

A lamp (an emissive cube in a shade open at the bottom, as tests/kinds/test_srf_scene.py builds it) moving and
turning over a floor, a plate between them.  ``dynamic_scene_glb(prepared, fields, sources)`` writes the lamp's
source field beside the occlusion fields, and the page's worker adds its light (viewer/src/kinds/dynamic/
dynamic_sources.js) to the distant light's.  The reference is the library: :func:`shade_frame_fields` (the
distant light) plus :func:`shade_frame_sources` (the lamp; tested against ray casting in test_srf_scene.py).
In headless Chromium (playwright-core):

1. at two times the page's per-vertex radiance equals the reference (bound 1e-4 of the frame's largest
   radiance), and the lamp's part is a large share of it (so a page that ignored the source would fail);
2. the lamp moved by the page (window.prtkit.moveObject, what a drag does) lights the floor where the library
   says it would, there, and a real mouse drag of the lamp moves its light again;
3. the same scene written without sources (the lamp off) gives the plain shadow-field result.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import trimesh

from browser import needs_browser, run_page
from meshes import grid_plane
from prtkit.cli import viewer_server as vs
from prtkit.errors import ParameterError
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.animate_glb import dynamic_scene_glb
from prtkit.kinds.dynamic.fields import prepare_fields, shade_frame_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.self_light import scene_self_light
from prtkit.kinds.dynamic.sources import prepare_sources, shade_frame_sources
from prtkit.lights.analytic import constant, directional
from prtkit.lights.io import load_light, save_light
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions

ORDER, RAYS = 4, 32
TIMES = [0.0, 1.0]
MOVED = (-0.6, 1.0, 0.4)
FIELD = FieldOptions(order=ORDER, shells=6, n_theta=9, n_phi=16, rays=64)
EMISSION = [1.0, 5 / 6, 0.5]  # x emissiveStrength 6: radiance (6, 5, 3)


def lamp():
    """(vertices, faces, bulb faces): an emissive 0.16 cube inside a 0.5 cube shade without its bottom."""
    bulb = trimesh.creation.box(extents=(0.16, 0.16, 0.16))
    bulb.apply_translation([0.0, 0.1, 0.0])
    shade = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    keep = shade.face_normals[:, 1] > -0.5
    return np.vstack([bulb.vertices, shade.vertices]), np.vstack([bulb.faces, shade.faces[keep] + 8]), len(bulb.faces)


def lit_glb(lamp_translation=None) -> bytes:
    """The scene's .glb, the lamp's first triangles (the bulb) given an emissive material."""
    v, f, bulb = lamp()
    plane = grid_plane(12, 4.0)
    plate = trimesh.creation.box(extents=(0.5, 0.04, 0.5))
    keys = [[0.0, 1.1, 0.0], [0.45, 0.95, -0.3]] if lamp_translation is None else [list(lamp_translation)] * 2
    a = np.radians(35) / 2
    turn = [*(np.array([1.0, 0.0, 0.6]) / np.linalg.norm([1.0, 0.0, 0.6]) * np.sin(a)), np.cos(a)]
    glb = scene_glb([
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("lamp", v, f, translation=tuple(keys[0]), times=np.array(TIMES), translations=keys,
                 rotations=[[0.0, 0.0, 0.0, 1.0], turn]),
        NodeSpec("plate", np.asarray(plate.vertices), np.asarray(plate.faces), translation=(0.3, 0.5, 0.1)),
    ])  # fmt: skip
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    prim = doc["meshes"][1]["primitives"][0]
    acc = doc["accessors"][prim["indices"]]
    doc["accessors"].append(dict(acc, count=acc["count"] - 3 * bulb, byteOffset=acc.get("byteOffset", 0) + 12 * bulb))
    acc["count"] = 3 * bulb
    strength = {"KHR_materials_emissive_strength": {"emissiveStrength": 6.0}}
    doc["materials"].append({"emissiveFactor": EMISSION, "extensions": strength})
    doc["meshes"][1]["primitives"].append(dict(prim, indices=len(doc["accessors"]) - 1))
    prim["material"] = len(doc["materials"]) - 1
    doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + n :]
    return b"glTF" + struct.pack("<III", 2, 20 + len(text) + len(rest), len(text)) + b"JSON" + text + rest


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    t = tmp_path_factory.mktemp("sources_view")
    (t / "scene.glb").write_bytes(lit_glb())
    save_light(t / "sky.json", constant(0.01, ORDER) + directional([0.4, 1.0, 0.3], 0.05, order=ORDER))
    ps = prepare_scene(t / "scene.glb", BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS), spheres=1, cache=False)
    fields = prepare_fields(ps, FIELD, cache=False)
    sources = prepare_sources(ps, FIELD, cache=False)
    # with each lamp's glow and own light, as prtkit animate -o X.glb writes it (the page adds it every frame)
    (t / "lit.glb").write_bytes(dynamic_scene_glb(ps, fields, sources, self_light=scene_self_light(ps)))
    (t / "off.glb").write_bytes(dynamic_scene_glb(ps, fields))
    return t, ps, fields, sources


def test_glb_carries_the_lamps_source_field_by_channel(scene):
    import pygltflib

    t, ps, fields, sources = scene
    assert sources[1] is not None and sources[0] is None and sources[2] is None
    g = pygltflib.GLTF2().load(str(t / "lit.glb"))
    info = g.extras["prtkit_dynamic"]
    assert [m["source"] for m in info["meshes"]] == [-1, 0, -1] and len(info["sources"]) == 1
    s = info["sources"][0]
    assert s["grid"] == list(sources[1].coeffs.shape[:4]) and np.allclose(s["radii"], sources[1].radii)
    blob = g.binary_blob()
    for c, a in enumerate(s["coeffs"]):  # each channel's table, as the lamp's field holds it
        acc = g.accessors[a]
        view = g.bufferViews[acc.bufferView]
        off = (view.byteOffset or 0) + (acc.byteOffset or 0)
        got = np.frombuffer(blob, "<f4", acc.count, off)
        assert np.array_equal(got, sources[1].coeffs[..., c].ravel())
    assert "sources" not in pygltflib.GLTF2().load(str(t / "off.glb")).extras["prtkit_dynamic"]
    with pytest.raises(ParameterError) as e:
        dynamic_scene_glb(ps, None, sources)
    assert e.value.parameter == "shadows"


PAGE = """
  res.frames = [];
  for (const [key, url] of [["lit", cfg.lit], ["off", cfg.off]]) {
    await page.goto(url);
    await ready(page);
    res.error = await page.evaluate(() => window.prtkitError);
    if (res.error) break;
    res[key] = [];
    for (const t of cfg.times) {
      await page.evaluate((t) => window.prtkit.setTime(t), t);
      res[key].push(await page.evaluate(() => window.prtkit.radiance()));
    }
    if (key === "lit") {
      await page.evaluate(() => window.prtkit.setTime(0));
      await page.evaluate((c) => window.prtkit.moveObject(1, c), cfg.moved);
      res.moved = await shaded(page);
      res.dragged = await dragged(page, 1, 40);  // a real mouse drag, then the shading of that state
    }
  }
"""


def _err(page_frame, ref) -> float:
    rad = np.asarray(page_frame["radiance"]).reshape(-1, 3)
    assert rad.shape == ref.shape
    return float(np.abs(rad - ref).max() / np.abs(ref).max())


@needs_browser
def test_viewer_adds_the_lamps_light_as_shade_frame_sources_and_it_follows_the_lamp(scene):
    t, ps, fields, sources = scene
    with (
        vs.ViewerServer(t / "lit.glb", t / "sky.json", port=0).start() as lit,
        vs.ViewerServer(t / "off.glb", t / "sky.json", port=0).start() as off,
    ):
        page = dict(size="128x128", camera="30,25", ui=0, loop=0, time=0)
        urls = {"lit": lit.page_url(**page), "off": off.page_url(**page)}
        res = run_page(PAGE, {**urls, "times": TIMES, "moved": list(MOVED)}, t, "sources", timeout=300)
    light = load_light(t / "sky.json")
    errs, off_errs, shares = [], [], []
    for k, time in enumerate(TIMES):
        distant, pos = shade_frame_fields(ps, fields, light, time, lights=[])
        lamp = shade_frame_sources(ps, fields, sources, time) + scene_self_light(ps)
        assert np.abs(np.asarray(res["lit"][k]["positions"]).reshape(-1, 3) - pos).max() < 1e-5
        errs.append(_err(res["lit"][k], distant + lamp))
        off_errs.append(_err(res["off"][k], distant))
        shares.append(float(np.abs(lamp).max() / np.abs(distant + lamp).max()))
    print(f"\nviewer vs shade_frame_fields + shade_frame_sources (max |dB| / max B) at t = {TIMES}: {errs}")
    print(f"lamp off: vs shade_frame_fields {off_errs}; the lamp's share of the largest radiance {shares}")
    assert max(errs) < 1e-4, errs
    bulb = np.asarray(res["lit"][0]["radiance"]).reshape(-1, 3)[ps.objects[0].mesh.n_vertices :][:8]
    glow = np.array(EMISSION) * 6.0
    assert np.all(bulb >= glow - 1e-5), bulb[:2]  # the page draws the bulb's glow (plus the sky's light on it)
    assert max(off_errs) < 1e-4, off_errs
    assert min(shares) > 0.2, shares  # a page that ignored the lamp would be far outside the bound

    # The lamp moved by the page: the library's shading of the scene with the lamp's node there.
    (t / "moved.glb").write_bytes(lit_glb(MOVED))
    opt = BakeOptions(mode="unshadowed", order=ORDER, rays=RAYS)
    moved_ps = prepare_scene(t / "moved.glb", opt, spheres=1, cache=False)
    ref = shade_frame_fields(moved_ps, fields, light, 0.0, lights=[])[0]
    ref += shade_frame_sources(moved_ps, fields, sources, 0.0) + scene_self_light(moved_ps)
    err_moved = _err(res["moved"], ref)
    v = ps.objects[0].mesh.n_vertices
    before = np.asarray(res["lit"][0]["radiance"]).reshape(-1, 3)[:v, 0]
    after = np.asarray(res["moved"]["radiance"]).reshape(-1, 3)[:v, 0]
    change = float(np.abs(after - before).max() / before.max())
    print(f"moved lamp: vs the library {err_moved:.2e}; the floor changed by {change:.3f} (relative)")
    assert err_moved < 1e-4, err_moved
    assert change > 0.2, "moving the lamp moved no light"
    dragged = np.asarray(res["dragged"]["radiance"]).reshape(-1, 3)[:v, 0]
    drag_change = float(np.abs(dragged - after).max() / after.max())
    print(f"a mouse drag of the lamp changed the floor by {drag_change:.3f} (relative)")
    assert drag_change > 0.05, "dragging the lamp moved no light"
