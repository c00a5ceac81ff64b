"""The viewer on a glossy wavelet bake (issue 27) in headless Chromium (SwiftShader, playwright-core).

The page relights in two halves (viewer/src/kinds/wavelet_glossy/): the worker's wavelet chain on the V R rows
when the light turns, then per camera move each vertex's rows turned toward the eye by the BRDF's view factors
g_k in its local frame.  Its per-vertex exit radiance is compared with ``prtkit relight --view EYE`` of the same
bake (the Python relight is the reference: prtkit.relight.wavelet_glossy.shade_wavelet_glossy) at the page's
own eye, for two camera positions and two light rotations; its screenshot with ``prtkit render`` at the same
camera.  The bake is served as its .npz, so the server's conversion to the glossy wavelet .glb
(prtkit.kinds.wavelet_glossy.glb) and the page's reader of it are in the loop.  A node check first runs the
page's reader and shading (wavelet_glossy.js) on a .glb whose vertices were permuted (rows following
``_prtkit_vertex``) against numpy written here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh

import children
from browser import NODE, VIEWER, needs_browser, read_png, run_page
from meshes import grid_plane
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.kinds.registry import load_any, save_bake
from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions

HDRI = hdri_dir() / "venice_sunset_512.exr"
PRTKIT = [sys.executable, "-m", "prtkit"]
#: The views: (name, camera yaw, pitch, light rotation); K = 200 of 384 throughout.
VIEWS = [("front", 30, 15, (60, 20, 0)), ("above", -120, 40, (60, 20, 0)), ("turned", -120, 40, (180, -40, 0))]
TERMS = 200
#: Screenshot vs prtkit render (8-bit display values), as tests/viewer/test_viewer_wavelet.py's.
MEAN_TOL, P99_TOL = 3.0, 20.0


def _scene_bake(path: Path) -> Path:
    """A glossy ball over a ground grid (its shadow), shadowed, Phong 30, K = 4, N = 8, mostly specular."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    ground = grid_plane(n=16, size=3.0, y=-0.6)
    pos = np.vstack([ball.vertices, ground.positions])
    faces = np.vstack([ball.faces, ground.faces + len(ball.vertices)])
    b = bake_wavelet_glossy_mesh(
        finish_mesh("scene", pos, faces), BakeOptions(mode="shadowed", quiet=True, threads=1), lobe="phong:30",
        diffuse=0.2, specular=(0.9, 0.8, 0.6), brdf_terms=4, brdf_resolution=16, cube_size=8, bits=8,
    )  # fmt: skip
    save_bake(path, b)
    return path


def _relight(bake: Path, eye, rot, out: Path) -> np.ndarray:
    """``prtkit relight --view EYE`` of the bake: exit radiance (V, 3)."""
    args = ["relight", bake, "--light", HDRI, "--rotate", ",".join(map(str, rot)), "--terms", TERMS,
            "--weighting", "area", "--view", ",".join(f"{x:.9g}" for x in eye), "-q", "-o", out]  # fmt: skip
    r = subprocess.run(PRTKIT + [str(a) for a in args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with np.load(out) as f:
        return f["radiance"]


NODE_SHADE = """
import { readFileSync, writeFileSync } from "node:fs";
import { readWaveletGlossyGlb, glossyShader } from "../src/kinds/wavelet_glossy/wavelet_glossy.js";
const [glb, yf, eyes, outf, ...hostile] = process.argv.slice(2);
const b = readFileSync(glb), yb = readFileSync(yf);
const bake = readWaveletGlossyGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), "p.glb");
const y = new Float32Array(yb.buffer.slice(yb.byteOffset, yb.byteOffset + yb.byteLength));
const sh = glossyShader(bake);
writeFileSync(outf, JSON.stringify({ V: bake.nVertices, R: bake.rowsPerVertex,
  indptr: Array.from(bake.indptr), rows: Array.from(bake.rows), values: Array.from(bake.values),
  step: Array.from(bake.step), shaded: JSON.parse(eyes).map((e) => Array.from(sh.shade(y, e))),
  refused: hostile.map((f) => { const h = readFileSync(f);
    try { readWaveletGlossyGlb(h.buffer.slice(h.byteOffset, h.byteOffset + h.byteLength), f); return null; }
    catch (err) { return String(err.message); } }) }));
"""


def test_reader_and_shading_match_numpy(tmp_path):
    """wavelet_glossy.js on a .glb with permuted vertices: the rows follow _prtkit_vertex, and the shading equals
    B = D y_0 + S sum_k g_k(wo) y_k with frames, view directions and a bilinear paraboloid lookup written here."""
    if NODE is None:
        pytest.skip("node is not installed")
    m = trimesh.creation.icosphere(subdivisions=1)
    b = bake_wavelet_glossy_mesh(
        finish_mesh("ball", m.vertices, m.faces), BakeOptions(mode="unshadowed", quiet=True), lobe="ward:0.3",
        diffuse=(0.3, 0.2, 0.1), specular=0.7, brdf_terms=3, brdf_resolution=8, cube_size=4, bits=16,
    )  # fmt: skip
    save_bake(tmp_path / "a.glb", b)
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    prim = g.meshes[0].primitives[0]
    perm = np.random.default_rng(1).permutation(b.n_vertices)  # file vertex j is vertex perm[j]
    blob = bytearray(g.binary_blob())
    for name, dt, c in (("POSITION", "<f4", 3), ("NORMAL", "<f4", 3), ("_prtkit_vertex", "<u2", 2)):
        acc = g.accessors[getattr(prim.attributes, name)]
        off = g.bufferViews[acc.bufferView].byteOffset
        a = np.frombuffer(blob, dt, acc.count * c, off).reshape(acc.count, c)
        blob[off : off + a.nbytes] = a[perm].tobytes()
    g.set_binary_blob(bytes(blob))
    (tmp_path / "p.glb").write_bytes(b"".join(g.save_to_bytes()))
    # Files the page must refuse with a message naming them: cut short, R not K + 1, no BRDF extension.
    data = (tmp_path / "a.glb").read_bytes()
    hostile = [tmp_path / "cut.glb", tmp_path / "rows.glb", tmp_path / "nobrdf.glb"]
    hostile[0].write_bytes(data[: len(data) // 2])
    for path, edit in ((hostile[1], lambda e: e.update(rowsPerVertex=9)), (hostile[2], lambda e: e.clear())):
        h = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
        edit(h.meshes[0].primitives[0].extensions["PRTKIT_wavelet_glossy"])
        path.write_bytes(b"".join(h.save_to_bytes()))
    v, r = b.n_vertices, b.rows_per_vertex
    y = np.random.default_rng(2).random((v, r, 3)).astype(np.float32)  # row radiances per file vertex
    y.tofile(tmp_path / "y.f32")
    eyes = [[0.3, 2.0, 4.0], [-3.0, -1.0, 0.5]]
    script = VIEWER / "tests" / ".wavelet_glossy_shade_tmp.mjs"
    try:
        script.write_text(NODE_SHADE)
        files = [str(tmp_path / f) for f in ("p.glb", "y.f32")]
        args = [NODE, str(script), *files, json.dumps(eyes), str(tmp_path / "o.json"), *map(str, hostile)]
        res = subprocess.run(args, capture_output=True, text=True, cwd=VIEWER, timeout=120)
    finally:
        script.unlink(missing_ok=True)
    assert res.returncode == 0, res.stderr
    js = json.loads((tmp_path / "o.json").read_text())
    assert (js["V"], js["R"]) == (v, r)
    for path, said, words in zip(hostile, js["refused"], ("BIN chunk", "rowsPerVertex", "brdfTerms"), strict=True):
        assert said is not None and str(path) in said and words in said, (path, said)
    # The rows: file vertex j's R rows are written vertex perm[j]'s (dense, dequantised, compared exactly).
    m6 = 6 * 16
    dense = np.zeros((v * r, m6))
    cols = np.repeat(np.arange(m6), np.diff(js["indptr"]))
    dense[np.array(js["rows"]), cols] = np.array(js["values"]) * np.array(js["step"])[js["rows"]]
    want = b.transfer.to_dense().reshape(v, r, m6)[perm].reshape(v * r, m6)
    np.testing.assert_allclose(dense, want, rtol=1e-6, atol=1e-7 * np.abs(want).max())
    # The shading, in numpy from the bake's own tables (not prtkit's shading code).
    pos, nrm = b.positions[perm].astype(np.float32).astype(np.float64), b.normals[perm].astype(np.float32)
    n = nrm / np.linalg.norm(nrm.astype(np.float64), axis=1, keepdims=True)
    s = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (s + n[:, 2])
    bb = n[:, 0] * n[:, 1] * a
    frame = np.stack([np.stack([1 + s * n[:, 0] ** 2 * a, s * bb, -s * n[:, 0]], 1),
                      np.stack([bb, s + n[:, 1] ** 2 * a, -n[:, 1]], 1), n], 1)  # fmt: skip
    assert np.allclose(np.einsum("vij,vkj->vik", frame, frame), np.eye(3), atol=1e-12)  # orthonormal, z = n
    table, mm = b.brdf.view_table.astype(np.float64), b.brdf.resolution
    for eye, got in zip(eyes, js["shaded"], strict=True):
        w = np.asarray(eye) - pos
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        lo = np.einsum("vij,vj->vi", frame, w)
        z = np.maximum(lo[:, 2], 0)
        uv = lo[:, :2] / (1 + z)[:, None]
        rad = np.linalg.norm(uv, axis=1, keepdims=True)
        uv = np.where(rad > 1, uv / np.maximum(rad, 1e-300), uv)
        xy = np.clip((uv + 1) * mm / 2 - 0.5, 0, mm - 1)  # texel coordinates (column x = s, row y = t)
        i0 = np.minimum(np.floor(xy).astype(int), mm - 2)
        f = xy - i0
        gk = sum(
            table[:, i0[:, 1] + dy, i0[:, 0] + dx] * (f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1])
            for dx in (0, 1) for dy in (0, 1)
        ).T  # (V, K)  # fmt: skip
        ref = np.asarray(b.diffuse) * y[:, 0] + np.asarray(b.specular) * np.einsum("vk,vkc->vc", gk, y[:, 1:])
        np.testing.assert_allclose(np.array(got).reshape(-1, 3), ref, rtol=1e-5, atol=1e-6)


PAGE = """
  await page.goto(cfg.url);
  await ready(page);
  res.error = await page.evaluate(() => window.prtkitError);
  res.views = [];
  if (!res.error) {
    for (const [name, yaw, pitch, rot] of cfg.views) {
      await page.evaluate(async ([yaw, pitch, rot]) => {
        await window.prtkit.setCamera(yaw, pitch);
        await window.prtkit.setLightRotation(...rot);
        await window.prtkit.frame();
      }, [yaw, pitch, rot]);
      if (name === cfg.shot) await page.locator("canvas").screenshot({ path: join(cfg.out, "shot.png") });
      res.views.push({ name, state: await page.evaluate(() => window.prtkit.state()),
                       radiance: await page.evaluate(() => window.prtkit.radiance()) });
    }
    res.readout = await page.evaluate(() => document.getElementById("fps").textContent);
  }
"""


@needs_browser
def test_viewer_wavelet_glossy_in_browser(tmp_path):
    bake = _scene_bake(tmp_path / "scene.npz")
    shot = VIEWS[0]
    size = "256x256"
    render = children.start(
        PRTKIT + ["render", str(bake), "--light", str(HDRI), f"--camera={shot[1]},{shot[2]}",
                  f"--rotate-light={','.join(map(str, shot[3]))}", "--terms", str(TERMS), "--weighting", "area",
                  "--background", "0,0,0", "--size", size, "-q", "-o", str(tmp_path / "ref.png")],
        stderr=subprocess.PIPE,
    )  # fmt: skip
    with vs.ViewerServer(bake, HDRI, port=0).start() as server:
        url = server.page_url(size=size, camera=f"{shot[1]},{shot[2]}", rot=",".join(map(str, shot[3])), terms=TERMS,
                              ui=0, loop=0, bg="0,0,0")  # fmt: skip
        cfg = {"url": url, "views": [list(v[:3]) + [list(v[3])] for v in VIEWS], "shot": shot[0]}
        res = run_page(PAGE, cfg, tmp_path, "wavelet_glossy", timeout=240)
    assert "ms/frame" in res["readout"] and "view" in res["readout"], res["readout"]
    b = load_any(bake)
    stats, radiances = {}, []
    for (name, _, _, rot), got in zip(VIEWS, res["views"], strict=True):
        st = got["state"]
        assert st["basis"] == "wavelet_glossy" and st["terms"] == TERMS and st["rot"] == list(rot), st
        assert np.allclose(st["eye"], st["camera"]), st  # shaded toward the eye of the frame drawn
        ref = _relight(bake, st["eye"], rot, tmp_path / f"{name}.npz")
        page = np.array(got["radiance"]).reshape(b.n_vertices, 3)
        err = np.abs(page - ref).max() / np.abs(ref).max()
        stats[name] = float(err)
        assert err < 1e-4, f"{name}: page vs prtkit relight --view, max error {err:.2e} of the largest radiance"
        radiances.append(ref)
    # The eye moves the highlight (the same light from two eyes), and the light turns it: both references differ
    # well beyond the tolerance, so a page that ignored the view (or the light) fails above.
    for i, j in ((0, 1), (1, 2)):
        change = np.abs(radiances[i] - radiances[j]).max() / np.abs(radiances[i]).max()
        assert change > 0.05, (VIEWS[i][0], VIEWS[j][0], change)
    assert render.wait(timeout=120) == 0, render.stderr.read().decode() if render.stderr else ""
    a, ref_png = read_png(tmp_path / "shot.png"), read_png(tmp_path / "ref.png")
    d = np.abs(a - ref_png).max(axis=2)
    mean, p99 = float(d.mean()), float(np.percentile(d, 99))
    print(f"\nglossy wavelet viewer vs prtkit relight --view (max rel. error): {stats}; screenshot vs prtkit render "
          f"(8-bit mean, p99): {mean:.2f}, {p99:.1f}; page: {res['readout']}")  # fmt: skip
    assert ref_png.mean() > 5, "the reference is black"
    assert mean < MEAN_TOL and p99 < P99_TOL, f"screenshot vs prtkit render: mean {mean:.2f}, p99 {p99:.1f}"
