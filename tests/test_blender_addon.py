"""The Blender add-on (blender/prtkit_blender) headless in PyPI bpy (.venv-blender, `make blender-venv`).

tools/blender_addon_check.py registers the add-on's classes, bakes Suzanne through the panel's operator,
relights under a bundled HDRI at a rotation of 30 degrees, moves the slider to 90 and dumps what the mesh
holds.  The references are computed here, in prtkit's own environment and independently of the add-on's
code: the positions mapped to the glTF frame by hand ((x, y, z)_Blender -> (x, z, -y)), prtkit's bake of
that mesh (same options and seed), and prtkit's light of the same EXR file read by prtkit (not by
Blender) turned by the same angle about +Y, relit with relight_bake.

tools/blender_glb_relight.py imports a .glb baked by the CLI with Blender's glTF importer (its
``extras.prtkit`` arrives as an ID property group), relights it through the operator and renders it with
Cycles (64 x 64): the colours match prtkit's relight of the same file and the render shows them through the
add-on's material (Color Attribute -> Emission).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from prtkit.cli import main as cli_main
from prtkit.geometry import finish_mesh
from prtkit.kinds.sh import load_glb
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.sh.relight import relight_bake, resolve_light
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[1]
BLENDER_PY = Path(os.environ.get("PRTKIT_BLENDER_PYTHON", ROOT / ".venv-blender" / "bin" / "python"))
HDRI = ROOT / "src" / "prtkit" / "data" / "hdri" / "venice_sunset_512.exr"
needs_bpy = pytest.mark.skipif(
    not BLENDER_PY.is_file(),
    reason=f"{BLENDER_PY} is absent: `make blender-venv` builds it (PyPI bpy 5.0.1 needs CPython 3.11)",
)


def _rot_y(deg: float) -> np.ndarray:
    t = np.radians(deg)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.fixture(scope="module")
def addon_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("addon") / "addon.json"
    r = subprocess.run(
        [str(BLENDER_PY), str(ROOT / "tools" / "blender_addon_check.py"), str(out), str(HDRI), str(ROOT / "blender")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return json.loads(out.read_text())


@needs_bpy
def test_addon_bake_matches_prtkit(addon_run):
    d = addon_run
    p = np.asarray(d["positions"]).reshape(-1, 3)
    mesh = finish_mesh("suzanne", np.stack([p[:, 0], p[:, 2], -p[:, 1]], 1), np.asarray(d["faces"]).reshape(-1, 3))
    ref = bake_mesh(mesh, BakeOptions(mode="shadowed", order=3, rays=64, channels=1))
    stored = np.hstack([np.asarray(c).reshape(-1, 4) for c in d["transfer_columns"]])
    assert d["meta"]["order"] == 3 and d["meta"]["channels"] == 1 and d["meta"]["mode"] == "shadowed"
    np.testing.assert_allclose(stored[:, :9], ref.transfer[:, 0], rtol=0, atol=1e-6)
    assert not stored[:, 9:].any()
    # Shadowed Suzanne: the transfer is not the unshadowed cosine (so this bake has occlusion in it).
    assert np.abs(ref.transfer[:, 0, 0]).min() < 0.8 * np.abs(ref.transfer[:, 0, 0]).max()


@needs_bpy
@pytest.mark.parametrize("angle", [30, 90])
def test_addon_relight_matches_prtkit(addon_run, angle):
    d = addon_run
    p = np.asarray(d["positions"]).reshape(-1, 3)
    mesh = finish_mesh("suzanne", np.stack([p[:, 0], p[:, 2], -p[:, 1]], 1), np.asarray(d["faces"]).reshape(-1, 3))
    bake = bake_mesh(mesh, BakeOptions(mode="shadowed", order=3, rays=64, channels=1))
    want = relight_bake(bake, resolve_light(HDRI, 3, rotate=_rot_y(angle)))
    got = np.asarray(d[f"radiance_{angle}"]).reshape(-1, 3)
    # Blender's image pixels are box-filtered to 256 wide and summed per pixel; prtkit projects the EXR
    # exactly: about 1 % apart.  A wrong frame or rotation sense is 40-75 % off (measured).
    assert np.abs(got - want).max() <= 0.03 * want.max()
    assert d["active_color"] == "prtkit_radiance" and d["panel"] == "PRT"


GLB_ANGLE = 30


@pytest.fixture(scope="module")
def glb_run(tmp_path_factory):
    """A .glb baked by the CLI, imported by Blender's glTF importer, relit through the add-on and rendered."""
    d = tmp_path_factory.mktemp("glb_relight")
    trimesh.creation.icosphere(subdivisions=2).export(d / "ico.ply")
    assert cli_main(["bake", str(d / "ico.ply"), "-o", str(d / "ico.glb"), "--mode", "shadowed", "--order", "3",
                     "--rays", "16", "--seed", "0", "--threads", "1", "--quiet"]) == 0  # fmt: skip
    r = subprocess.run(
        [str(BLENDER_PY), str(ROOT / "tools" / "blender_glb_relight.py"), str(d / "out.json"), str(d / "ico.glb"),
         str(HDRI), str(ROOT / "blender"), str(GLB_ANGLE)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-4000:]
    return d / "ico.glb", json.loads((d / "out.json").read_text())


@needs_bpy
def test_addon_relights_a_cli_glb_after_blenders_importer(glb_run):
    """Issue 24: the importer keeps extras.prtkit as an IDPropertyGroup (was a TypeError in json.loads)."""
    glb, d = glb_run
    assert d["stored_type"] == "IDPropertyGroup" and d["meta"]["attributes"] == ["_prt0", "_prt1", "_prt2"]
    bake = load_glb(glb)
    want = relight_bake(bake, resolve_light(HDRI, 3, rotate=_rot_y(GLB_ANGLE)))
    p = np.asarray(d["positions"]).reshape(-1, 3)  # Blender's frame: glTF (x, y, z) -> (x, -z, y)
    dist = np.linalg.norm(np.stack([p[:, 0], p[:, 2], -p[:, 1]], 1)[:, None] - bake.positions[None], axis=2)
    idx = dist.argmin(1)
    assert dist[np.arange(len(p)), idx].max() < 1e-6 and len(set(idx.tolist())) == len(bake.positions)
    got = np.asarray(d["radiance"]).reshape(-1, 3)
    assert np.abs(got - want[idx]).max() <= 0.03 * want.max()
    assert d["active_color"] == "prtkit_radiance"


@needs_bpy
def test_relit_colours_reach_the_material_and_the_render(glb_run):
    """The material links the colour attribute to the surface output, and a Cycles render of the object
    shows the relit colours: its pixels lie within the vertices' range (emission interpolated over each
    triangle) and their mean is the mean of the vertices' colours weighted by how much of each faces the
    camera (measured 0.3 % apart; the test allows 5 %)."""
    _, d = glb_run
    assert d["materials"] == ["prtkit_radiance"] and d["attribute_layers"] == ["prtkit_radiance"]
    links = {(a, b): (c, e) for a, b, c, e in d["links"]}
    assert links[("ShaderNodeVertexColor", "Color")] == ("ShaderNodeEmission", "Color")
    assert links[("ShaderNodeEmission", "Emission")] == ("ShaderNodeOutputMaterial", "Surface")
    px = np.asarray(d["pixels"]).reshape(64, 64, 4)
    inside = px[..., 3] > 0.99
    assert inside.sum() > 0.3 * inside.size  # the sphere fills about 40 % of the frame
    seen = px[inside][:, :3]
    rad = np.asarray(d["radiance"]).reshape(-1, 3)
    assert seen.mean() > 0.1 * rad.mean()  # not black
    assert (seen >= 0.98 * rad.min(0)).all() and (seen <= 1.02 * rad.max(0)).all()
    p = np.asarray(d["positions"]).reshape(-1, 3)
    to_cam = np.array([0.0, -4.0, 0.0]) - p
    facing = np.clip(np.sum(p / np.linalg.norm(p, axis=1)[:, None] * to_cam, 1) / np.linalg.norm(to_cam, axis=1), 0, 1)
    want = (facing[:, None] * rad).sum(0) / facing.sum()
    assert np.abs(seen.mean(0) - want).max() <= 0.05 * want.max(), (seen.mean(0), want)


def _core():
    path = ROOT / "blender" / "prtkit_blender" / "core.py"
    spec = importlib.util.spec_from_file_location("prtkit_blender_core", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_core_equirect_directions_and_weights():
    """Cycles' mapping (u = 0.5 - atan2(y, x) / 2 pi, v = 1 - acos(z) / pi, row 0 at the bottom)."""
    core = _core()
    h, w = 32, 64
    d, wt = core.env_directions(h, w)
    assert wt.sum() == pytest.approx(4 * np.pi, rel=2e-3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-12)
    grid = d.reshape(h, w, 3)
    assert grid[-1, :, 2].min() > 0.99 and grid[0, :, 2].max() < -0.99  # top row up, bottom row down
    u = (np.arange(w) + 0.5) / w
    np.testing.assert_allclose(0.5 - np.arctan2(grid[h // 2, :, 1], grid[h // 2, :, 0]) / (2 * np.pi), u, atol=1e-12)
    np.testing.assert_allclose(core.to_gltf([[1.0, 2.0, 3.0]]), [[1.0, 3.0, -2.0]])


INSTALL = """
import sys, bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
assert bpy.ops.extensions.package_install_files(
    filepath=sys.argv[-1], repo="user_default", enable_on_install=True) == {"FINISHED"}
import prtkit
print("EXT", sys.modules["bl_ext.user_default.prtkit"].__file__, "PRTKIT", prtkit.__file__)
bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=1)
s = bpy.context.scene.prtkit
s.rays, s.order = 8, 2
assert bpy.ops.prtkit.bake() == {"FINISHED"}
print("ATTRS", sorted(a.name for a in bpy.context.active_object.data.attributes if a.name.startswith("_prt")))
"""


def _build_zip(out: Path, *extra: str) -> Path:
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "blender_addon.py"), "--out", str(out), *extra],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr + r.stdout
    assert "valid Blender extension" in r.stdout
    (zip_path,) = out.glob("prtkit_blender-*.zip")
    return zip_path


@needs_bpy
def test_extension_installs_and_bakes_in_blender(tmp_path):
    """Blender's own extension installer (into a scratch BLENDER_USER_RESOURCES) takes the zip; the
    installed extension registers its panel's operators and bakes.  With --no-wheels prtkit comes from
    .venv-blender's path; `make blender-addon`'s zip bundles it (docs/blender.md)."""
    zip_path = _build_zip(tmp_path / "zip", "--no-wheels")
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "blender")}
    r = subprocess.run(
        [str(BLENDER_PY), "-c", INSTALL, str(zip_path)], capture_output=True, text=True, timeout=300, env=env
    )
    assert r.returncode == 0, r.stderr[-4000:]
    assert str(tmp_path / "blender" / "extensions" / "user_default" / "prtkit") in r.stdout
    assert "ATTRS ['_prt0']" in r.stdout


@needs_bpy
def test_extension_zip_passes_blenders_check(tmp_path):
    zip_path = _build_zip(tmp_path, "--no-wheels")
    with zipfile.ZipFile(zip_path) as z:
        assert {"blender_manifest.toml", "__init__.py", "core.py"} <= set(z.namelist())
