"""The SH twin of test_c_wavelet_no_casters: ``prtkit animate SCENE --shadows fields -o X.glb`` of a scene where
nothing casts (a floor and an emissive panel, both open) has an empty ``fields`` list, which the glTF writers drop
(pygltflib here, then glTF-Transform's ``copy``, which also interleaves the vertex attributes); the page
(viewer/src/kinds/dynamic/dynamic.js, dynamic_view.ts) must shade glTF-Transform's file as ``-o OUT.npz`` of the
same command does (an independent path: the CLI's frames in memory), within float32 (the page's SH sums)."""

from __future__ import annotations

import numpy as np
import pytest
from test_c_wavelet_no_casters import PAGE, TIMES, gltf_transform_copy, no_caster_scene, sky_map

from browser import frame_arrays, needs_browser, view_page
from hostile import run_prtkit
from prtkit.kinds.dynamic.animate_glb import check_dynamic_view, dynamic_info

FLAGS = ["--shadows", "fields", "--order", 2, "--rays", 32, "--no-cache", "-q"]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    d = tmp_path_factory.mktemp("shnocast")
    no_caster_scene(d / "scene.glb")
    sky_map(d / "sky.exr")
    for out, more in (("v.glb", []), ("ref.npz", ["--frames", 2, "--fps", 1])):
        r = run_prtkit(
            ["animate", d / "scene.glb", *FLAGS, "--light", d / "sky.exr", "-o", d / out, *more], timeout=300
        )
        assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    gltf_transform_copy(d / "v.glb", d / "v.gt.glb")
    return d


def test_the_block_has_no_fields_and_view_takes_it(made):
    for f in ("v.glb", "v.gt.glb"):
        info = dynamic_info(made / f)
        assert info["method"] == "fields" and "fields" not in info and len(info["sources"]) == 1
        assert [m.get("field", -1) for m in info["meshes"]] == [-1, -1]
        check_dynamic_view(made / f, made / "sky.exr")


@needs_browser
def test_the_page_shades_an_sh_fields_scene_without_casters(made):
    res = view_page(made / "v.gt.glb", made / "sky.exr", PAGE, made, "c_shnocast", size="128x128", times=TIMES)
    ref = np.load(made / "ref.npz")
    for k, t in enumerate(TIMES):
        got, pos = frame_arrays(res["frames"][k])
        want = ref["radiance"][k].astype(np.float64)
        assert got.shape == want.shape
        np.testing.assert_allclose(pos, ref["positions"][k], rtol=0, atol=1e-5)
        err = float(np.abs(got - want).max() / np.abs(want).max())
        print(f"\npage vs prtkit animate -o OUT.npz (SH fields, v.gt.glb, t {t}): {err:.2e}")
        assert err < 1e-5, err
