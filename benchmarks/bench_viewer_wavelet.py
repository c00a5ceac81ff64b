"""The viewer's wavelet relight (issue 30) against prtkit's Python kernel, on the bunny at N = 32, K = 200.

Runs the worker's chain (viewer/src/kinds/wavelet/wavelet_fast.js ``waveletRelighter``: the map
resampled on the cube at a new light rotation every frame, Haar, top K, the product in WebAssembly and,
side by side, in JavaScript) in node on a shadowed 8-bit bunny bake, and reports ms per stage (best of
the frames, wall clock), the whole frame's CPU time (the mean over the frames; robust to a loaded machine) and the Hz they give;
also a frame where only K changes (the light's coefficients reused).  In the same run: the Python
product (``relight_wavelet``, numba, all threads and one thread's CPU time) for the same K, and the
Python light (``project_wavelet`` at a rotation, then ``terms``).  The bake is cached in
``out/bench/`` (it takes minutes); ``run(quick=True)`` uses N = 8.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

ROOT = Path(__file__).resolve().parent.parent
VIEWER = ROOT / "viewer"
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
CACHE = ROOT / "out" / "bench"
K = 200

NODE_BENCH = """
import { readFileSync, writeFileSync } from "node:fs";
import { readWaveletGlb } from "../src/kinds/wavelet/wavelet.js";
import { waveletRelighter } from "../src/kinds/wavelet/wavelet_fast.js";
import { eulerYXZ } from "../src/math/sh_rotation.js";
const [glb, envf, w, h, k, frames, outf] = process.argv.slice(2);
const b = readFileSync(glb), e = readFileSync(envf);
const bake = readWaveletGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), "b.glb");
const rgba = new Float32Array(e.buffer.slice(e.byteOffset, e.byteOffset + e.byteLength));
const out = { vertices: bake.nVertices, size: bake.size, nnz: bake.rows.length };
for (const wasm of [true, false]) {
  let t = performance.now();
  const r = waveletRelighter(bake, { wasm });
  r.setEnvironment(rgba, +w, +h);
  const setupMs = performance.now() - t;
  const best = { ms: 1e9, resampleMs: 1e9, haarMs: 1e9, topMs: 1e9, productMs: 1e9 };
  let cpu = 0;
  for (let i = 0; i <= +frames; i++) {
    const c = process.cpuUsage();
    const f = r.frame(eulerYXZ(7 * i, 20, 0), +k, "area");
    const d = process.cpuUsage(c);
    if (i === 0) continue; // the JIT's first pass
    for (const key of ["ms", "resampleMs", "haarMs", "topMs", "productMs"]) best[key] = Math.min(best[key], f[key]);
    cpu += (d.user + d.system) / 1000;
  }
  best.cpuMs = cpu / +frames; // the mean: the process clock ticks too coarsely for a best-of
  let kOnly = 1e9;
  for (let i = 0; i < +frames; i++) kOnly = Math.min(kOnly, r.frame(eulerYXZ(0, 20, 0), +k - (i % 2), "area").ms);
  out[r.wasm ? "wasm" : "js"] = { ...best, kOnlyMs: kOnly, setupMs };
}
writeFileSync(outf, JSON.stringify(out));
"""


def _bake(size: int) -> Path:
    """The shadowed 8-bit bunny bake at cube size ``size`` as .glb (cached: the bake takes minutes)."""
    from prtkit.geometry import load_mesh
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.wavelet.build import bake_wavelet_mesh
    from prtkit.transfer import BakeOptions

    path = CACHE / f"viewer_wavelet_bunny_N{size}.glb"
    if not path.is_file():
        CACHE.mkdir(parents=True, exist_ok=True)
        b = bake_wavelet_mesh(load_mesh(BUNNY), BakeOptions(mode="shadowed", quiet=True), cube_size=size, bits=8)
        save_bake(path, b)
    return path


def _best(fn, repeats: int, clock=time.perf_counter) -> float:
    fn()
    best = np.inf
    for _ in range(repeats):
        t = clock()
        fn()
        best = min(best, clock() - t)
    return float(best)


def run(quick: bool = False) -> dict:
    from prtkit.kinds.registry import load_any_bake
    from prtkit.lights import load_environment
    from prtkit.lights.wavelet import project_wavelet
    from prtkit.relight.wavelet import relight_wavelet

    node = shutil.which("node")
    if node is None or not (VIEWER / "node_modules").is_dir():
        print("  skipped: needs node and viewer/node_modules (cd viewer && npm ci)")
        return {"skipped": "node or viewer/node_modules missing"}
    size = 8 if quick else 32
    glb = _bake(size)
    hdri = hdri_dir() / "venice_sunset_512.exr"
    env = load_environment(hdri)
    h, w = env.pixels.shape[:2]
    rgba = np.concatenate([env.pixels.astype(np.float32), np.ones((h, w, 1), np.float32)], axis=2)
    CACHE.mkdir(parents=True, exist_ok=True)
    envf, outf = CACHE / "viewer_wavelet_env.f32", CACHE / "viewer_wavelet_node.json"
    rgba.tofile(envf)
    script = VIEWER / "tests" / ".bench_viewer_wavelet_tmp.mjs"
    try:
        script.write_text(NODE_BENCH)
        args = [node, str(script), str(glb), str(envf), str(w), str(h), str(K), "5" if quick else "15", str(outf)]
        r = subprocess.run(args, capture_output=True, text=True, cwd=VIEWER, timeout=1800)
    finally:
        script.unlink(missing_ok=True)
    if r.returncode != 0:
        raise RuntimeError(f"node benchmark failed: {r.stderr[-2000:]}")
    js = json.loads(outf.read_text())

    bake = load_any_bake(glb)
    tr = bake.transfer
    _ = tr.relight_form  # built once per transfer, as the viewer builds its forms once per bake
    lk = project_wavelet(env, size, rotate=(7, 20, 0)).terms(K, "area")
    py_ms = 1e3 * _best(lambda: relight_wavelet(tr, lk, backend="numba"), 20)
    py_cpu1 = 1e3 * _best(lambda: relight_wavelet(tr, lk, backend="numba", threads=1), 10, time.thread_time)
    py_light = 1e3 * _best(lambda: project_wavelet(env, size, rotate=(14, 20, 0)).terms(K, "area"), 3)

    out: dict = {"vertices": js["vertices"], "cube_size": size, "nnz": js["nnz"], "terms": K}
    print(
        f"  bunny {js['vertices']} vertices, N = {size}, {js['nnz']} stored entries, K = {K} (best of the frames, ms)"
    )
    for kind in ("wasm", "js"):
        if kind not in js:
            continue
        s = js[kind]
        hz, hz_cpu = 1e3 / s["ms"], 1e3 / s["cpuMs"]
        out[f"viewer {kind}"] = {**s, "hz": hz, "hz_cpu": hz_cpu}
        print(
            f"  viewer ({kind} product): frame {s['ms']:6.2f} ({hz:5.1f} Hz; CPU {s['cpuMs']:6.2f} = {hz_cpu:5.1f} Hz): "
            f"cube {s['resampleMs']:5.2f}, Haar {s['haarMs']:5.2f}, top K {s['topMs']:5.2f}, product {s['productMs']:6.2f}; "
            f"K change only {s['kOnlyMs']:5.2f}; setup {s['setupMs']:.0f}",
            flush=True,
        )
    out["python"] = {"product_ms": py_ms, "product_cpu_1thread_ms": py_cpu1, "light_ms": py_light}
    print(
        f"  python: product (numba) {py_ms:6.2f} ms, one thread's CPU {py_cpu1:6.2f} ms; "
        f"light (project_wavelet + terms) {py_light:6.1f} ms",
        flush=True,
    )
    if "wasm" in js:
        out["ratio product wasm over python 1-thread CPU"] = js["wasm"]["productMs"] / py_cpu1
        out["ratio product js over wasm"] = js["js"]["productMs"] / js["wasm"]["productMs"]
    return out


if __name__ == "__main__":
    run()
