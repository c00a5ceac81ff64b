"""The viewer's file of wavelet shadow fields (issue 28; ``prtkit animate --shadows fields --basis wavelet -o OUT.glb``,
prtkit.kinds.dynamic.wavelet_fields_glb): the fields and the receivers' transfer read back exactly, the sample cubes
the page inverse-transforms equal to the look-up's own (prtkit.relight.wavelet_lookup.pixel_samples), the Khronos
validator, the CLI, and hostile edits refused in one line by ``prtkit view``; the lamps' wavelet source fields and
glow (the shaded lamp of test_srf_scene) likewise."""

from __future__ import annotations

import numpy as np
import pygltflib
import pytest
import trimesh

from gltf_validator import validate
from hostile import assert_refused, run_prtkit
from meshes import grid_plane
from prtkit import wavelet
from prtkit.errors import InputError, PrtkitError
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.animate_glb import check_dynamic_view, dynamic_info
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.wavelet_fields import prepare_wavelet_fields
from prtkit.kinds.dynamic.wavelet_fields_glb import read_wavelet_scene, wavelet_scene_glb
from prtkit.kinds.registry import kind_of
from prtkit.lights import constant, save_light
from prtkit.relight.wavelet_lookup import pixel_samples
from prtkit.transfer import BakeOptions
from prtkit.transfer.wavelet_field import WaveletFieldOptions

N, TERMS = 4, 40
OPTIONS = WaveletFieldOptions(N, 24, shells=3, n_theta=4, n_phi=6)


def _scene(path):
    b = trimesh.creation.box(extents=(1.0, 0.1, 0.8))
    plane = grid_plane(6, 3.0)
    path.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
                NodeSpec(
                    "plate",
                    np.asarray(b.vertices),
                    np.asarray(b.faces),
                    translation=(0.1, 0.6, 0.0),
                    times=np.array([0.0, 1.0]),
                    translations=[[0.1, 0.6, 0.0], [-0.2, 0.7, 0.1]],
                ),
                NodeSpec("plate 2", np.asarray(b.vertices), np.asarray(b.faces), translation=(0.5, 1.2, 0.3)),
            ]
        )
    )
    return path


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    t = tmp_path_factory.mktemp("wfields_glb")
    ps = prepare_scene(_scene(t / "scene.glb"), BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
    ws = prepare_wavelet_fields(ps, OPTIONS, cache=False)
    (t / "view.glb").write_bytes(wavelet_scene_glb(ps, ws, TERMS))
    return t, ps, ws


def test_round_trip_of_the_fields_and_transfer(made):
    t, ps, ws = made
    assert kind_of(t / "view.glb").name == "dynamic"
    info, fields, rows, lamps = read_wavelet_scene(t / "view.glb")
    assert lamps == [] and info["wavelet"].get("sources", []) == []  # nothing emits (glTF drops the empty list)
    assert info == dynamic_info(t / "view.glb") and info["method"] == "wavelet_fields"
    w = info["wavelet"]
    assert (w["size"], w["terms"], w["weighting"], w["sub"]) == (N, TERMS, "area", 2)
    assert len(fields) == 1, "the two plates are of one geometry: one field"
    assert [m["field"] for m in info["meshes"]] == [-1, 0, 0]  # the open floor casts nothing
    src = ws.fields[1]
    got = fields[0]
    assert got.indices.dtype == np.int32 and np.array_equal(got.indices, src.indices)
    assert got.values.tobytes() == src.values.tobytes()
    assert np.array_equal(got.radii, src.radii) and np.array_equal(got.center, src.center) and got.bound == src.bound
    # The cubes the page inverse-transforms: the look-up's own pixels (float32 of the same float64 inverse).
    np.testing.assert_allclose(pixel_samples(got), pixel_samples(src), rtol=0, atol=1e-12)
    # ... and the inverse of the dense coefficients (the stored K terms, zero elsewhere): the innermost shell blocked.
    dense = wavelet.wavelet_to_cube(src.dense().reshape(-1, 6 * N * N), N).reshape(-1, 6 * N * N)
    np.testing.assert_allclose(pixel_samples(got), dense, rtol=0, atol=1e-12)
    assert dense[: 4 * 6].max() > 0.5
    assert len(rows) == 3
    for k in range(3):  # each mesh's transfer rows (here mesh k is object k's): the float32 of the baked ones
        want = ws.transfers[k].toarray().astype(np.float32).astype(np.float64)
        assert rows[k].shape == (ps.objects[k].mesh.n_vertices, 6 * N * N)
        np.testing.assert_array_equal(rows[k].toarray(), want)
    # The receivers' transfer is a cosine transfer: sum_p T_p (in pixels) ~ the albedo-free 1 of a lit vertex.
    floor = wavelet.wavelet_to_cube(rows[0].toarray(), N).reshape(len(rows[0].toarray()), -1).sum(axis=1)
    assert np.all(floor > 0.5) and np.all(floor < 1.1)


def test_khronos_validator(made):
    t, _, _ = made
    for f, r in validate([t / "view.glb"]).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)


def test_view_takes_a_map_and_refuses_an_sh_light(made, tmp_path):
    from prtkit.io.images import write_image

    t, _, _ = made
    write_image(tmp_path / "sky.exr", np.full((8, 16, 3), 0.5, np.float32))
    check_dynamic_view(t / "view.glb", tmp_path / "sky.exr")  # the file read back and checked, the map read
    save_light(tmp_path / "sky.json", constant(1.0, order=1))
    with pytest.raises(PrtkitError, match="is lit by an environment map"):
        check_dynamic_view(t / "view.glb", tmp_path / "sky.json")


def _edited(src, dst, edit):
    g = pygltflib.GLTF2().load(str(src))
    edit(g.extras["prtkit_dynamic"], g)
    dst.write_bytes(b"".join(g.save_to_bytes()))
    return dst


def _field(key, value):
    return lambda info, g: info["wavelet"]["fields"][0].update({key: value})


HOSTILE = {
    "size": (lambda info, g: info["wavelet"].update(size=6), "size 6 is not a power of two"),
    "terms": (lambda info, g: info["wavelet"].update(terms=6 * N * N + 1), "terms 97"),
    "weighting": (lambda info, g: info["wavelet"].update(weighting="none"), "weighting 'none'"),
    "grid": (_field("grid", [3, 4, 6]), "no grid of 4 counts"),
    "grid count": (_field("grid", [3, 4, 7, 24]), "holds 1728 SCALAR, not 2016"),
    "radii": (_field("radii", [1.0, 0.5, 2.0]), "radii are not positive and increasing"),
    "radii count": (_field("radii", [1.0, 2.0]), "radii is not 3 finite numbers"),
    "bound": (_field("bound", -1.0), "bound -1.0"),
    "huge bound": (_field("bound", 10**400), "bound 100000"),  # beyond float64: not an OverflowError traceback
    "huge radius": (_field("radii", [1.0, 10**400, 2.0]), "radii is not 3 finite numbers"),
    "accessor": (_field("values", 10**6), "accessor 1000000 is not in the file"),
    "indices as values": (_field("indices", "x"), "accessor 'x'"),
    "mesh field": (lambda info, g: info["meshes"][1].update(field=3), "mesh 1 field 3"),
    "vertices": (lambda info, g: info["meshes"][0].update(vertices=5), "mesh 0 transfer indptr"),
    "no transfer": (lambda info, g: info["meshes"][0].pop("transfer"), "mesh 0 has no transfer"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_edits_are_refused_in_one_line(made, tmp_path, case):
    t, _, _ = made
    edit, words = HOSTILE[case]
    bad = _edited(t / "view.glb", tmp_path / "bad.glb", edit)
    with pytest.raises(InputError, match=words) as exc:
        read_wavelet_scene(bad)
    assert "\n" not in str(exc.value) and "bad.glb" in str(exc.value)


def test_hostile_indices_and_the_view_command(made, tmp_path):
    t, _, ws = made

    def indices(info, g):  # a field index past 6 N^2 in the BIN chunk
        acc = g.accessors[info["wavelet"]["fields"][0]["indices"]]
        blob = bytearray(g.binary_blob())
        off = g.bufferViews[acc.bufferView].byteOffset
        blob[off : off + 4] = np.uint32(6 * N * N).tobytes()
        g.set_binary_blob(bytes(blob))

    bad = _edited(t / "view.glb", tmp_path / "bad.glb", indices)
    with pytest.raises(InputError, match="indices are not ascending in 0..95"):
        read_wavelet_scene(bad)
    r = run_prtkit(["view", bad, "--no-open", "--port", 0])
    assert_refused(r, message="indices are not ascending")


def test_cli_writes_the_viewer_file(tmp_path):
    scene = _scene(tmp_path / "s.glb")
    d = tmp_path
    from prtkit.io.images import write_image

    write_image(d / "sky.exr", np.full((16, 32, 3), 0.5, np.float32))
    flags = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", N, "--field-terms", 24, "--terms", TERMS]
    r = run_prtkit(["animate", scene, *flags, "--light", d / "sky.exr", "-o", d / "v.glb", "-q"], timeout=240)
    assert r.returncode == 0, r.stderr
    info, fields, rows, _ = read_wavelet_scene(d / "v.glb")
    assert info["wavelet"]["terms"] == TERMS and fields[0].indices.shape == (12, 13, 24, 24)  # the default grid
    r = run_prtkit(["info", d / "v.glb"])
    assert r.returncode == 0 and "wavelet_fields" in r.stdout, r.stderr


@pytest.fixture(scope="module")
def lit(tmp_path_factory):
    """The shaded lamp of test_srf_scene with the plate, its wavelet sources and glow in the viewer's file."""
    from test_srf_scene import lamp_scene

    from prtkit.kinds.dynamic.self_light import scene_self_light
    from prtkit.kinds.dynamic.wavelet_sources import prepare_wavelet_sources

    t = tmp_path_factory.mktemp("wlamps_glb")
    ps = prepare_scene(lamp_scene(t / "lamp.glb", blocker=True), BakeOptions(mode="unshadowed", order=1), cache=False)
    ws = prepare_wavelet_fields(ps, OPTIONS, cache=False)
    lamps = prepare_wavelet_sources(ps, OPTIONS, cache=False)
    own = scene_self_light(ps, rays=16)
    (t / "lit.glb").write_bytes(wavelet_scene_glb(ps, ws, TERMS, lamps, self_light=own))
    return t, ps, lamps, own


def test_round_trip_of_the_lamps_and_their_glow(lit):
    t, ps, lamps, own = lit
    info, fields, _, got = read_wavelet_scene(t / "lit.glb")
    assert [m["lamp"] for m in info["meshes"]] == [-1, 0, -1] and len(got) == 1  # the lamp, not the floor or plate
    assert [m["field"] for m in info["meshes"]] == [-1, 0, 1] and len(fields) == 2  # the lamp's shade casts too
    assert "sources" not in info, "the SH page's source list stays absent"
    for c, want in zip(got[0].channels, lamps[1].channels, strict=True):
        assert np.array_equal(c.indices, want.indices) and c.values.tobytes() == want.values.tobytes()
        assert np.array_equal(c.radii, want.radii) and np.array_equal(c.center, want.center) and c.bound == want.bound
        np.testing.assert_allclose(pixel_samples(c), pixel_samples(want), rtol=0, atol=1e-12)
    # the radiance channels hold the lamp's colour (LE = 6, 5, 3): G / R = 5/6 and B / R = 1/2 sample by sample
    r, g, b = (pixel_samples(c) for c in got[0].channels)
    assert r.max() > 1.0
    np.testing.assert_allclose(g, r * 5 / 6, atol=1e-5 * r.max())
    np.testing.assert_allclose(b, r / 2, atol=1e-5 * r.max())
    # the glow, as the SH page stores it: the lamp's _selfLight, the bulb's vertices at its emission
    gl = pygltflib.GLTF2().load(str(t / "lit.glb"))
    from prtkit.io.gltf import read_accessor

    prim = gl.meshes[1].primitives[0]
    stored = read_accessor(gl, t / "lit.glb", prim.attributes._selfLight, {})
    n = ps.objects[0].mesh.n_vertices
    assert np.array_equal(stored, own[n : n + ps.objects[1].mesh.n_vertices].astype(np.float32))
    assert np.allclose(stored[:8], [6.0, 5.0, 3.0])
    assert [m["selfLight"] for m in info["meshes"]] == [False, True, False]
    for f, res in validate([t / "lit.glb"]).items():
        assert res["errors"] == 0 and res["warnings"] == 0, (f, res)


def _lamp(key, value):
    return lambda info, g: info["wavelet"]["sources"][0]["channels"][1].update({key: value})


LAMP_HOSTILE = {
    "sources": (lambda info, g: info["wavelet"].update(sources={"a": 1}), "sources is not a list"),
    "channels": (lambda info, g: info["wavelet"]["sources"][0]["channels"].pop(), "source 0 has no 3 channels"),
    "no channels": (lambda info, g: info["wavelet"]["sources"][0].pop("channels"), "source 0 has no 3 channels"),
    "channel grid": (_lamp("grid", [3, 4, 6]), "source 0 channel 1 has no grid of 4 counts"),
    "channel radii": (_lamp("radii", [1.0, 0.5, 2.0]), "source 0 channel 1 radii are not positive and increasing"),
    "channel bound": (_lamp("bound", 0), "source 0 channel 1 bound 0"),
    "channel accessor": (_lamp("values", 10**6), "source 0 channel 1 values: accessor 1000000 is not in the file"),
    "channels differ": (
        lambda info, g: info["wavelet"]["sources"][0]["channels"][2].update(bound=123.0),
        "source 0's channels differ",
    ),
    "mesh lamp": (lambda info, g: info["meshes"][1].update(lamp=1), "mesh 1 lamp 1"),
    "mesh lamp type": (lambda info, g: info["meshes"][1].update(lamp="0"), "mesh 1 lamp '0'"),
}


@pytest.mark.parametrize("case", sorted(LAMP_HOSTILE))
def test_hostile_edits_of_the_lamps_are_refused_in_one_line(lit, tmp_path, case):
    t, *_ = lit
    edit, words = LAMP_HOSTILE[case]
    bad = _edited(t / "lit.glb", tmp_path / "bad.glb", edit)
    with pytest.raises(InputError, match=words) as exc:
        read_wavelet_scene(bad)
    assert "\n" not in str(exc.value) and "bad.glb" in str(exc.value)


def test_hostile_lamp_indices_and_the_view_command(lit, tmp_path):
    t, *_ = lit

    def indices(info, g):  # a lamp channel's index past 6 N^2 in the BIN chunk
        acc = g.accessors[info["wavelet"]["sources"][0]["channels"][2]["indices"]]
        blob = bytearray(g.binary_blob())
        off = g.bufferViews[acc.bufferView].byteOffset
        blob[off : off + 4] = np.uint32(6 * N * N).tobytes()
        g.set_binary_blob(bytes(blob))

    bad = _edited(t / "lit.glb", tmp_path / "bad.glb", indices)
    r = run_prtkit(["view", bad, "--no-open", "--port", 0])
    assert_refused(r, message="source 0 channel 2 indices are not ascending in 0..95")


def test_cli_writes_the_lamps_unless_no_local_lights(tmp_path):
    from test_srf_scene import lamp_scene

    from prtkit.io.images import write_image

    scene = lamp_scene(tmp_path / "lamp.glb")
    write_image(tmp_path / "sky.exr", np.full((16, 32, 3), 0.5, np.float32))
    flags = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", N, "--field-terms", 24, "--terms", TERMS]
    flags += ["--light", tmp_path / "sky.exr"]
    for name, more in (("lit", []), ("dark", ["--no-local-lights"])):
        r = run_prtkit(["animate", scene, *flags, *more, "-o", tmp_path / f"{name}.glb"], timeout=240)
        assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    info, _, _, lamps = read_wavelet_scene(tmp_path / "lit.glb")
    assert len(lamps) == 1 and lamps[0].channels[0].indices.shape == (12, 13, 24, 24)  # the default grid
    assert [m["lamp"] for m in info["meshes"]] == [-1, 0] and info["meshes"][1]["selfLight"]
    info, _, _, lamps = read_wavelet_scene(tmp_path / "dark.glb")
    assert lamps == [] and [m["lamp"] for m in info["meshes"]] == [-1, -1] and not info["meshes"][1]["selfLight"]
