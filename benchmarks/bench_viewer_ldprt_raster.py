"""The viewer's rasterised self-shadow (issue 28): milliseconds per pose in headless Chromium against the CPU
rasteriser of ``prtkit animate --self-shadow rasterize`` (numba), side by side in one run, and the page's error
against it.

Meshes: the two-bone arm of tests/kinds/test_animate_raster.py (594 vertices, max distance 0.8) and the
bending tube of bench_hemi_raster's animation part (121 x 48 = 5808 vertices, R = 0.15; quick: 41 x 24).
The page runs on SwiftShader here (a CPU WebGL2), so its times are only an upper bound of what a GPU takes.
Each page time is one update (skin, pairs, setup, raster, reduce, shade) waited for by a read-back.
``stages`` splits one of them and counts the raster pass's fragments (the cells of the pairs' boxes).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "kinds")]

PAGE = """
  res.pages = [];
  for (const pg of cfg.pages) {
    await page.goto(pg.url);
    await ready(page);
    res.error = await page.evaluate(() => window.prtkitError);
    if (res.error) break;
    await page.evaluate((t) => window.prtkit.setTime(t), pg.time);
    const radiance = await page.evaluate(() => window.prtkit.radiance());
    const timing = await page.evaluate(() => window.prtkit.rasterTiming(3));
    res.pages.push({ radiance, timing, state: await page.evaluate(() => window.prtkit.state()) });
  }
"""


def _glb(d: Path, name: str, pos, faces, skin, max_distance: float, order: int = 3):
    from prtkit.geometry import finish_mesh
    from prtkit.kinds.ldprt.model import fit_ldprt
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions

    opts = BakeOptions(mode="shadowed", order=order, rays=64, max_distance=max_distance, quiet=True)
    sh = bake_mesh(finish_mesh(name, pos, faces), opts)
    save_bake(d / f"{name}.glb", fit_ldprt(sh, 2, iterations=2), skin=skin)
    return d / f"{name}.glb"


def run(quick: bool = False) -> dict:
    from prtkit.resources import viewer_dist

    try:
        viewer_dist()
    except Exception as exc:  # no built viewer: nothing to measure
        return {"skipped": str(exc).splitlines()[0]}
    if not Path("/usr/bin/chromium").exists():
        return {"skipped": "needs /usr/bin/chromium"}
    from test_animate_raster import LIGHT_DIR, two_bone_arm

    from browser import run_page
    from prtkit.cli import viewer_server as vs
    from prtkit.kinds.ldprt.animate_raster import animate_ldprt
    from prtkit.kinds.ldprt.skin import load_animated_ldprt
    from prtkit.kinds.ldprt.skin_files import bending_tube
    from prtkit.lights import load_light
    from prtkit.lights.analytic import directional
    from prtkit.lights.io import save_light

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        save_light(d / "l.json", directional(LIGHT_DIR, 1.0, order=3))
        rings, around = (40, 24) if quick else (120, 48)
        cases = [("arm", *two_bone_arm(), 0.8, 0.9), ("tube", *bending_tube(rings=rings, around=around), 0.15, 1.0)]
        for name, pos, faces, skin, r, when in cases:
            glb = _glb(d, name, pos, faces, skin, r)
            anim = load_animated_ldprt(glb)
            L = np.asarray(load_light(d / "l.json"))
            animate_ldprt(anim, L, [when])  # numba compiles outside the timing
            t0 = time.perf_counter()
            ref = animate_ldprt(anim, L, [when] * 3).radiance[0].astype(np.float64)
            cpu_ms = (time.perf_counter() - t0) / 3 * 1000
            with vs.ViewerServer(glb, d / "l.json", port=0).start() as srv:
                url = srv.page_url(size="256x256", ui=0, loop=0, time=when, selfShadow="rasterize")
                res = run_page(PAGE, {"pages": [{"url": url, "time": when}]}, d, f"bench_{name}", timeout=600)
            pg = res["pages"][0]
            got = np.asarray(pg["radiance"], np.float64).reshape(-1, 3)
            scale = np.sqrt(np.mean(ref**2))
            out[name] = {
                "vertices": anim.bake.n_vertices,
                "pairs": pg["timing"]["pairs"],
                "page_ms": pg["timing"]["ms"],
                "page_stages_ms": pg["timing"]["stages"],
                "cpu_ms": cpu_ms,
                "page_over_cpu": float(np.median(pg["timing"]["ms"])) / cpu_ms,
                "rel_rms": float(np.sqrt(np.mean((got - ref) ** 2)) / scale),
                "rel_p99": float(np.percentile(np.abs(got - ref).max(1), 99) / scale),
                "rel_max": float(np.abs(got - ref).max() / scale),
            }
            print(name, out[name])
    return out


if __name__ == "__main__":
    run(quick="--quick" in sys.argv)
