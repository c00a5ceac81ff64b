"""The viewer on a wavelet bake (issue 14) in headless Chromium (SwiftShader, playwright-core).

The page relights per frame in a Web Worker (viewer/src/kinds/wavelet/wavelet.js: the map resampled on the cube,
Haar, top K, sparse product); its screenshots are compared with ``prtkit render`` of the same bake,
light, rotation, K and camera, as tests/viewer/test_viewer.py does for SH bakes.  A node check first runs
the page's JavaScript chain against prtkit's Python (``relight_wavelet`` of ``project_wavelet``), and
another the worker's fast chain (wavelet_fast.js, the WebAssembly product of wavelet_wasm.js) against
numpy written here (issue 30).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from browser import NODE, VIEWER, needs_browser, read_png, run_page
from meshes import grid_plane
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import load_any_bake, save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.lights import load_environment
from prtkit.lights.wavelet import project_wavelet
from prtkit.relight.wavelet import relight_wavelet
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions
from prtkit.wavelet.haar import support_solid_angles

HDRI = hdri_dir() / "venice_sunset_512.exr"
PRTKIT = [sys.executable, "-m", "prtkit"]
#: Screenshot vs prtkit render (8-bit display values, all pixels), as tests/viewer/test_viewer.py's tolerances.
MEAN_TOL, P99_TOL = 3.0, 20.0
#: The two views: (name, light rotation, K).
SHOTS = [("rotated", (60, 20, 0), 200), ("turned", (180, -40, 0), 60)]


def _scene_bake(path: Path, cube: int = 8) -> Path:
    """A ball over a ground grid (a hard shadow), shadowed wavelet bake, 1 channel, 8 bits."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    ground = grid_plane(n=24, size=3.0, y=-0.6)
    pos = np.vstack([ball.vertices, ground.positions])
    faces = np.vstack([ball.faces, ground.faces + len(ball.vertices)])
    b = bake_wavelet_mesh(finish_mesh("scene", pos, faces), BakeOptions(mode="shadowed"), cube_size=cube, bits=8)
    save_bake(path, b)
    return path


NODE_CHAIN = """
import { readFileSync, writeFileSync } from "node:fs";
import { readWaveletGlb, cubeSampler, defaultSupersample, environmentCube, forwardHaar, selectionWeights, topK,
  sparseProduct } from "../src/kinds/wavelet/wavelet.js";
import { eulerYXZ } from "../src/math/sh_rotation.js";
const [glb, envf, w, h, outf] = process.argv.slice(2);
const b = readFileSync(glb), e = readFileSync(envf);
const bake = readWaveletGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), "b.glb");
const rgba = new Float32Array(e.buffer.slice(e.byteOffset, e.byteOffset + e.byteLength));
const out = {};
for (const [name, R, k, weighting] of [["a", [60, 20, 0], 200, "area"], ["b", [-100, 35, 0], 60, "none"],
                                        ["c", [0, 0, 0], 30, "transport"]]) {
  const cube = environmentCube(rgba, +w, +h, eulerYXZ(...R), cubeSampler(bake.size, defaultSupersample(+h, bake.size)));
  forwardHaar(cube, bake.size);
  const { indices, values } = topK(cube, k, selectionWeights(bake.size, weighting, bake));
  out[name] = { indices: Array.from(indices), colours: Array.from(sparseProduct(bake, indices, values)) };
}
writeFileSync(outf, JSON.stringify(out));
"""


def test_js_chain_matches_python(tmp_path):
    if NODE is None:
        pytest.skip("node is not installed")
    bake_path = _scene_bake(tmp_path / "s.glb", cube=4)
    bake = load_any_bake(bake_path)
    env = load_environment(HDRI)
    h, w = env.pixels.shape[:2]
    rgba = np.concatenate([env.pixels.astype(np.float32), np.ones((h, w, 1), np.float32)], axis=2)
    rgba.tofile(tmp_path / "env.f32")
    script = VIEWER / "tests" / ".wavelet_chain_tmp.mjs"
    try:
        script.write_text(NODE_CHAIN)
        args = [NODE, str(script), str(bake_path), str(tmp_path / "env.f32"), str(w), str(h), str(tmp_path / "js.json")]
        r = subprocess.run(args, capture_output=True, text=True, cwd=VIEWER, timeout=120)
    finally:
        script.unlink(missing_ok=True)
    assert r.returncode == 0, r.stderr
    js = json.loads((tmp_path / "js.json").read_text())
    weights = {"a": None, "b": None, "c": bake.transfer.column_weights()}
    for name, rot, k, weighting in (("a", (60, 20, 0), 200, "area"), ("b", (-100, 35, 0), 60, "none"),
                                    ("c", (0, 0, 0), 30, "transport")):  # fmt: skip
        light = project_wavelet(env, bake.cube_size, rotate=rot).terms(min(k, 96), weighting, weights[name])
        ref = relight_wavelet(bake.transfer, light)
        assert js[name]["indices"] == light.indices.tolist(), name
        got = np.array(js[name]["colours"]).reshape(-1, 3)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-5 * np.abs(ref).max())


PAGE = """
  await page.goto(cfg.url);
  await ready(page);
  res.error = await page.evaluate(() => window.prtkitError);
  if (!res.error) {
    await page.locator("canvas").screenshot({ path: join(cfg.out, "rotated.png") });
    res.first = await page.evaluate(() => window.prtkit.state());
    const [y, p, r] = cfg.turned.rot;
    await page.evaluate(async ([y, p, r, k]) => {
      await window.prtkit.setTerms(k);
      await window.prtkit.setLightRotation(y, p, r);
    }, [y, p, r, cfg.turned.terms]);
    await page.locator("canvas").screenshot({ path: join(cfg.out, "turned.png") });
    res.second = await page.evaluate(() => window.prtkit.state());
    res.readout = await page.evaluate(() => document.getElementById("fps").textContent);
  }
"""


@needs_browser
def test_viewer_wavelet_in_browser(tmp_path):
    bake = _scene_bake(tmp_path / "scene.glb")
    size = "256x256"
    renders = {
        name: children.start(
            PRTKIT
            + [
                "render",
                str(bake),
                "--light",
                str(HDRI),
                "--camera=30,15",
                f"--rotate-light={','.join(map(str, rot))}",
                "--terms",
                str(k),
                "--weighting",
                "area",
                "--background",
                "0,0,0",
                "--size",
                size,
                "-q",
                "-o",
                str(tmp_path / f"ref_{name}.png"),
            ],
            stderr=subprocess.PIPE,
        )  # fmt: skip
        for name, rot, k in SHOTS
    }
    with vs.ViewerServer(bake, HDRI, port=0).start() as server:
        (rot, k) = SHOTS[0][1:]
        url = server.page_url(size=size, camera="30,15", rot=",".join(map(str, rot)), terms=k, ui=0, loop=0, bg="0,0,0")
        cfg = {"url": url, "turned": {"rot": list(SHOTS[1][1]), "terms": SHOTS[1][2]}}
        res = run_page(PAGE, cfg, tmp_path, "wavelet", timeout=180)
    assert res["first"]["basis"] == "wavelet" and res["first"]["terms"] == 200 and res["second"]["terms"] == 60
    assert res["second"]["rot"] == list(SHOTS[1][1]) and "ms/frame" in res["readout"], res
    for p in renders.values():
        assert p.wait(timeout=120) == 0, p.stderr.read().decode() if p.stderr else ""
    stats = {}
    for name, _, _ in SHOTS:
        a, b = read_png(tmp_path / f"{name}.png"), read_png(tmp_path / f"ref_{name}.png")
        assert a.shape == b.shape, (a.shape, b.shape)
        d = np.abs(a - b).max(axis=2)
        stats[name] = (float(d.mean()), float(np.percentile(d, 99)), float(b.mean()))
    print(f"\nwavelet viewer vs prtkit render (8-bit: mean, p99, reference mean): {stats}; page: {res['readout']}")
    for name, (mean, p99, ref_mean) in stats.items():
        assert ref_mean > 5, f"{name}: the reference is black"
        assert mean < MEAN_TOL and p99 < P99_TOL, f"{name}: mean {mean:.2f}, p99 {p99:.1f} (shots in {tmp_path})"
    # The two lights differ visibly, so the comparison above would catch a page that ignored the rotation.
    diff = np.abs(read_png(tmp_path / "ref_rotated.png") - read_png(tmp_path / "ref_turned.png")).max(axis=2)
    assert diff.mean() > 2 * MEAN_TOL, diff.mean()


NODE_FAST = """
import { readFileSync, writeFileSync } from "node:fs";
import { readWaveletGlb } from "../src/kinds/wavelet/wavelet.js";
import { waveletRelighter } from "../src/kinds/wavelet/wavelet_fast.js";
import { eulerYXZ } from "../src/math/sh_rotation.js";
const [glb, envf, w, h, outf, framesJson] = process.argv.slice(2);
const b = readFileSync(glb), e = readFileSync(envf);
const bake = readWaveletGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), "b.glb");
const rgba = new Float32Array(e.buffer.slice(e.byteOffset, e.byteOffset + e.byteLength));
const out = { bake: { indptr: Array.from(bake.indptr), rows: Array.from(bake.rows), values: Array.from(bake.values),
  step: Array.from(bake.step), channels: bake.channels } };
// The same q as 16-bit and float32 values: the product's other two loads.
for (const [name, V] of [["int8", null], ["int16", Int16Array], ["float32", Float32Array]]) {
  for (const wasm of [true, false]) {
    const r = waveletRelighter(V ? { ...bake, values: V.from(bake.values) } : bake, { wasm });
    r.setEnvironment(rgba, +w, +h);
    out[`${name} ${wasm}`] = { wasm: r.wasm, frames: JSON.parse(framesJson).map(([rot, k, weighting]) => {
      const f = r.frame(eulerYXZ(...rot), k, weighting);
      return { indices: Array.from(f.indices), values: Array.from(f.values), colours: Array.from(f.colours) };
    }) };
  }
}
writeFileSync(outf, JSON.stringify(out));
"""


def test_fast_relight_matches_numpy(tmp_path):
    """The worker's chain (wavelet_fast.js: cached light, native-sort top K, WebAssembly product) vs numpy."""
    if NODE is None:
        pytest.skip("node is not installed")
    bake_path = _scene_bake(tmp_path / "s.glb", cube=8)
    n, m = 8, 6 * 8 * 8
    env = load_environment(HDRI)
    h, w = env.pixels.shape[:2]
    rgba = np.concatenate([env.pixels.astype(np.float32), np.ones((h, w, 1), np.float32)], axis=2)
    rgba.tofile(tmp_path / "env.f32")
    # A K change at the same rotation (the light reused), a new rotation, all terms.
    frames = [
        ((60, 20, 0), 200, "area"),
        ((60, 20, 0), 60, "none"),
        ((-100, 35, 0), 60, "none"),
        ((-100, 35, 0), m, "area"),
    ]
    script = VIEWER / "tests" / ".wavelet_fast_tmp.mjs"
    try:
        script.write_text(NODE_FAST)
        args = [NODE, str(script), str(bake_path), str(tmp_path / "env.f32"), str(w), str(h), str(tmp_path / "js.json")]
        r = subprocess.run(args + [json.dumps(frames)], capture_output=True, text=True, cwd=VIEWER, timeout=120)
    finally:
        script.unlink(missing_ok=True)
    assert r.returncode == 0, r.stderr
    js = json.loads((tmp_path / "js.json").read_text())
    t = js.pop("bake")
    assert t["channels"] == 1
    indptr, rows = np.array(t["indptr"]), np.array(t["rows"])
    q, step = np.array(t["values"], np.float64), np.array(t["step"], np.float64)
    cols = np.repeat(np.arange(m), np.diff(indptr))
    n_rows = len(step)
    area = support_solid_angles(n).reshape(-1)  # (6 N^2,) the supports' solid angles, Mallat layout per face
    for key, run in js.items():
        assert run["wasm"] == key.endswith("true"), key  # node has WebAssembly SIMD
        for (rot, k, weighting), f in zip(frames, run["frames"], strict=True):
            coeffs = project_wavelet(env, n, rotate=rot).coeffs  # (3, M)
            weight = np.ones(m) if weighting == "none" else area
            score = np.linalg.norm(coeffs, axis=0) * weight
            want = np.sort(np.lexsort((np.arange(m), -score))[:k])  # by score, ties to the lower index
            assert f["indices"] == want.tolist(), (key, rot, k)
            lv = np.array(f["values"]).reshape(-1, 3)
            np.testing.assert_allclose(lv, coeffs[:, want].T, rtol=0, atol=1e-6 * np.abs(coeffs).max())
            # B[r, c] = step[r] sum over the kept terms' entries q L[t, c], in float64.
            slot = np.full(m, -1)
            slot[want] = np.arange(len(want))
            keep = slot[cols] >= 0
            acc = np.zeros((n_rows, 3))
            np.add.at(acc, rows[keep], q[keep, None] * lv[slot[cols[keep]]])
            ref = acc * step[:, None]
            got = np.array(f["colours"]).reshape(-1, 3)
            np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-7 * np.abs(ref).max(), err_msg=f"{key} {rot} {k}")
