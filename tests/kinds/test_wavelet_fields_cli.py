"""``prtkit animate --shadows fields --basis wavelet``: a tiny plate scene under a sun cube map, end to end, against
an Embree wavelet bake of its first frame; what the wavelet basis cannot do is refused in one line; ``prtkit
info`` on the wavelet field cache."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from test_wavelet_fields import plate_scene, sun_and_sky

import children
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import read_scene
from prtkit.io.images import write_image
from prtkit.lights import FACE_NAMES, load_environment
from prtkit.lights.wavelet import project_wavelet
from prtkit.relight.wavelet import relight_wavelet
from prtkit.transfer import BakeOptions
from prtkit.transfer.wavelet import bake_wavelet


def prtkit(*args):
    proc = children.start([sys.executable, "-m", "prtkit", *map(str, args)], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)  # fmt: skip
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("wscene")
    plane, v, f, _ = plate_scene(d / "plate.glb", floor_cells=10)
    sky = d / "sky"
    sky.mkdir()
    for name, face in zip(FACE_NAMES, sun_and_sky(size=32).pixels):
        write_image(sky / f"{name}.exr", face.astype(np.float32))
    light = load_environment(sky)
    assert light.layout == "cube"
    return d, plane, v, f, sky


def test_animate_basis_wavelet_end_to_end_against_an_embree_bake(scene):
    d, plane, v, f, sky = scene
    out = d / "w.npz"
    rc, _, err = prtkit("animate", d / "plate.glb", "--light", sky, "--shadows", "fields", "--basis", "wavelet",
                        "--frames", "2", "-q", "-o", out)  # fmt: skip
    assert rc == 0, err
    got = np.load(out)
    assert got["radiance"].shape == (2, plane.n_vertices + len(v), 3)
    m = read_scene(d / "plate.glb").world_matrices(0.0)[1]
    posed = finish_mesh("plate", v @ m[:3, :3].T + m[:3, 3], f)
    n = 16  # the default cube size
    ref_bake = bake_wavelet(plane, n, BakeOptions(mode="shadowed"), rays=48 * n * n, bits=16, blockers=[posed])
    ref = relight_wavelet(ref_bake.transfer, project_wavelet(load_environment(sky), n).terms(200, "area"))[:, 0]
    floor = got["radiance"][0, : plane.n_vertices, 0]
    rms = float(np.sqrt(np.mean((floor - ref) ** 2)))
    print(
        f"prtkit animate --basis wavelet, frame 0: floor rms {rms:.4f} against Embree"
        f" ({ref.min():.3f}..{ref.max():.3f})"
    )
    assert ref.max() - ref.min() > 0.4 and rms < 0.04
    # The cache beside the scene, described by prtkit info.
    cache = d / "plate.wfields.npz"
    rc, text, err = prtkit("info", cache, "--json")
    assert rc == 0, err
    info = json.loads(text)
    assert info["kind"] == "shadow-field cache" and info["basis"] == "wavelet" and info["cube_size"] == [16]
    assert info["terms"] == [128] and info["field_bytes"] == [12 * 13 * 24 * 128 * 8] and 0 < info["errors"][0] < 0.5
    rc, text, err = prtkit("info", cache)
    assert rc == 0 and "wavelet" in text and "cube_size" in text, err
    # The second run reads the field back: the same frames.
    rc, _, err = prtkit("animate", d / "plate.glb", "--light", sky, "--shadows", "fields", "--basis", "wavelet",
                        "--frames", "2", "-q", "-o", d / "again.npz")  # fmt: skip
    assert rc == 0 and np.array_equal(np.load(d / "again.npz")["radiance"], got["radiance"]), err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--shadows", "spheres", "--basis", "wavelet"], "--basis wavelet: applies to --shadows fields"),
        (["--shadows", "fields", "--cube-size", "16"], "--cube-size: applies to --basis wavelet"),
        (["--shadows", "fields", "--basis", "wavelet", "--cube-size", "12"], "--cube-size: must be a power of two"),
        (["--shadows", "fields", "--basis", "wavelet", "--terms", "5000"], "--terms: must be 1..1536"),
        (["--shadows", "fields", "--basis", "wavelet", "--mode", "interreflected"], "--mode: the wavelet shadow"),
        (["--shadows", "fields", "--basis", "wavelet", "LIGHT_JSON"], "is an SH light"),
        (["--shadows", "fields", "--basis", "wavelet", "--order", "6"], "--order: applies to --basis sh"),
        (["--shadows", "fields", "--basis", "wavelet", "--rays", "4096"], "--rays: applies to --basis sh"),
    ],
)
def test_what_the_wavelet_basis_cannot_do_is_refused_in_one_line(scene, tmp_path, extra, message):
    d, _, _, _, sky = scene
    light, out = sky, tmp_path / "x.npz"
    if "LIGHT_JSON" in extra:
        assert prtkit("light", "--constant", "1", "--order", "2", "-o", tmp_path / "l.json", "-q")[0] == 0
        light = tmp_path / "l.json"
    if "GLB" in extra:
        out = tmp_path / "x.glb"
    flags = [e for e in extra if e not in ("LIGHT_JSON", "GLB")]
    rc, _, err = prtkit("animate", d / "plate.glb", "--light", light, *flags, "--frames", "1", "-o", out)
    assert rc == 2 and err.count("\n") == 1 and message in err, err
    assert not out.exists()
