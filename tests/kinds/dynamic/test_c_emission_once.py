"""``prtkit animate`` reads the scene's emission once a run (kinds.dynamic.sources.scene_emission: the emissive
materials, an emissive texture decoded), and hands it to the source fields, the unlit-sources warning and the
self-light, which each read it again when called alone.

The scene: tests/transfer/test_emissive_texture.py's lamp (a 1 x 1 panel facing down, an emissiveTexture whose left
half is lit in sRGB) over a floor.  Counted: calls of the PNG decoder (prtkit.io.emissive_texture.decode_srgb) in an
in-process run.  References: the frames of the library's functions called alone (each reading the emission itself)
and, for the lamp's glow in the viewer's file, the sRGB decoding formula (IEC 61966-2-1) times the strength."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from meshes import grid_plane
from prtkit.cli import main
from prtkit.io import emissive_texture
from prtkit.io.gltf import read_accessor
from prtkit.io.images import write_image


def _lamp_module():
    """tests/transfer/test_emissive_texture.py, the textured lamp's home (not on this folder's import path)."""
    path = Path(__file__).parents[2] / "transfer" / "test_emissive_texture.py"
    spec = importlib.util.spec_from_file_location("emissive_lamp", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


LAMP = _lamp_module()
FLOOR = grid_plane(6, 2.0, y=-0.6)
COMMON = ["--spheres", "1", "--no-cache", "--quiet", "--seed", "0"]
SH = ["--order", "2", "--rays", "16"]
FRAMES = ["--frames", "2", "--fps", "1"]
WAVELET = ["--shadows", "fields", "--basis", "wavelet", "--cube-size", "4", "--field-terms", "24", "--terms", "40"]
#: (flags, output): every path of cmd_animate that reads the emission.
CASES = {
    "spheres glb": (SH, "v.glb"),  # the warning (fields only shade lamps in the page) and the self-light
    "fields glb": ([*SH, "--shadows", "fields"], "v.glb"),  # the source fields and the self-light
    "spheres npz": ([*SH, *FRAMES], "f.npz"),  # the source fields and the self-light
    "fields npz": ([*SH, "--shadows", "fields", *FRAMES], "f.npz"),
    "wavelet glb": (WAVELET, "v.glb"),  # the wavelet source fields and the self-light
    "wavelet npz": ([*WAVELET, *FRAMES], "f.npz"),
}


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    d = tmp_path_factory.mktemp("emission_once")
    LAMP.write_lamp(d / "room.glb", floor=(FLOOR.positions, FLOOR.faces))
    h, w = 16, 32
    sky = np.empty((h, w, 3), np.float32)
    sky[...] = np.linspace(1.0, 0.2, h, dtype=np.float32)[:, None, None]
    write_image(d / "sky.exr", sky)
    return d


def _animate(room, out, *flags) -> int:
    """``prtkit animate`` of the room under the sky, in this process, writing ``out``."""
    return main(["animate", str(room / "room.glb"), "--light", str(room / "sky.exr"), *COMMON, *flags, "-o", str(out)])


def _counted(monkeypatch) -> list:
    calls: list = []
    real = emissive_texture.decode_srgb

    def decode(*args, **kwargs):
        calls.append(args[1])
        return real(*args, **kwargs)

    monkeypatch.setattr(emissive_texture, "decode_srgb", decode)
    return calls


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_run_decodes_the_emissive_texture_once(room, tmp_path, monkeypatch, case, capsys):
    flags, out = CASES[case]
    calls = _counted(monkeypatch)
    rc = _animate(room, tmp_path / out, *flags)
    err = capsys.readouterr().err
    assert rc == 0, err
    assert len(calls) == 1, f"{case}: the emissive texture decoded {len(calls)} times"
    assert ("warning" in err) == (case == "spheres glb"), err  # the page shades lamps with --shadows fields only
    calls.clear()
    rc = _animate(room, tmp_path / ("dark" + out), *flags, "--no-local-lights")
    assert rc == 0 and calls == [], "without local lights nothing reads the emission"


def test_the_glow_in_the_viewer_file_is_the_texture(room, tmp_path):
    """The lamp's _selfLight (its glow; a flat panel does not light itself): on the texture's lit half the sRGB
    formula's linear value times the strength, on its dark half zero."""
    out = tmp_path / "v.glb"
    assert _animate(room, out, *SH) == 0
    g = pygltflib.GLTF2().load(str(out))
    info = g.extras["prtkit_dynamic"]
    lamp = next(o for o in info["objects"] if info["meshes"][o["mesh"]].get("selfLight"))
    glow = read_accessor(g, out, g.meshes[lamp["mesh"]].primitives[0].attributes._selfLight, {})
    pos, _, _ = LAMP._quad()
    lit = LAMP.STRENGTH * np.array([LAMP._srgb(c / 255) for c in LAMP.LIT_SRGB])
    assert len(glow) == len(pos)
    left, right = pos[:, 0] <= -1 / 16 - 1e-9, pos[:, 0] >= 1 / 16 + 1e-9  # both texels of the bilinear read alike
    np.testing.assert_allclose(glow[left], np.broadcast_to(lit, glow[left].shape), rtol=1e-6)
    assert np.abs(glow[right]).max() == 0.0


@pytest.mark.parametrize("shadows", ["spheres", "fields"])
def test_the_frames_equal_the_functions_called_alone(room, tmp_path, shadows):
    """The CLI's frames (the emission read once, handed down) against the library's functions each reading it."""
    from prtkit.kinds.dynamic.fields import animate_fields, prepare_fields
    from prtkit.kinds.dynamic.scene import animate_scene, prepare_scene
    from prtkit.kinds.dynamic.self_light import scene_self_light
    from prtkit.kinds.dynamic.sources import animate_sources, prepare_sources
    from prtkit.kinds.sh.relight import resolve_light
    from prtkit.transfer import BakeOptions

    more = ["--shadows", "fields"] if shadows == "fields" else []
    out = tmp_path / "f.npz"
    assert _animate(room, out, *SH, *FRAMES, *more) == 0
    got = np.load(out)
    ps = prepare_scene(room / "room.glb", BakeOptions(order=2, rays=16, seed=0), spheres=1, seed=0, cache=False)
    light = resolve_light(room / "sky.exr", 2)
    times = got["times"]
    fields = None
    if shadows == "fields":
        fields = prepare_fields(ps, cache=False)
        frames = animate_fields(ps, fields, light, times)
    else:
        frames = animate_scene(ps, light, times, "ol", False)
    want = frames.radiance + animate_sources(ps, fields, prepare_sources(ps, cache=False), times)
    want = want + scene_self_light(ps)[None]
    assert np.abs(want).max() > 1.0  # the lamp's glow is in it
    np.testing.assert_allclose(got["radiance"], want, rtol=1e-6, atol=1e-6 * np.abs(want).max())


def test_an_emission_list_of_another_length_is_a_parameter_error(room):
    """Each function that takes ``emission`` refuses a list that is not one per object, naming the parameter
    (prtkit.errors.ParameterError, also a ValueError), before it bakes anything."""
    from prtkit.errors import ParameterError
    from prtkit.kinds.dynamic.scene import prepare_scene
    from prtkit.kinds.dynamic.self_light import scene_self_light
    from prtkit.kinds.dynamic.sources import prepare_sources
    from prtkit.kinds.dynamic.wavelet_fields import default_options
    from prtkit.kinds.dynamic.wavelet_sources import prepare_wavelet_sources
    from prtkit.transfer import BakeOptions

    ps = prepare_scene(room / "room.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    assert len(ps.objects) == 2  # the lamp and the floor
    wavelet = default_options(4, 24)
    calls = {
        "prepare_sources": lambda e: prepare_sources(ps, cache=False, emission=e),
        "prepare_wavelet_sources": lambda e: prepare_wavelet_sources(ps, wavelet, cache=False, emission=e),
        "scene_self_light": lambda e: scene_self_light(ps, emission=e),
    }
    for name, call in calls.items():
        for wrong in ([None], [None] * 3):
            with pytest.raises(ParameterError) as exc:
                call(wrong)
            e = exc.value
            assert e.parameter == "emission" and isinstance(e, ValueError), name
            assert str(e) == f"emission: expected one per object (2), got {len(wrong)}", name
