"""A probe grid's .glb through every common glTF-Transform command, with prtkit's extensions (docs/probes.md).

The grid lives in the root's vendor extension ``PRTKIT_probe_transfer`` (src/prtkit/kinds/probes/glb.py): plain
JSON (format, counts, bounds, order, ..., meta) and eight per-probe arrays as accessors.  glTF-Transform keeps it
only through prtkit's config (viewer/gltf-transform/prtkit-extensions.mjs, ``PrtkitProbeTransfer``), which holds
the arrays as the root's accessors, never vertex data.  A grid baked by the real CLI (``prtkit bake SCENE
--probes``: one probe moved out of a crate, one left invalid inside a block, so that valid and moved are not
constant) goes through each command of the real CLI (npm @gltf-transform/cli 4.5.1, viewer/node_modules, as in
tests/io/test_gltf_tools_matrix.py, whose runner this file uses).  The rule: every array comes back exactly (no
tool may quantise or reorder probe data; the reference is a plain reading of the original's BIN chunk written
here), the other keys verbatim, ``prtkit relight`` and the probe shading give the very same numbers, and the
viewer's reader (viewer/src/kinds/probes/probes.js, in node) reads the grid exactly or refuses it in one line.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import test_gltf_tools_matrix as tools

from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.kinds.probes import load_probes, object_radiance, relight_probes
from prtkit.kinds.probes.glb import EXTENSION, save_probes_glb

#: The extension's accessor keys: (ProbeBake's field, numpy dtype, components) of each, as glb.py writes it.
ARRAYS = {
    "positions": ("positions", "<f4", 3),
    "requested": ("requested", "<f4", 3),
    "valid": ("valid", "u1", 1),
    "moved": ("moved", "u1", 1),
    "backFraction": ("back_fraction", "<f4", 1),
    "meanDistance": ("mean_distance", "<f4", 1),
    "transfer": ("transfer", "<f4", 1),
    "depth": ("depth", "<f4", 2),
}
#: Points of a path through the grid (one beside the invalid probe) and their normals, for the shading.
POINTS = np.array([[-1.2, 0.3, -0.8], [0.0, 0.9, 0.0], [1.0, 1.2, 0.6], [0.5, 0.1, 1.5], [-1.9, 1.9, 1.9]])


def _scene(path: Path) -> None:
    """A floor, a ball, a small crate around the grid point (-4/3, 1/8, -1) (its probe moves out: max_shift is
    half the smallest cell side, 0.625) and a block of side 1.8 around (4/3, 11/8, 1) (its probe cannot: invalid)."""
    import trimesh

    parts = []
    for box, at in (([4, 0.1, 4], [0, -0.6, 0]), ([0.4] * 3, [-4 / 3, 0.125, -1]), ([1.8] * 3, [4 / 3, 1.375, 1])):
        b = trimesh.creation.box(extents=box)
        b.apply_translation(at)
        parts.append(b)
    ball = trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    ball.apply_translation([0.2, 0.6, 0])
    trimesh.util.concatenate([ball, *parts]).export(path)


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    """(the CLI's probe .glb (with its scene), the same grid without a scene, {(source, tool): tool output})."""
    d = tmp_path_factory.mktemp("probe_tools")
    _scene(d / "scene.ply")
    src = d / "probes.glb"
    rc, _, err = tools._run([sys.executable, "-m", "prtkit", "bake", d / "scene.ply", "--probes", "3,2,2", "--bounds",
                             "-2,-0.5,-2,2,2,2", "--order", "3", "--rays", "32", "-o", src, "--quiet"])  # fmt: skip
    assert rc == 0, err
    bare = d / "bare.glb"
    save_probes_glb(bare, load_probes(src))
    out = {(s, t): d / f"{s}_{t}.glb" for s in ("probes", "bare") for t in tools.TOOLS}
    tools._run_many([[t, d / f"{s}.glb", f] for (s, t), f in out.items()], d)
    return src, bare, out


def _raw_arrays(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(the extension's JSON, its arrays) of a file as prtkit writes it (tight views of the BIN chunk), read here
    with numpy from the bytes: the reference, independent of prtkit's glTF reader."""
    doc, blob = tools._read_glb(path)
    ext = doc["extensions"][EXTENSION]
    out = {}
    for key, (_, dtype, k) in ARRAYS.items():
        acc = doc["accessors"][ext[key]]
        view = doc["bufferViews"][acc["bufferView"]]
        assert "byteStride" not in view and view.get("buffer", 0) == 0
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        a = np.frombuffer(blob, dtype, acc["count"] * k, start)
        out[key] = a.reshape(acc["count"], k) if k > 1 else a
    return ext, out


def test_the_bake_has_what_the_tools_must_keep(grids):
    """The CLI's grid: a moved and an invalid probe (valid and moved are not constant, so a byte array read with
    the wrong stride shows), positions apart from requested, a scene mesh beside the grid."""
    src, _, _ = grids
    _, a = _raw_arrays(src)
    assert 0 < a["valid"].sum() < len(a["valid"]) and 0 < a["moved"].sum() < len(a["moved"])
    assert not np.array_equal(a["positions"], a["requested"]) and np.abs(a["transfer"]).max() > 0.1
    doc, _ = tools._read_glb(src)
    assert len(doc["meshes"]) == 1


@pytest.mark.parametrize("source", ["probes", "bare"])
@pytest.mark.parametrize("tool", tools.TOOLS)
def test_probe_grid_through_tool(grids, tool, source):
    """Every array exactly (dtype and values, in probe order), every other key of the extension verbatim."""
    src, bare, out = grids
    want_ext, want = _raw_arrays(src if source == "probes" else bare)
    f = out[source, tool]
    b = load_probes(f)
    for key, (field, dtype, _) in ARRAYS.items():
        got = getattr(b, field)
        got = got.reshape(want[key].shape).astype(dtype) if key in ("transfer", "depth") else got.astype(dtype)
        assert np.array_equal(got, want[key]), (tool, key)
    doc, _ = tools._read_glb(f)
    ext = doc["extensions"][EXTENSION]
    assert {k: v for k, v in ext.items() if k not in ARRAYS} == {k: v for k, v in want_ext.items() if k not in ARRAYS}
    assert set(ext) == set(want_ext) and EXTENSION in doc["extensionsUsed"]
    assert EXTENSION not in doc.get("extensionsRequired", [])
    assert not any(doc["accessors"][ext[k]].get("normalized") for k in ARRAYS), tool


def _incident(f: Path, tmp: Path) -> np.ndarray:
    """``prtkit relight F --light venice_sunset -o OUT.npz`` (the CLI's main): the incident SH of every probe."""
    r = tmp / f"{f.stem}.npz"
    assert main(["relight", str(f), "--light", "venice_sunset", "-o", str(r), "--quiet"]) == 0
    return np.load(r)["incident"]


def test_relight_and_shading_give_the_same_numbers(grids, tmp_path):
    """`prtkit relight` of each tool output is the original's, bit for bit, and so is the probe shading of a diffuse
    object at points through the grid (leak-aware trilinear irradiance, object_radiance)."""
    src, _, out = grids
    want = _incident(src, tmp_path)
    a = load_probes(src)
    normals = np.random.default_rng(2).normal(size=POINTS.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    shade = object_radiance(a, want, POINTS, normals)
    assert np.abs(want).max() > 0.05 and np.abs(shade).max() > 0.01  # never a comparison of zeros
    for tool in tools.TOOLS:
        f = out["probes", tool]
        got = _incident(f, tmp_path)
        assert got.dtype == want.dtype and np.array_equal(got, want), tool
        assert np.array_equal(object_radiance(load_probes(f), got, POINTS, normals), shade), tool


VIEWER_READ = """
import { readFileSync, writeFileSync } from "node:fs";
import { probeIrradiance, readProbesGlb, relightProbes } from "../src/kinds/probes/probes.js";
const { light, points, normals, files } = JSON.parse(readFileSync(process.argv[3], "utf8"));
const out = {};
for (const f of files) {
  const b = readFileSync(f);
  try {
    const g = readProbesGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), f);
    const E = probeIrradiance(g, relightProbes(g, light.flat()), points.flat(), normals.flat());
    out[f] = { positions: Array.from(g.positions), valid: Array.from(g.valid), transfer: Array.from(g.transfer),
               depth: Array.from(g.depth), irradiance: Array.from(E), scene: g.scene !== null };
  } catch (e) {
    out[f] = { error: `${e.title ?? ""}: ${e.message}` };
  }
}
writeFileSync(process.argv[2], JSON.stringify(out));
"""


def test_viewer_reads_the_grid_or_refuses_it(grids, tmp_path):
    """The viewer's reader of probe grids on the originals and every tool output: the grid exactly as prtkit reads
    it and the page's irradiance the original's, bit for bit, or a one-line refusal naming the file and the
    extension whose decoder the viewer does not load (never another grid): Draco's with a scene mesh, meshopt's
    (which packs the grid's arrays too) always.  Every other output must read."""
    tools._node()  # skips here, before any work, where node or the CLI is missing
    src, bare, out = grids
    files = [src, bare, *out.values()]
    rng = np.random.default_rng(3)
    normals = rng.normal(size=POINTS.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    light = rng.normal(size=(9, 3))
    job = {
        "light": light.tolist(),
        "points": POINTS.tolist(),
        "normals": normals.tolist(),
        "files": list(map(str, files)),
    }
    (tmp_path / "job.json").write_text(json.dumps(job))
    rc, _, err = tools._node_script(VIEWER_READ, tmp_path / "v.json", tmp_path / "job.json", tag="probe_tools")
    assert rc == 0, err[-3000:]
    res = json.loads((tmp_path / "v.json").read_text())
    from prtkit.kinds.probes import probe_irradiance

    a = load_probes(src)
    reference = probe_irradiance(a, relight_probes(a, light), POINTS, normals)  # prtkit's shading: float32 incident
    for f in (src, bare):
        r = res[str(f)]
        assert "error" not in r, (f, r)
        np.testing.assert_allclose(np.reshape(r["irradiance"], (-1, 3)), reference, rtol=0,
                                   atol=1e-6 * float(np.abs(reference).max()))  # fmt: skip
    read = {}
    for (source, tool), f in out.items():
        r = res[str(f)]
        if "error" in r:
            assert "\n" not in r["error"] and str(f) in r["error"], (source, tool, r["error"])
            assert tool == "meshopt" or (source, tool) == ("probes", "draco"), (source, tool, r["error"])
            ext = "EXT_meshopt_compression" if tool == "meshopt" else "KHR_draco_mesh_compression"
            assert ext in r["error"], (source, tool, r["error"])
            continue
        read[source, tool] = r
        b = load_probes(f)
        np.testing.assert_array_equal(np.reshape(r["positions"], (-1, 3)), b.positions)
        assert np.array_equal(r["valid"], b.valid.astype(np.uint8)), (source, tool)
        np.testing.assert_array_equal(np.reshape(r["transfer"], b.transfer.shape), b.transfer)
        np.testing.assert_array_equal(np.reshape(r["depth"], b.depth.shape), b.depth)
        assert r["irradiance"] == res[str(src if source == "probes" else bare)]["irradiance"], (source, tool)
        assert r["scene"] == (source == "probes"), (source, tool)
    assert len(read) == 2 * len(tools.TOOLS) - 3  # all but meshopt's two and Draco's with the scene mesh


def test_without_the_extension_the_grid_is_refused(grids, tmp_path):
    """A glTF-Transform without prtkit's config drops the root extension: prtkit refuses the file in one line."""
    src, _, _ = grids
    dst = tmp_path / "dropped.glb"
    tools._run_many([["prune", src, dst]], tmp_path, config=False)
    with pytest.raises(InputError, match=f"no {EXTENSION} extension") as exc:
        load_probes(dst)
    assert "\n" not in str(exc.value) and str(dst) in str(exc.value)


def test_tool_outputs_pass_the_khronos_validator(grids):
    """No error, no warning: the meshopt output's byte stride that prtkit's config declares on the view of the
    one-byte arrays included (the validator knows neither extension: UNSUPPORTED_EXTENSION, UNUSED_OBJECT)."""
    from gltf_validator import validate

    _, _, out = grids
    for f, r in validate(list(out.values())).items():
        assert r["errors"] == 0 and r["warnings"] == 0, (f, r)
        assert set(r["codes"]) <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, (f, r)
