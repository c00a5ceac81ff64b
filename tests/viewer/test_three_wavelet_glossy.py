"""The three.js module's glossy wavelet bakes (issue 27): viewer/lib/prtkit-three-wavelet-glossy.ts against
``prtkit relight --view``.

The module is built here with Vite's library mode (as tests/viewer/test_three_module.py builds viewer/lib, three.js
external) from an entry that re-exports it, and run in node on a glossy wavelet .glb: the mesh turned, moved and
scaled in its scene, the map turned by a light rotation, a camera in world space.  Its per-vertex exit radiance is
compared with ``prtkit relight BAKE --light MAP --rotate Y,P,R --terms 200 --weighting area --view EYE`` (the
Python relight is the reference: prtkit.relight.wavelet_glossy), the light's yaw less the mesh's turn and the eye
the camera's position brought into the mesh's frame here (R^T (c - t) / s).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh

from prtkit.cli import main
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import save_bake
from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
NODE = shutil.which("node")
TERMS = 200
#: (light yaw, pitch, roll), the mesh's turn about +Y in degrees, its translation and uniform scale, the cameras.
CASES = [
    ((60, 20, 0), 0.0, (0.0, 0.0, 0.0), 1.0, [(0.4, 1.5, 3.0), (-2.5, 0.8, 1.0)]),
    ((150, -30, 0), 35.0, (0.5, -0.25, 1.0), 1.5, [(1.0, 2.5, 4.0)]),
]

ENTRY = """
export { prtkitWaveletGlossyFromBuffer } from "../../lib/prtkit-three-wavelet-glossy";
export { isPrtkitWavelet, prtkitFromBuffer } from "../../lib/prtkit-three";
export { decodeMap } from "../../src/core/env_files";
"""

CONFIG = """
import { fileURLToPath } from "node:url";
import { defineConfig } from "vite";
const here = (p) => fileURLToPath(new URL(p, import.meta.url));
export default defineConfig({
  root: here("../.."), resolve: { alias: { "@prtkit-shaders": here("../../../src/prtkit/runtimes/glsl") } },
  publicDir: false, logLevel: "warn",
  build: { outDir: here("./out"), emptyOutDir: true, target: "es2022", minify: false,
    lib: { entry: here("./entry.ts"), formats: ["es"], fileName: () => "m.js" },
    rollupOptions: { external: ["three"] } },
});
"""

RUN = """
import { readFileSync, writeFileSync } from "node:fs";
import * as THREE from "three";
import { decodeMap, isPrtkitWavelet, prtkitFromBuffer, prtkitWaveletGlossyFromBuffer } from "./out/m.js";
const [glb, exr, casesFile, outFile] = process.argv.slice(2);
const buf = (f) => { const b = readFileSync(f); return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength); };
const map = decodeMap("venice.exr", buf(exr));
const light = { rgba: map.rgba, width: map.width, height: map.height };
const any = await prtkitFromBuffer(buf(glb), "g.glb"); // loadPrtkit's dispatch on the file's kind
const out = { dispatch: { kind: any.kind(), wavelet: isPrtkitWavelet(any) }, cases: [] };
for (const c of JSON.parse(readFileSync(casesFile, "utf8"))) {
  const prt = prtkitWaveletGlossyFromBuffer(buf(glb), "g.glb");
  const scene = new THREE.Scene();
  scene.add(prt.object);
  prt.mesh.rotation.y = (c.turn * Math.PI) / 180;
  prt.mesh.position.fromArray(c.t);
  prt.mesh.scale.setScalar(c.s);
  prt.setTerms(c.terms, "area");
  prt.setLight(light, c.rot);
  const views = [];
  for (const cam of c.cameras) {
    const camera = new THREE.PerspectiveCamera(40, 1, 0.1, 100);
    camera.position.fromArray(cam);
    camera.lookAt(0, 0, 0);
    prt.mesh.onBeforeRender(null, scene, camera); // what three.js's draw calls
    const again = prt.update(camera); // nothing moved: no new shading
    views.push({ radiance: Array.from(prt.radiance()), eye: prt.lastEye().toArray(), again, kind: prt.kind(),
                 terms: prt.lastTerms().indices.length });
  }
  out.cases.push(views);
  prt.dispose();
}
writeFileSync(outFile, JSON.stringify(out));
"""


def _bake(path: Path) -> None:
    """A glossy ball over a ground quad (its shadow), shadowed, Phong 20 with a diffuse row, K = 3, N = 8."""
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.6)
    ground = np.array([[-2, -0.7, -2], [2, -0.7, -2], [2, -0.7, 2], [-2, -0.7, 2.0]])
    pos = np.vstack([ball.vertices, ground])
    faces = np.vstack([ball.faces, len(ball.vertices) + np.array([[0, 2, 1], [0, 3, 2]])])
    b = bake_wavelet_glossy_mesh(
        finish_mesh("scene", pos, faces), BakeOptions(mode="shadowed", quiet=True, threads=1), lobe="phong:20",
        diffuse=(0.3, 0.25, 0.2), specular=(0.8, 0.7, 0.6), brdf_terms=3, brdf_resolution=8, cube_size=8, rays=64,
    )  # fmt: skip
    save_bake(path, b)


@pytest.fixture(scope="module")
def module_run(tmp_path_factory):
    """(the bake, the map, the cases, what the module shaded: per case, per camera)."""
    if NODE is None or not (VIEWER / "node_modules/vite").is_dir():
        pytest.skip("node or viewer/node_modules is missing (cd viewer && npm ci)")
    t = tmp_path_factory.mktemp("three_glossy")
    bake, exr = t / "g.glb", t / "venice.exr"
    _bake(bake)
    shutil.copyfile(hdri_dir() / "venice_sunset_512.exr", exr)
    cases = [{"rot": list(r), "turn": turn, "t": list(tr), "s": s, "cameras": [list(c) for c in cams], "terms": TERMS}
             for r, turn, tr, s, cams in CASES]  # fmt: skip
    (t / "cases.json").write_text(json.dumps(cases))
    # Inside viewer/ so that Vite and node find viewer/node_modules (three); one folder per run.
    work = VIEWER / "tests" / f".three_glossy_{abs(hash(str(t)))}"
    try:
        work.mkdir()
        (work / "entry.ts").write_text(ENTRY)
        (work / "vite.config.mjs").write_text(CONFIG)
        (work / "run.mjs").write_text(RUN)
        r = subprocess.run([NODE, "node_modules/vite/bin/vite.js", "build", "--config", str(work / "vite.config.mjs")],
                           cwd=VIEWER, capture_output=True, text=True, timeout=300)  # fmt: skip
        assert r.returncode == 0 and (work / "out/m.js").is_file(), r.stderr[-3000:]
        r = subprocess.run([NODE, str(work / "run.mjs"), str(bake), str(exr), str(t / "cases.json"), str(t / "o.json")],
                           cwd=VIEWER, capture_output=True, text=True, timeout=300)  # fmt: skip
        assert r.returncode == 0, r.stderr[-3000:]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return bake, exr, cases, json.loads((t / "o.json").read_text())


def _mesh_frame_eye(camera, turn, t, s) -> np.ndarray:
    """The camera's position in the mesh's frame: R^T (c - t) / s, R the turn about +Y."""
    a = math.radians(turn)
    r = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return r.T @ (np.asarray(camera, float) - np.asarray(t, float)) / s


def _relight(bake: Path, exr: Path, rot, eye, out: Path) -> np.ndarray:
    def csv(v):
        return ",".join(f"{x:.9g}" for x in v)

    args = ["relight", str(bake), "--light", str(exr), "--rotate", csv(rot), "--terms", str(TERMS),
            "--weighting", "area", "--view", csv(eye), "-q", "-o", str(out)]  # fmt: skip
    assert main(args) == 0
    with np.load(out) as f:
        return f["radiance"]


def test_module_shades_as_prtkit_relight_view(module_run, tmp_path):
    """loadPrtkit's dispatch gives the glossy wavelet module (isPrtkitWavelet: lit by a map).  Each camera's
    shading equals prtkit relight --view at the camera's eye in the mesh's frame, the light turned by its rotation
    less the mesh's turn; the eye moves the highlight (the two cameras of a case differ)."""
    bake, exr, cases, out = module_run
    assert out["dispatch"] == {"kind": "wavelet_glossy", "wavelet": True}  # prtkitFromBuffer / loadPrtkit
    res = out["cases"]
    for i, (case, views) in enumerate(zip(cases, res, strict=True)):
        rot = (case["rot"][0] - case["turn"], *case["rot"][1:])
        shaded = []
        for j, (cam, v) in enumerate(zip(case["cameras"], views, strict=True)):
            assert v["kind"] == "wavelet_glossy" and v["terms"] == TERMS and v["again"] is False, v["kind"]
            eye = _mesh_frame_eye(cam, case["turn"], case["t"], case["s"])
            np.testing.assert_allclose(v["eye"], eye, rtol=0, atol=1e-5)
            want = _relight(bake, exr, rot, eye, tmp_path / f"r{i}{j}.npz")
            got = np.reshape(v["radiance"], want.shape)
            peak = float(np.abs(want).max())
            assert peak > 0.05
            err = float(np.abs(got - want).max())
            assert err <= 1e-5 * peak, (i, j, err, peak)
            shaded.append(got)
        if len(shaded) > 1:
            assert float(np.abs(shaded[0] - shaded[1]).max()) > 0.05 * float(np.abs(shaded[0]).max())
