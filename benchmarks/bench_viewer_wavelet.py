"""The viewer's wavelet relight (issue 30) against prtkit's Python kernel, on the bunny at N = 32, K = 200.

Runs the worker's chain (viewer/src/kinds/wavelet/wavelet_fast.js ``waveletRelighter``: the map
resampled on the cube at a new light rotation every frame, Haar, top K, the product; the resampling and
the product in WebAssembly SIMD and, side by side, both in JavaScript; beside them the straightforward
resampling of wavelet.js, ``environmentCube``, with Math.atan2 / Math.acos) in node on a shadowed 8-bit bunny bake, and reports ms per stage (best of
the frames, wall clock), the whole frame's CPU time (the mean over the frames; robust to a loaded machine) and the Hz they give;
also a frame where only K changes (the light's coefficients reused).  In the same run: the Python
product (``relight_wavelet``, numba, all threads and one thread's CPU time) for the same K, and the
Python light (``project_wavelet`` at a rotation, then ``terms``).  Where /usr/bin/chromium and the built
viewer are there, also the page itself in headless Chromium (SwiftShader, as tests/browser.py launches it)
on the same bake: the median of its own per-relight counter (``prtkit.state().relightMs``, the worker's
wall time, split by stage as on screen) over ``PAGE_FRAMES`` rotations of the light.  The bake is cached
in ``out/bench/`` (it takes minutes); ``run(quick=True)`` uses N = 8.
"""

from __future__ import annotations

import json
import os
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
CHROMIUM = Path("/usr/bin/chromium")
K = 200
#: Light rotations the page relights for its median (one relight each, a new rotation every time).
PAGE_FRAMES = 30

NODE_BENCH = """
import { readFileSync, writeFileSync } from "node:fs";
import { cubeSampler, defaultSupersample, environmentCube, readWaveletGlb } from "../src/kinds/wavelet/wavelet.js";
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
  out[r.wasm ? "wasm" : "js"] = { ...best, kOnlyMs: kOnly, setupMs, wasmCube: r.wasmCube };
}
// The straightforward resampling (wavelet.js environmentCube: Math.atan2, Math.acos, float32 directions).
const sp = cubeSampler(bake.size, defaultSupersample(+h, bake.size));
let plainBest = 1e9, plainCpu = 0;
for (let i = 0; i <= +frames; i++) {
  const c = process.cpuUsage(), t = performance.now();
  environmentCube(rgba, +w, +h, eulerYXZ(7 * i, 20, 0), sp);
  const dt = performance.now() - t, d = process.cpuUsage(c);
  if (i > 0) { plainBest = Math.min(plainBest, dt); plainCpu += (d.user + d.system) / 1000 / +frames; }
}
out.plainCube = { ms: plainBest, cpuMs: plainCpu };
writeFileSync(outf, JSON.stringify(out));
"""


PAGE_BENCH = """
import { readFileSync, mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";
const [chromiumPath, url, frames] = process.argv.slice(2);
const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "prtkit-bench-")), {
  executablePath: chromiumPath, headless: true, viewport: { width: 640, height: 480 }, deviceScaleFactor: 1,
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update"],
});
try {
  const page = await context.newPage();
  await page.goto(url);
  await page.waitForFunction(() => window.prtkitReady || window.prtkitError, null, { timeout: 120000 });
  const error = await page.evaluate(() => window.prtkitError);
  if (error) throw new Error(String(error));
  const out = await page.evaluate(async (n) => {
    const rows = [];
    for (let i = 0; i <= n; i++) {
      await window.prtkit.setLightRotation(7 * i + 3, 20, 0);
      const s = window.prtkit.state();
      rows.push({ ms: s.relightMs, ...s.relightStages });
    }
    return rows;
  }, +frames);
  console.log(JSON.stringify(out.slice(1))); // the first: the JIT's first pass
} finally {
  await context.close();
}
"""


def _page(glb: Path, hdri: Path, frames: int) -> dict | None:
    """Median ms of the page's own relight counter (and per stage) in headless Chromium, or None without one."""
    from prtkit.cli.viewer_server import ViewerServer

    dist = ROOT / "src" / "prtkit" / "data" / "viewer" / "index.html"
    if not CHROMIUM.exists() or not dist.is_file() or not (VIEWER / "node_modules" / "playwright-core").is_dir():
        return None
    script = VIEWER / "tests" / ".bench_viewer_wavelet_page_tmp.mjs"
    with ViewerServer(glb, hdri, port=0).start() as server:
        url = server.page_url(size="320x240", camera="30,15", rot="3,20,0", terms=K, ui=0, loop=0)
        try:
            script.write_text(PAGE_BENCH)
            args = [shutil.which("node") or "node", str(script), str(CHROMIUM), url, str(frames)]
            r = subprocess.run(args, capture_output=True, text=True, cwd=VIEWER, timeout=900)
        finally:
            script.unlink(missing_ok=True)
    if r.returncode != 0:
        raise RuntimeError(f"chromium benchmark failed: {r.stderr[-2000:]}")
    rows = json.loads(r.stdout.strip().splitlines()[-1])
    med = {key: float(np.median([row[key] for row in rows])) for key in ("ms", "cube", "select", "product")}
    last = rows[-1]
    return {
        **med,
        "frames": len(rows),
        "wasm": bool(last.get("wasm")),
        "wasm_cube": bool(last.get("wasmCube")),
        "hz": 1e3 / med["ms"],
    }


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

    load = os.getloadavg()
    out: dict = {"vertices": js["vertices"], "cube_size": size, "nnz": js["nnz"], "terms": K, "load": load}
    print(
        f"  bunny {js['vertices']} vertices, N = {size}, {js['nnz']} stored entries, K = {K} (best of the frames, ms); "
        f"load average {load[0]:.1f}"
    )
    for kind in ("wasm", "js"):
        if kind not in js:
            continue
        s = js[kind]
        hz, hz_cpu = 1e3 / s["ms"], 1e3 / s["cpuMs"]
        out[f"viewer {kind}"] = {**s, "hz": hz, "hz_cpu": hz_cpu}
        print(
            f"  viewer ({kind}): frame {s['ms']:6.2f} ({hz:5.1f} Hz; CPU {s['cpuMs']:6.2f} = {hz_cpu:5.1f} Hz): "
            f"cube {s['resampleMs']:5.2f}{' wasm' if s['wasmCube'] else ''}, Haar {s['haarMs']:5.2f}, top K {s['topMs']:5.2f}, product {s['productMs']:6.2f}; "
            f"K change only {s['kOnlyMs']:5.2f}; setup {s['setupMs']:.0f}",
            flush=True,
        )
    plain = js["plainCube"]
    out["plain cube"] = plain
    print(
        f"  the straightforward cube (wavelet.js environmentCube, Math.atan2 / Math.acos): {plain['ms']:5.2f} "
        f"(CPU {plain['cpuMs']:5.2f})",
        flush=True,
    )
    page = _page(glb, hdri, 5 if quick else PAGE_FRAMES)
    if page is None:
        print("  chromium: skipped (needs /usr/bin/chromium, the built viewer and playwright-core)")
    else:
        out["chromium"] = page
        print(
            f"  chromium (the page's counter, median of {page['frames']} rotations, wall): frame {page['ms']:6.2f} "
            f"({page['hz']:5.1f} Hz): cube {page['cube']:5.2f}{' wasm' if page['wasm_cube'] else ''}, Haar + top K {page['select']:5.2f}, "
            f"product {page['product']:6.2f}{' wasm' if page['wasm'] else ''}",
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
        out["ratio cube plain over wasm"] = plain["ms"] / js["wasm"]["resampleMs"]
        out["ratio cube plain over js"] = plain["ms"] / js["js"]["resampleMs"]
    return out


if __name__ == "__main__":
    run()
