"""``prtkit info SCENE.sources.npz``: the source-field cache (the emissive meshes' radiance fields of
:func:`prtkit.kinds.dynamic.sources.prepare_sources`, three channel entries ``<key>:r|g|b`` per source in the
shadow-field cache's layout).

The cache is written by the library for a lamp (an emissive ball, the whole mesh one material) over a floor.
``prtkit info`` (the real command) reports the source's grid, order, shell radii and bytes; each is checked
against the file's own arrays read with numpy and the sampling the test asked for.  The other commands refuse
the cache in one line naming it; a cache whose entries are no source's channels is one line too.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import numpy as np
import pytest
import trimesh

import children
from meshes import grid_plane
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.npz import deterministic_npz
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.sources import prepare_sources, sources_cache_path
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions

OPT = FieldOptions(order=2, shells=3, n_theta=5, n_phi=8, rays=32)


def prtkit(*args) -> tuple[int, str, str]:
    proc = children.start(
        [sys.executable, "-m", "prtkit", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """(its SCENE.sources.npz, the lamp's source field): an emissive ball 1 above a floor."""
    d = tmp_path_factory.mktemp("sources")
    ball, plane = trimesh.creation.icosphere(1, radius=0.3), grid_plane(4, 2.0)
    glb = scene_glb([NodeSpec("floor", plane.positions, plane.faces), NodeSpec("lamp", ball.vertices, ball.faces)])
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    doc["materials"][doc["meshes"][1]["primitives"][0]["material"]]["emissiveFactor"] = [1.0, 0.5, 0.25]
    doc["nodes"][1]["translation"] = [0.0, 1.0, 0.0]
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + n :]
    scene = d / "lamp.glb"
    scene.write_bytes(b"glTF" + struct.pack("<III", 2, 20 + len(text) + len(rest), len(text)) + b"JSON" + text + rest)
    ps = prepare_scene(scene, BakeOptions(mode="unshadowed", order=2, rays=16), spheres=1, cache=False)
    sources = prepare_sources(ps, OPT)
    assert sources[0] is None and sources[1] is not None and ps.stats["sources"] == "miss"
    return sources_cache_path(scene), sources[1]


def test_info_json_reports_each_source_as_the_file_holds_it(cache):
    path, source = cache
    rc, out, err = prtkit("info", path, "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["file"] == str(path) and d["kind"] == "source-field cache" and d["channels"] == "rgb"
    z = np.load(path)
    keys = sorted(str(z[f"key_{j}"]) for j in range(3))
    assert [k[-2:] for k in keys] == [":b", ":g", ":r"] and len({k[:-2] for k in keys}) == 1
    grid = [OPT.shells, OPT.n_theta, OPT.n_phi, OPT.order**2]
    assert d["sources"] == 1 and d["order"] == [OPT.order] and d["grids"] == [grid]
    assert d["keys"] == [keys[0][:12]]
    assert d["radii"] == [[round(float(z["radii_0"][0]), 6), round(float(z["radii_0"][-1]), 6)]]
    assert np.allclose(d["radii"][0], [source.radii[0], source.radii[-1]], atol=1e-6)
    coeffs = [z[f"coeffs_{j}"] for j in range(3)]
    assert all(c.dtype == np.float32 and list(c.shape) == grid for c in coeffs)
    assert d["source_bytes"] == [3 * 4 * int(np.prod(grid))] == [d["bytes"]]


def test_info_text_and_the_other_commands_refuse_the_cache(cache, tmp_path):
    path, _ = cache
    rc, out, err = prtkit("info", path)
    assert rc == 0 and "source-field cache" in out and f"source_bytes: [{3 * 4 * 3 * 5 * 8 * 4}]" in out, err
    light = tmp_path / "l.json"
    assert prtkit("light", "--constant", "1", "--order", "2", "-o", light, "-q")[0] == 0
    for cmd in (
        ["relight", path, "--light", light, "-o", tmp_path / "x.npz"],
        ["compress", path, "-o", tmp_path / "c.npz"],
    ):
        rc, _, err = prtkit(*cmd)
        lines = err.splitlines()
        assert rc == 2 and len(lines) == 1 and str(path) in lines[0] and "field cache" in lines[0], (cmd, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.json"]


def test_a_cache_whose_entries_are_no_sources_channels_is_one_line(cache, tmp_path):
    path, _ = cache
    z = np.load(path)
    bad = tmp_path / "bad.sources.npz"  # a shadow-field cache renamed: its keys are bare hashes
    data = {n: z[n] for n in z.files}
    data["key_0"] = np.array(str(z["key_0"])[:-2])
    bad.write_bytes(deterministic_npz(data))
    rc, out, err = prtkit("info", bad)
    assert rc == 2 and out == "" and err.count("\n") == 1 and str(bad) in err and "no source's channel" in err, err
    missing = tmp_path / "one.sources.npz"  # a source without its blue channel
    names = [n for n in z.files if not n.endswith("_0")]  # key_0 is the :b entry (sorted)
    missing.write_bytes(deterministic_npz({n: z[n] for n in names}))
    rc, out, err = prtkit("info", missing)
    assert rc == 2 and err.count("\n") == 1 and "has channels" in err and str(missing) in err, err
