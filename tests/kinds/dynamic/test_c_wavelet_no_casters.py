"""A wavelet-fields scene where nothing casts a shadow (``prtkit animate SCENE --shadows fields --basis wavelet -o
X.glb`` with open meshes only: a floor and an emissive ceiling panel, moving and turning): the block's empty
``fields`` list (and with ``--no-local-lights`` its empty ``sources``) is dropped by the glTF writers (pygltflib
here, glTF-Transform's ``copy``), and the file must still be read, by ``prtkit view``'s check and by
:func:`~prtkit.kinds.dynamic.wavelet_glb_read.read_wavelet_scene`, into the shading that ``-o OUT.npz`` of the same
command gives (an independent path: the CLI's frames in memory, never through the file), within float32; a file
whose mesh names a field it does not hold is refused in one line."""

from __future__ import annotations

import json
import math
import shutil
import struct
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from browser import frame_arrays, needs_browser, view_page
from hostile import assert_refused, run_prtkit
from meshes import grid_plane
from prtkit.errors import InputError
from prtkit.io.gltf import read_accessor
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.images import write_image
from prtkit.kinds.dynamic.animate_glb import check_dynamic_view, dynamic_info
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.wavelet_fields import WaveletScene, light_cube, shade_frame_wavelet
from prtkit.kinds.dynamic.wavelet_glb_read import read_wavelet_scene
from prtkit.kinds.dynamic.wavelet_sources import shade_frame_wavelet_sources
from prtkit.transfer import BakeOptions

N, TERMS = 4, 40
TIMES = [0.0, 1.0]
FLAGS = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", N, "--field-terms", 24, "--terms", TERMS]
CLI = Path(__file__).resolve().parents[3] / "viewer/node_modules/@gltf-transform/cli/bin/cli.js"


def quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def emissive_glb(glb: bytes, mesh_index: int, emitter_faces: int) -> bytes:
    """``glb`` with mesh ``mesh_index``'s one primitive split into its first ``emitter_faces`` triangles, of an
    emissive material (factor (1, 5/6, 1/2) x KHR_materials_emissive_strength 6), and the rest (as
    tests/kinds/test_srf_scene.py's make_emissive; the BIN chunk kept as it is)."""
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    prim = doc["meshes"][mesh_index]["primitives"][0]
    acc = doc["accessors"][prim["indices"]]
    rest = dict(acc, count=acc["count"] - 3 * emitter_faces, byteOffset=acc.get("byteOffset", 0) + 12 * emitter_faces)
    acc["count"] = 3 * emitter_faces
    doc["accessors"].append(rest)
    strength = {"KHR_materials_emissive_strength": {"emissiveStrength": 6.0}}
    doc["materials"].append({"emissiveFactor": [1.0, 5 / 6, 0.5], "extensions": strength})
    doc["meshes"][mesh_index]["primitives"].append(dict(prim, indices=len(doc["accessors"]) - 1))
    prim["material"] = len(doc["materials"]) - 1
    doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest_bytes = glb[20 + n :]
    head = b"glTF" + struct.pack("<II", 2, 20 + len(text) + len(rest_bytes)) + struct.pack("<I", len(text))
    return head + b"JSON" + text + rest_bytes


def sky_map(path):
    """An equirect 32 x 16 sky: a gradient from 0.1 (below) to 1 (above) with a bright patch of 20 off the axes,
    so that the panel's turn changes the light its frame sees."""
    h, w = 16, 32
    pix = np.empty((h, w, 3), np.float32)
    pix[...] = np.linspace(1.0, 0.1, h, dtype=np.float32)[:, None, None] * np.array([1.0, 0.9, 0.8], np.float32)
    pix[3:5, 9:12] = 20.0
    write_image(path, pix)


def no_caster_scene(path):
    """A floor and, over it, a small panel facing down (half its triangles emissive), both open: nothing casts."""
    floor, panel = grid_plane(8, 3.0), grid_plane(4, 0.8)
    specs = [
        NodeSpec("floor", floor.positions, floor.faces, color=(1, 1, 1)),
        NodeSpec(
            "panel",
            panel.positions,
            panel.faces[:, ::-1],  # facing -Y, at the floor
            color=(0.9, 0.8, 0.7),
            times=np.array(TIMES),
            # off the floor's grid at t = 0: a floor vertex straight below sits on the pole of the field's direction
            # grid, where the page's float32 nearest-texel reads and the float64 ones differ (test_viewer_wavelet_lamps)
            translations=[[0.03, 1.0, 0.02], [0.4, 0.9, -0.2]],
            rotations=[quat((1, 0, 0), 0), quat((1, 0, 0.5), 30)],
        ),
    ]
    path.write_bytes(emissive_glb(scene_glb(specs), 1, 16))
    return path


def gltf_transform_copy(src, dst):
    node = shutil.which("node")
    if node is None or not CLI.is_file():
        pytest.skip("node or viewer/node_modules/@gltf-transform/cli is missing (cd viewer && npm ci)")
    import subprocess

    r = subprocess.run([node, str(CLI), "copy", str(src), str(dst)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return dst


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    d = tmp_path_factory.mktemp("wnocast")
    no_caster_scene(d / "scene.glb")
    sky_map(d / "sky.exr")
    runs = {
        "lit.glb": [],
        "lit.npz": ["--frames", 2, "--fps", 1],
        "dark.glb": ["--no-local-lights"],
        "dark.npz": ["--no-local-lights", "--frames", 2, "--fps", 1],
    }
    for out, more in runs.items():
        r = run_prtkit(
            ["animate", d / "scene.glb", *FLAGS, "--light", d / "sky.exr", "-o", d / out, *more], timeout=300
        )
        assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    for name in ("lit", "dark"):
        gltf_transform_copy(d / f"{name}.glb", d / f"{name}.gt.glb")
    return d


def _file_radiance(path, scene, sky, t):
    """(V, 3) at time ``t`` from what the file holds: each mesh's transfer rows and lamps (read back), its albedo
    and glow (its ``_albedo`` and ``_selfLight`` accessors), posed as the scene's nodes are."""
    info, fields, rows, lamps = read_wavelet_scene(path)
    assert fields == []
    ps = prepare_scene(scene, BakeOptions(mode="unshadowed", order=1), cache=False)
    g = pygltflib.GLTF2().load(str(path))
    objs = info["objects"]
    assert len(objs) == len(ps.objects)
    glow = []
    for o, obj in zip(ps.objects, objs):
        attrs = g.meshes[obj["mesh"]].primitives[0].attributes
        albedo = read_accessor(g, path, attrs._albedo, {})
        np.testing.assert_array_equal(albedo, np.asarray(o.albedo, np.float32))
        o.albedo = albedo.astype(np.float64)  # what the page multiplies by: the file's
        own = getattr(attrs, "_selfLight", None)
        glow.append(read_accessor(g, path, own, {}) if own is not None else np.zeros((o.mesh.n_vertices, 3)))
    ws = WaveletScene([None] * len(objs), [rows[obj["mesh"]] for obj in objs], N)
    cube = light_cube(sky, N)
    b, _ = shade_frame_wavelet(ps, ws, cube, t, TERMS)
    per_object = [lamps[m["lamp"]] if m["lamp"] >= 0 else None for m in (info["meshes"][o["mesh"]] for o in objs)]
    if any(s is not None for s in per_object):
        b = b + shade_frame_wavelet_sources(ps, ws, per_object, t)
    return b + np.vstack(glow)


@pytest.mark.parametrize("name", ["lit", "dark"])
def test_a_scene_without_casters_reads_back_through_gltf_transform(made, name):
    d = made
    ref = np.load(d / f"{name}.npz")
    assert np.allclose(ref["times"], TIMES)
    for f in (d / f"{name}.glb", d / f"{name}.gt.glb"):
        w = dynamic_info(f)["wavelet"]
        assert "fields" not in w, "glTF writers drop the empty list: the reader must not need it"
        assert ("sources" in w) == (name == "lit")
        check_dynamic_view(f, d / "sky.exr")  # what prtkit view checks before it serves the file
        info, fields, rows, lamps = read_wavelet_scene(f)
        assert fields == [] and len(lamps) == (name == "lit") and len(rows) == 2
        assert [m["field"] for m in info["meshes"]] == [-1, -1]
        for k, t in enumerate(TIMES):
            got = _file_radiance(f, d / "scene.glb", d / "sky.exr", t)
            want = ref["radiance"][k].astype(np.float64)
            err = np.abs(got - want).max() / np.abs(want).max()
            print(f"\n{f.name} t {t}: max |dB| / max B = {err:.2e}")
            assert err < 1e-5, err  # float32: the file's transfer, albedo and glow, and the stored frames
    # the lamp lights the floor, and moves: a wrong pose or a lost lamp could not pass the bound above
    lit, dark = (np.load(d / f"{k}.npz")["radiance"] for k in ("lit", "dark"))
    floor = 81
    assert np.abs(lit[:, :floor] - dark[:, :floor]).max() > 0.05 * np.abs(dark[:, :floor]).max()
    assert np.abs(lit[1, :floor] - lit[0, :floor]).max() > 1e-3 * np.abs(lit[:, :floor]).max()


def _edited(src, dst, edit):
    g = pygltflib.GLTF2().load(str(src))
    edit(g.extras["prtkit_dynamic"])
    dst.write_bytes(b"".join(g.save_to_bytes()))
    return dst


HOSTILE = {
    "mesh names a missing field": (
        lambda info: info["meshes"][1].update(field=0),
        "mesh 1 field 0 is not -1 or an index into the file's 0 fields",
    ),
    "mesh names a missing lamp": (
        lambda info: info["meshes"][0].update(lamp=1),
        "mesh 0 lamp 1 is not -1 or an index into the file's 1 sources",
    ),
    "fields not a list": (lambda info: info["wavelet"].update(fields={"a": 1}), "fields is not a list"),
    "field type": (lambda info: info["meshes"][0].update(field=True), "mesh 0 field True"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_mesh_naming_a_field_the_file_lacks_is_refused(made, tmp_path, case):
    edit, words = HOSTILE[case]
    bad = _edited(made / "lit.gt.glb", tmp_path / "bad.glb", edit)
    with pytest.raises(InputError, match=words) as exc:
        read_wavelet_scene(bad)
    assert "\n" not in str(exc.value) and "bad.glb" in str(exc.value)


def test_view_refuses_a_missing_field_in_one_line(made, tmp_path):
    bad = _edited(made / "dark.gt.glb", tmp_path / "bad.glb", lambda info: info["meshes"][0].update(field=0))
    r = run_prtkit(["view", bad, "--light", made / "sky.exr", "--no-open", "--port", 0])
    assert_refused(r, message="mesh 0 field 0 is not -1 or an index into the file's 0 fields")


PAGE = """
  if (await opened(page, cfg.url)) res.frames = await framesAt(page, cfg.times);
"""


@needs_browser
@pytest.mark.parametrize("name", ["lit", "dark"])
def test_the_page_shades_a_scene_without_casters(made, name):
    """The page (dynamic_wavelet.js: no ``fields`` in the block) on glTF-Transform's file (which also interleaves
    the vertex attributes: the page must not read an attribute's ``.array`` as its values) against ``-o OUT.npz``
    of the same command.

    Bound: float32 sums on the GPU, 1e-5 of the peak as tests/viewer/test_viewer_wavelet_lamps.py's (measured
    2e-7); the lamp is off the floor's grid, so no floor vertex sits on its field's pole, where that test allows
    3 % for a nearest-texel read whose float32 direction falls in the neighbouring texel."""
    d = made
    res = view_page(d / f"{name}.gt.glb", d / "sky.exr", PAGE, d, f"c_nocast_{name}", size="128x128", times=TIMES)
    ref = np.load(d / f"{name}.npz")
    floor = 81
    for k, t in enumerate(TIMES):
        got, pos = frame_arrays(res["frames"][k])
        want = ref["radiance"][k].astype(np.float64)
        assert got.shape == want.shape
        np.testing.assert_allclose(pos, ref["positions"][k], rtol=0, atol=1e-5)
        e = {
            "floor": float(np.abs(got - want)[:floor].max() / np.abs(want[:floor]).max()),
            "panel": float(np.abs(got - want)[floor:].max() / np.abs(want[floor:]).max()),
        }
        print(f"\npage vs prtkit animate -o OUT.npz ({name}.gt.glb, t {t}): {e}")
        assert max(e.values()) < 1e-5, e
