"""The viewer's wavelet shadow fields (issue 28) against prtkit's Python, per frame, on one plate over a floor.

``prtkit animate --shadows fields --basis wavelet -o OUT.glb`` of a 1.2 x 0.06 x 1.2 plate turning over a floor of
4096 receivers (``quick``: 1024), N 16, the default field (12 x 13 x 24 samples, 128 terms), 200 light terms, a sun
map; the page in headless Chromium (as tests/browser.py launches it: SwiftShader, the GPU emulated on the CPU, so
its GPU ms are an upper bound of a real GPU's and a lower bound of nothing) re-shades ``PAGE_FRAMES`` light rotations
and reports its stages (window.prtkit.state().stages: the worker's light cube and plan, the GPU passes with the
upload and the read-back); in the same run the Python frame (``shade_frame_wavelet``, numba, the machine's threads).
Then the same with a lamp added (``lamp``: an emissive 0.12 ball moving above the plate, its wavelet source field
looked up per receiver on the GPU beside the plate's field; Python adds ``shade_frame_wavelet_sources``).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
VIEWER = ROOT / "viewer"
CHROMIUM = Path("/usr/bin/chromium")
PAGE_FRAMES = 4

PAGE = """
import { readFileSync, writeFileSync, mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";
const cfg = JSON.parse(readFileSync(process.argv[2], "utf8"));
const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "prtkit-bench-")), {
  executablePath: cfg.chromium, headless: true, viewport: { width: 640, height: 480 },
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
});
const res = { stages: [] };
try {
  const page = await context.newPage();
  await page.goto(cfg.url);
  await page.waitForFunction(() => window.prtkitReady || window.prtkitError, null, { timeout: 600000 });
  res.error = await page.evaluate(() => window.prtkitError ?? null);
  for (let k = 0; k < cfg.frames && !res.error; k++) {
    await page.evaluate((k) => window.prtkit.setLightRotation(10 * k, 10, 0), k);
    res.stages.push(await page.evaluate(() => ({ ...window.prtkit.state().stages, worker: window.prtkit.state().shadeMs })));
  }
} finally {
  await context.close();
}
writeFileSync(cfg.out, JSON.stringify(res));
"""


def _emissive(glb: bytes, mesh: int, strength: float) -> bytes:
    """``glb`` with mesh ``mesh``'s material emitting (1, 0.9, 0.7) x ``strength`` (KHR_materials_emissive_strength)."""
    import pygltflib

    g = pygltflib.GLTF2.load_from_bytes(glb)
    m = g.materials[g.meshes[mesh].primitives[0].material]
    m.emissiveFactor = [1.0, 0.9, 0.7]
    m.extensions = {"KHR_materials_emissive_strength": {"emissiveStrength": strength}}
    g.extensionsUsed = [*(g.extensionsUsed or []), "KHR_materials_emissive_strength"]
    return b"".join(g.save_to_bytes())


def run(quick: bool = False) -> dict:
    out = _measure(quick, lamp=False)
    out["lamp"] = _measure(quick, lamp=True)
    return out


def _measure(quick: bool, lamp: bool) -> dict:
    import trimesh

    from prtkit.geometry import finish_mesh
    from prtkit.io.gltf_scene import NodeSpec, scene_glb
    from prtkit.io.images import write_image
    from prtkit.kinds.dynamic.scene import prepare_scene
    from prtkit.kinds.dynamic.wavelet_fields import (
        default_options,
        light_cube,
        prepare_wavelet_fields,
        shade_frame_wavelet,
    )
    from prtkit.kinds.dynamic.wavelet_sources import prepare_wavelet_sources, shade_frame_wavelet_sources
    from prtkit.transfer import BakeOptions

    cells = 31 if quick else 63
    d = Path(tempfile.mkdtemp(prefix="bench-wfields-"))
    e = np.linspace(-1.5, 1.5, cells + 1)
    x, z = np.meshgrid(e, e, indexing="xy")
    pos = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    i = np.arange(cells)[:, None] * (cells + 1) + np.arange(cells)[None, :]
    faces = np.concatenate(
        [np.stack([i, i + cells + 1, i + 1], -1), np.stack([i + 1, i + cells + 1, i + cells + 2], -1)]
    )
    floor = finish_mesh("floor", pos, faces.reshape(-1, 3))
    b = trimesh.creation.box(extents=(1.2, 0.06, 1.2))
    q = [[0, 0, 0, 1], [math.sin(0.4), 0, 0, math.cos(0.4)]]
    specs = [
        NodeSpec("floor", floor.positions, floor.faces),
        NodeSpec("plate", np.asarray(b.vertices), np.asarray(b.faces), times=np.array([0.0, 1.0]),
                 translations=[[0.2, 0.55, -0.1], [-0.3, 0.7, 0.2]], rotations=q),
    ]  # fmt: skip
    if lamp:
        ball = trimesh.creation.icosphere(2, radius=0.12)
        specs.append(NodeSpec("lamp", np.asarray(ball.vertices), np.asarray(ball.faces), times=np.array([0.0, 1.0]),
                              translations=[[0.6, 1.5, 0.5], [0.3, 1.4, -0.4]]))  # fmt: skip
    glb = scene_glb(specs)
    (d / "scene.glb").write_bytes(_emissive(glb, 2, 20.0) if lamp else glb)
    h, w = 128, 256
    th, ph = np.meshgrid((np.arange(h) + 0.5) / h * np.pi, ((np.arange(w) + 0.5) / w - 0.5) * 2 * np.pi, indexing="ij")
    dirs = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], axis=-1)
    sun = np.array([0.35, 1.0, 0.2]) / np.linalg.norm([0.35, 1.0, 0.2])
    pix = np.full((h, w, 3), 0.2, np.float32)
    pix[dirs @ sun > math.cos(math.radians(6.0))] = 60.0
    write_image(d / "sun.exr", pix)
    t0 = time.perf_counter()
    cli = [sys.executable, "-m", "prtkit", "animate", str(d / "scene.glb"), "--shadows", "fields", "--basis", "wavelet",
           "--light", str(d / "sun.exr"), "-q", "-o", str(d / "view.glb")]  # fmt: skip
    subprocess.run(cli, check=True)
    prep_s = time.perf_counter() - t0
    ps = prepare_scene(d / "scene.glb", BakeOptions(mode="unshadowed", order=1), cache=False)
    ws = prepare_wavelet_fields(ps, default_options(16), cache=True)
    cube = light_cube(d / "sun.exr", 16)
    lamps = prepare_wavelet_sources(ps, default_options(16), cache=True) if lamp else None

    def frame(t):
        b, _ = shade_frame_wavelet(ps, ws, cube, t)
        return b if lamps is None else b + shade_frame_wavelet_sources(ps, ws, lamps, t)

    frame(0.0)  # numba compiles
    py = []
    for t in (0.0, 0.5, 1.0):
        t1 = time.perf_counter()
        frame(t)
        py.append(1000 * (time.perf_counter() - t1))
    out = {"receivers": int(ps.n_vertices), "cube": 16, "prepare_s": prep_s, "python_ms": float(np.median(py))}
    node = shutil.which("node")
    if node and CHROMIUM.is_file() and (VIEWER / "node_modules" / "playwright-core").is_dir():
        from prtkit.cli import viewer_server as vs

        script = VIEWER / "tests" / ".bench_wfields.mjs"
        script.write_text(PAGE)
        try:
            with vs.ViewerServer(d / "view.glb", d / "sun.exr", port=0).start() as srv:
                cfg = {"url": srv.page_url(size="256x256", ui=0, loop=0, time=0), "chromium": str(CHROMIUM),
                       "frames": PAGE_FRAMES, "out": str(d / "page.json")}  # fmt: skip
                (d / "cfg.json").write_text(json.dumps(cfg))
                subprocess.run([node, str(script), str(d / "cfg.json")], cwd=VIEWER, check=True, timeout=3000)
        finally:
            script.unlink(missing_ok=True)
        page = json.loads((d / "page.json").read_text())
        if page.get("error"):
            raise RuntimeError(f"the page failed: {page['error']}")
        st = page["stages"][1:] or page["stages"]  # the first shades a new cube
        for key in ("cube", "plan", "gpu", "worker"):
            out[f"page_{key}_ms"] = float(np.median([s[key] for s in st]))
        out["page_frame_ms"] = out["page_worker_ms"] + out["page_gpu_ms"]
    print(
        f"wavelet fields, {out['receivers']} receivers, N 16, one plate{' and a lamp' if lamp else ''}: Python {out['python_ms']:.0f} ms/frame; page "
        + (
            f"{out['page_frame_ms']:.0f} ms/frame (worker: light cube {out['page_cube_ms']:.1f} + plan "
            f"{out['page_plan_ms']:.1f}; GPU passes {out['page_gpu_ms']:.0f} on SwiftShader)"
            if "page_frame_ms" in out
            else "not run (no Chromium)"
        )
    )
    shutil.rmtree(d, ignore_errors=True)
    return out
