"""The viewer's one node-placement reader (viewer/src/core/node_placement.js) against prtkit's
(prtkit.io.gltf_nodes.mesh_similarity), in node: the transfer pages' placeMesh follows a translation and a
uniform scale and refuses a turn; the probe page's placeScene follows any similarity (positions and normals);
both refuse a non-uniform scale, a mirror and a cycle in one line.  Node chains with TRS and matrix nodes.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pygltflib as g
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
import test_gltf_tools_matrix as tools  # noqa: E402  (the node-script runner)

from prtkit.errors import InputError  # noqa: E402
from prtkit.io.gltf_nodes import mesh_similarity  # noqa: E402

SCRIPT = """
import { readFileSync, writeFileSync } from "node:fs";
import { placeMesh } from "../src/kinds/wavelet/wavelet_glb.js";
import { placeScene } from "../src/kinds/probes/probes.js";
const [out, job] = process.argv.slice(2);
const cases = JSON.parse(readFileSync(job, "utf8"));
const bad = (m) => new Error(m);
const res = cases.map(({ json, positions, normals }) => {
  const r = {};
  const readers = [["mesh", (p, n) => placeMesh(json, p, bad)], ["scene", (p, n) => placeScene(json, p, n, bad)]];
  for (const [name, run] of readers) {
    const p = Float32Array.from(positions), n = Float32Array.from(normals);
    try { run(p, n); r[name] = { positions: Array.from(p), normals: Array.from(n) }; }
    catch (e) { r[name] = { error: String(e.message) }; }
  }
  return r;
});
writeFileSync(out, JSON.stringify(res));
"""

S = math.sqrt(0.5)
CASES = {
    "moved and scaled": [dict(mesh=0, translation=[1.0, -2.0, 0.5], scale=[0.25, 0.25, 0.25])],
    "turned": [dict(mesh=0, rotation=[0.0, S, 0.0, S], translation=[0.0, 1.0, 0.0])],
    "parent matrix": [
        dict(mesh=0, scale=[2.0, 2.0, 2.0]),
        dict(children=[0], matrix=[0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 3.0, 0, -1.0, 1]),
    ],
    "turned parent": [dict(mesh=0, translation=[1.0, 0, 0]), dict(children=[0], rotation=[0.0, 0.0, S, S])],
    "stretched": [dict(mesh=0, scale=[1.0, 2.0, 1.0])],
    "mirrored": [dict(mesh=0, scale=[-1.0, -1.0, -1.0])],
    "cycle": [dict(mesh=0, children=[1]), dict(children=[0])],
}


def _python(nodes, positions, normals):
    sim = mesh_similarity(g.GLTF2(nodes=[g.Node(**n) for n in nodes]), Path("scene.glb"))
    return (positions, normals) if sim is None else sim.apply(positions, normals)


def test_placement_is_prtkits(tmp_path):
    rng = np.random.default_rng(0)
    p = rng.uniform(-1, 1, (20, 3)).astype(np.float32)
    n = rng.normal(size=(20, 3))
    n = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
    job = [
        dict(json={"nodes": nodes}, positions=p.ravel().tolist(), normals=n.ravel().tolist())
        for nodes in CASES.values()
    ]
    (tmp_path / "job.json").write_text(json.dumps(job))
    rc, _, err = tools._node_script(SCRIPT, tmp_path / "out.json", tmp_path / "job.json", tag="node_placement")
    assert rc == 0, err[-3000:]
    got = dict(zip(CASES, json.loads((tmp_path / "out.json").read_text())))
    for name, nodes in CASES.items():
        r = got[name]
        try:
            ref_p, ref_n = _python(nodes, p.astype(float), n.astype(float))
        except InputError as e:  # refused by prtkit: refused by both readers of the page, in one line
            assert "error" in r["mesh"] and "error" in r["scene"], (name, r)
            assert "\n" not in r["scene"]["error"] and ("cycle" in str(e)) == ("cycle" in r["scene"]["error"])
            continue
        scene_p = np.array(r["scene"]["positions"]).reshape(-1, 3)
        scene_n = np.array(r["scene"]["normals"]).reshape(-1, 3)
        np.testing.assert_allclose(scene_p, ref_p, atol=2e-6, err_msg=name)
        np.testing.assert_allclose(scene_n, ref_n, atol=2e-6, err_msg=name)
        if "turned" in name:  # the transfer pages cannot follow a turn: refused, naming why
            assert "does not rotate" in r["mesh"]["error"], (name, r["mesh"])
        else:  # a translation and a uniform scale: followed, normals untouched
            np.testing.assert_allclose(np.array(r["mesh"]["positions"]).reshape(-1, 3), ref_p, atol=2e-6, err_msg=name)
            assert r["mesh"]["normals"] == n.ravel().tolist()


@pytest.mark.parametrize("name", ["turned", "parent matrix"])
def test_the_cases_move_the_mesh(name):
    # The cases are not the identity (a test of no placement would pass on a reader that ignores nodes).
    p = np.eye(3)
    assert not np.allclose(_python(CASES[name], p, p)[0], p)
