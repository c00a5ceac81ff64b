"""The probe grid's .glb (prtkit.kinds.probes.glb, docs/probes.md "Files"): the root extension
PRTKIT_probe_transfer and the optional scene mesh.

* npz -> glb -> arrays equal, member by member, against the .npz as numpy reads it;
* the registry names it, ``prtkit info`` and ``prtkit relight`` read it as they read the .npz (same bytes out);
* the Khronos validator reports 0 errors, with and without the scene mesh;
* a broken file is refused in one line naming it, a count that does not match the grid before any read.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pygltflib
import pytest

from gltf_validator import validate
from meshes import icosphere
from prtkit.errors import InputError
from prtkit.kinds import describe, kind_of
from prtkit.kinds.probes import bake_probes, save_probes_npz
from prtkit.kinds.probes.glb import EXTENSION, load_probes_glb, load_probes_scene, save_probes_glb
from prtkit.kinds.registry import load_any, save_bake

_MEMBERS = {  # npz member -> ProbeBake attribute
    "probe_transfer": "transfer",
    "probe_positions": "positions",
    "probe_requested": "requested",
    "probe_valid": "valid",
    "probe_moved": "moved",
    "probe_back_fraction": "back_fraction",
    "probe_mean_distance": "mean_distance",
    "probe_depth": "depth",
    "grid_bounds": "bounds",
}


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """A 3 x 3 x 2 grid round a ball, some probes moved out of it, as .npz and as .glb with the scene."""
    d = tmp_path_factory.mktemp("probes")
    scene = icosphere(2, 0.8)
    bake = bake_probes(scene, (3, 3, 2), bounds=((-1.5, -1.5, -1), (1.5, 1.5, 1)), order=3, rays=128)
    save_probes_npz(d / "p.npz", bake)
    save_bake(d / "p.glb", load_any(d / "p.npz"), scene=scene)
    return d, scene, bake


def test_npz_to_glb_round_trips(grid):
    d, scene, bake = grid
    back = load_probes_glb(d / "p.glb")
    with np.load(d / "p.npz") as z:
        for member, attr in _MEMBERS.items():
            ref, got = z[member], getattr(back, attr)
            assert ref.shape == got.shape and np.array_equal(ref, got), member
        assert back.counts == tuple(int(c) for c in z["grid_counts"]) and back.order == int(z["order"])
        assert back.rays == int(z["rays"]) and back.mode == str(z["mode"]) and back.far == float(z["far"])
        assert back.meta == json.loads(str(z["meta"]))
    assert bake.moved.any()
    pos, nrm, faces = load_probes_scene(d / "p.glb")
    assert np.array_equal(pos, scene.positions.astype(np.float32)) and np.array_equal(faces, scene.faces)
    assert np.allclose(nrm, scene.normals, atol=1e-7)
    save_probes_glb(d / "q.glb", back)  # no scene: the same grid, deterministic bytes
    save_probes_glb(d / "r.glb", load_any(d / "p.npz"))
    assert (d / "q.glb").read_bytes() == (d / "r.glb").read_bytes() and load_probes_scene(d / "q.glb") is None


def test_the_registry_and_the_commands_read_it_as_the_npz(grid):
    d, _, _ = grid
    assert kind_of(d / "p.glb").name == "probes" and kind_of(d / "p.npz").name == "probes"
    a, b = describe(d / "p.npz"), describe(d / "p.glb")
    assert {k: v for k, v in a.items() if k != "file"} == {k: v for k, v in b.items() if k != "file"}
    light = d / "light.json"
    from prtkit.lights import save_light

    save_light(light, np.r_[[[3.0, 2.0, 1.0]], np.full((8, 3), 0.2)])
    outs = []
    for src in ("p.npz", "p.glb"):
        out = d / f"light_{src[:1]}_{src[2:]}.npz"
        r = subprocess.run(
            [sys.executable, "-m", "prtkit", "relight", str(d / src), "--light", str(light), "-q", "-o", str(out)],
            capture_output=True, text=True, timeout=120, env={**os.environ},
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        with np.load(out) as z:
            outs.append(z["incident"].copy())
    assert np.array_equal(outs[0], outs[1])


def test_the_khronos_validator_finds_no_error(grid):
    d, _, _ = grid
    save_probes_glb(d / "bare.glb", load_any(d / "p.npz"))
    report = validate([d / "p.glb", d / "bare.glb"])
    for name, r in report.items():
        assert r["errors"] == 0, (name, r["codes"])


def _rewrite(src, dst, change):
    g = pygltflib.GLTF2().load(str(src))
    change(g)
    g.save_binary(str(dst))


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda g: g.extensions[EXTENSION].update(counts=[30, 30, 30]), "positions: expected 27000"),
        (lambda g: g.extensions[EXTENSION].update(order=99), "order 99"),
        (lambda g: g.extensions[EXTENSION].update(transfer=999), "accessor 999 does not exist"),
        (lambda g: g.extensions[EXTENSION].pop("depth"), "depth"),
        (lambda g: g.extensions[EXTENSION].update(format="other"), "format"),
        (lambda g: setattr(g.accessors[g.extensions[EXTENSION]["transfer"]], "count", 10**9), "transfer: expected"),
        (lambda g: setattr(g.bufferViews[g.accessors[g.extensions[EXTENSION]["depth"]].bufferView], "byteLength", 8),
         "runs past"),
    ],
)  # fmt: skip
def test_a_broken_file_is_one_line_naming_it(grid, tmp_path, change, words):
    d, _, _ = grid
    bad = tmp_path / "bad.glb"
    _rewrite(d / "p.glb", bad, change)
    with pytest.raises(InputError) as e:
        load_any(bad)
    text = str(e.value)
    assert len(text.splitlines()) == 1 and "bad.glb" in text and words in text, text


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda g: setattr(g.meshes[0], "primitives", []), "no primitives"),
        (lambda g: setattr(g.meshes[0].primitives[0].attributes, "NORMAL", None), "NORMAL"),
        (lambda g: setattr(g.accessors[g.meshes[0].primitives[0].indices], "count", 4), "not 3 per triangle"),
    ],
)
def test_a_broken_scene_mesh_is_one_line_naming_it(grid, tmp_path, change, words):
    # The scene a probe .glb carries for the viewer is checked as the grid is: never an IndexError.
    d, _, _ = grid
    bad = tmp_path / "bad.glb"
    _rewrite(d / "p.glb", bad, change)
    with pytest.raises(InputError) as e:
        load_probes_scene(bad)
    text = str(e.value)
    assert len(text.splitlines()) == 1 and "bad.glb" in text and words in text, text
