"""The viewer's rasterised self-shadow of a skinned LDPRT animation (issue 28; docs/viewer.md "LDPRT bakes",
docs/ldprt.md "Animated self-shadow by rasterisation").

The two-bone arm of tests/kinds/test_animate_raster.py (a closed capsule whose elbow turns 90 degrees), fitted
as a skinned LDPRT .glb with a max distance, is played in headless Chromium (SwiftShader) with
``?selfShadow=rasterize``: the page skins each pose, rasterises the triangles within the bake's max distance
into each vertex's hemisphere on the GPU (WebGL2) and shades it.  References, independent of the page:

* its per-vertex radiance at two bent poses against ``prtkit animate ... --self-shadow rasterize -o OUT.npz``
  at the same times (the CPU rasteriser, numba), within a stated rms and p99;
* the same radiance against ``--self-shadow lobes`` (what the page drew before): the two differ by far more
  than the page's error, so a page that silently kept the lobes fails;
* the page's pictures in both modes against ``prtkit render --time T`` with and without
  ``--self-shadow rasterize`` (Mesa), so what is drawn is the rasterised radiance too.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import children
from browser import needs_browser, read_png, run_page
from hostile import assert_refused, run_prtkit
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.kinds.ldprt.model import fit_ldprt
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "kinds"))  # the arm's builder, shared with the CPU test
from test_animate_raster import LIGHT_DIR, ORDER, two_bone_arm  # noqa: E402

PRTKIT = [sys.executable, "-m", "prtkit"]
#: Poses whose radiance is compared: the elbow at 45 and 81 degrees (frames 5 and 9 of prtkit animate --frames 10
#: --fps 10).  At exactly 90 degrees the inner faces of the two bones meet at right angles, edge-on to the
#: vertices along the crease, and float32 against float64 flips whole triangles there (measured: rms 2.5e-3,
#: p99 5e-3, max 5.7e-2 at the crease vertex): that pose is checked by the pictures (SHOT_TIME).
TIMES = [0.5, 0.9]
FRAMES = [5, 9]
#: The pictures: the loop's end (1 s, 90 degrees), its last key as prtkit render --time poses it (not wrapped
#: to the first by the looping animation).
SHOT_TIME = 1.0
#: Max distance of the bake, so the page's radius rule (the bake's max_distance) is the CPU's.
MAX_DISTANCE = 0.8
#: Page vs CPU rasteriser, relative to the reference's rms (p99 of the per-vertex worst channel): float32 against
#: float64 (skinning, the planes' quantisation bins, the cell sums) may flip a cell at a triangle's edge, about
#: 3e-3 of a vertex's radiance each.  Measured: rms 2.4e-6, p99 3.2e-6 (no flipped cell; the 5808-vertex tube
#: of benchmarks/bench_viewer_ldprt_raster.py: rms 1.1e-4, p99 5e-6).
RMS_TOL, P99_TOL = 1e-3, 5e-3
#: The lobes differ from the rasterised radiance at the bent poses by at least this many times the page's error.
LOBES_FACTOR = 10.0


#: Screenshots (8-bit display values over the object, drawn on black) against prtkit render --time T: the
#: tolerances of tests/viewer/test_viewer_ldprt.py; the other mode's render must be this many times farther.
MEAN_TOL, P99_TOL_8BIT, SHOT_FACTOR = 1.0, 20.0, 3.0
#: The second file: an albedo override, so the lobes carry it and the page reads it back by the rule of
#: raster_shadow.bake_albedo (the rest lobes' DC over the rasterised rest pose's, clipped to [0, 1]).
ALBEDO = 0.6
#: ?rasterRadius=R against prtkit animate --raster-radius R (the bake's max distance overridden).
RADIUS = 0.4


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    t = tmp_path_factory.mktemp("ldprt_raster_view")
    pos, faces, skin = two_bone_arm()
    rest = finish_mesh("arm", pos, faces)
    opts = BakeOptions(mode="shadowed", order=ORDER, rays=256, max_distance=MAX_DISTANCE)
    save_bake(t / "arm.glb", fit_ldprt(bake_mesh(rest, opts), 3, iterations=6), skin=skin)
    save_bake(t / "rgb.glb", fit_ldprt(bake_mesh(rest, opts, albedo=ALBEDO), 2, iterations=4), skin=skin)
    save_light(t / "l.json", directional(LIGHT_DIR, 1.0, order=ORDER))
    return t


def _animate(t, glb: str, mode: str, *flags: str):
    out = t / f"{glb}_{mode}{len(flags)}.npz"
    r = subprocess.run(
        PRTKIT + ["animate", str(t / f"{glb}.glb"), "--light", str(t / "l.json"), "--self-shadow", mode,
                  "--frames", "10", "--fps", "10", *flags, "-q", "-o", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    with np.load(out) as z:
        assert np.allclose(z["times"][FRAMES], TIMES)
        return z["radiance"][FRAMES].astype(np.float64)


def _albedo_reference(t):
    """The CPU rasteriser (numba) on the posed frames, with the albedo the bake's lobes carry: their rest DC
    over the rasterised rest pose's DC (raster_shadow.bake_albedo's rule, written out here; the test also
    asserts that prtkit animate gives the same)."""
    from prtkit.kinds.ldprt.animate_raster import skin_frames
    from prtkit.kinds.ldprt.model import ldprt_as_bake
    from prtkit.kinds.ldprt.skin import load_animated_ldprt
    from prtkit.lights import load_light
    from prtkit.relight.self_shadow import self_shadow_frames
    from prtkit.transfer.hemi_raster import raster_transfer

    anim = load_animated_ldprt(t / "rgb.glb")
    b = anim.bake
    rest = ldprt_as_bake(b).transfer[:, :, 0].astype(np.float64)
    dc = raster_transfer(b.positions, b.normals, b.faces, 1, radius=MAX_DISTANCE)[:, :, 0].astype(np.float64)
    albedo = np.clip(rest / np.maximum(dc, 1e-6), 0.0, 1.0)
    p, n, _ = skin_frames(anim, TIMES[-1:])
    light = load_light(t / "l.json")
    return self_shadow_frames(p, n, b.faces, light, radius=MAX_DISTANCE, albedo=albedo).astype(np.float64)


def _render(t, mode: str, time: float):
    out = t / f"ref_{mode}.png"
    r = subprocess.run(
        PRTKIT + ["render", str(t / "arm.glb"), "--light", str(t / "l.json"), "--self-shadow", mode,
                  "--time", str(time), "--camera=30,15", "--background", "0,0,0", "--size", "192x192", "-q",
                  "-o", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return read_png(out)


PAGE = """
  res.pages = [];
  for (const pg of cfg.pages) {
    await page.goto(pg.url);
    await ready(page);
    res.error = await page.evaluate(() => window.prtkitError);
    if (res.error) break;
    const out = { radiance: [] };
    for (const t of pg.times) {
      await page.evaluate((t) => window.prtkit.setTime(t), t);
      out.radiance.push(await page.evaluate(() => window.prtkit.radiance()));
    }
    out.state = await page.evaluate(() => window.prtkit.state());
    if (pg.shot !== null) {
      await page.evaluate((t) => window.prtkit.setTime(t), pg.shot);
      await page.locator("canvas").screenshot({ path: join(cfg.out, "raster.png") });
      out.timing = await page.evaluate(() => window.prtkit.rasterTiming(2));
      await page.keyboard.press("l");  // the toggle: back to the lobes
      await page.evaluate(() => window.prtkit.frame());
      out.lobes = await page.evaluate(() => window.prtkit.state());
      out.lobesRadiance = await page.evaluate(() => window.prtkit.radiance());
      await page.locator("canvas").screenshot({ path: join(cfg.out, "lobes.png") });
    }
    res.pages.push(out);
  }
"""


def _errors(got, ref):
    scale = np.sqrt(np.mean(ref**2))
    err = np.abs(got - ref).max(axis=1)
    return np.sqrt(np.mean((got - ref) ** 2)) / scale, float(np.percentile(err, 99)) / scale, float(err.max()) / scale


def _shot(a, b):
    d = np.abs(a - b).max(axis=2)
    obj = (a.max(axis=2) > 0) | (b.max(axis=2) > 0)
    return float(d[obj].mean()), float(np.percentile(d[obj], 99))


@needs_browser
def test_page_rasterises_like_prtkit_animate(arm):
    t = arm
    ref = {"arm": _animate(t, "arm", "rasterize"), "rgb": _albedo_reference(t)}
    by_cli = _animate(t, "rgb", "rasterize")[-1:]  # the CLI on the albedo file (its bake_albedo (V, 1) by (V, 1))
    assert np.allclose(by_cli, ref["rgb"], rtol=1e-5, atol=1e-7)
    ref["radius"] = _animate(t, "arm", "rasterize", "--raster-radius", str(RADIUS))
    lobes = _animate(t, "arm", "lobes")
    shots = {m: _render(t, m, SHOT_TIME) for m in ("rasterize", "lobes")}
    with vs.ViewerServer(t / "arm.glb", t / "l.json", port=0).start() as srv, \
            vs.ViewerServer(t / "rgb.glb", t / "l.json", port=0).start() as rgb:  # fmt: skip
        view = dict(size="192x192", camera="30,15", ui=0, loop=0, bg="0,0,0", selfShadow="rasterize")
        pages = [
            {"url": srv.page_url(time=0, **view), "times": TIMES, "shot": SHOT_TIME},
            {"url": rgb.page_url(time=TIMES[-1], **view), "times": TIMES[-1:], "shot": None},
            {"url": srv.page_url(time=TIMES[-1], rasterRadius=RADIUS, **view), "times": TIMES[-1:], "shot": None},
        ]
        res = run_page(PAGE, {"pages": pages}, t, "ldprt_raster", timeout=150)
    page, page_rgb, page_radius = res["pages"]
    st = page["state"]
    assert st["selfShadow"] == "rasterize" and st["set"] == "rasterize" and st["rasterRadius"] == MAX_DISTANCE, st
    assert st["rasterPairs"] > 1000 and page_rgb["state"]["rasterRadius"] == MAX_DISTANCE, (st, page_rgb["state"])
    assert page["lobes"]["selfShadow"] == "lobes" and page["lobesRadiance"] == [], page["lobes"]
    print(f"\npage raster update (SwiftShader, ms, {page['timing']['pairs']} pairs):", page["timing"]["ms"])
    for f, when in enumerate(TIMES):
        got = np.asarray(page["radiance"][f], np.float64).reshape(-1, 3)
        assert got.shape == ref["arm"][f].shape
        rms, p99, worst = _errors(got, ref["arm"][f])
        lobe_rms = _errors(got, lobes[f])[0]
        print(f"t={when}: page vs CPU raster rms {rms:.1e}, p99 {p99:.1e}, max {worst:.1e}; lobes {lobe_rms:.3f}")
        assert rms < RMS_TOL and p99 < P99_TOL, (when, rms, p99)
        assert lobe_rms > LOBES_FACTOR * RMS_TOL, (when, lobe_rms, rms)  # the page is far from the lobes
    got = np.asarray(page_rgb["radiance"][0], np.float64).reshape(-1, 3)
    rms, p99, worst = _errors(got, ref["rgb"][-1])
    print(f"albedo {ALBEDO}, t={TIMES[-1]}: page vs CPU raster rms {rms:.1e}, p99 {p99:.1e}")
    assert rms < RMS_TOL and p99 < P99_TOL, (rms, p99)
    assert page_radius["state"]["rasterRadius"] == RADIUS and page_radius["state"]["rasterPairs"] < st["rasterPairs"]
    got_r = np.asarray(page_radius["radiance"][0], np.float64).reshape(-1, 3)
    rms_r, p99_r, _ = _errors(got_r, ref["radius"][-1])
    print(f"rasterRadius={RADIUS}, t={TIMES[-1]}: page vs CPU raster rms {rms_r:.1e}, p99 {p99_r:.1e}; "
          f"vs radius {MAX_DISTANCE} {_errors(got_r, ref['arm'][-1])[0]:.1e}")  # fmt: skip
    assert rms_r < RMS_TOL and p99_r < P99_TOL and _errors(got_r, ref["arm"][-1])[0] > 10 * RMS_TOL
    plain = np.asarray(page["radiance"][-1], np.float64).reshape(-1, 3)[:, 0]  # the same pose at albedo 1
    lit = np.abs(plain) > 0.05
    assert abs(np.median(got[lit, 0] / plain[lit]) - ALBEDO) < 0.03  # the albedo is applied, not 1
    # What is drawn: the page's pictures against prtkit render of the same pose in each mode (Mesa).
    raster, lobe_shot = read_png(t / "raster.png"), read_png(t / "lobes.png")
    same, other = _shot(raster, shots["rasterize"]), _shot(raster, shots["lobes"])
    same_l, other_l = _shot(lobe_shot, shots["lobes"]), _shot(lobe_shot, shots["rasterize"])
    print(f"screenshots (8-bit mean, p99 over the object): raster page vs render raster {same}, vs render lobes "
          f"{other}; lobes page vs render lobes {same_l}, vs render raster {other_l}")  # fmt: skip
    for ok, far in ((same, other), (same_l, other_l)):
        assert ok[0] < MEAN_TOL and ok[1] < P99_TOL_8BIT and far[0] > SHOT_FACTOR * ok[0], (ok, far)


def test_view_flags_reach_the_page(arm, tmp_path):
    t = arm
    glb = str(t / "arm.glb")
    flags = ["--self-shadow", "rasterize", "--raster-radius", "0.5", "--no-open", "-q", "--port", "0"]
    p = children.start(PRTKIT + ["view", glb, *flags], stdout=subprocess.PIPE, text=True)
    try:
        url = p.stdout.readline().strip()
    finally:
        p.terminate()
        p.wait(timeout=60)
    assert url.endswith("&selfShadow=rasterize&rasterRadius=0.5"), url
    r = run_prtkit(["view", glb, "--raster-radius", "0.5", "--no-open", "--port", "0"])
    assert_refused(r, message="--raster-radius applies to --self-shadow rasterize")
    sh = tmp_path / "sh.npz"
    save_bake(sh, bake_mesh(finish_mesh("arm", *two_bone_arm()[:2]), BakeOptions(mode="unshadowed", order=ORDER)))
    r = run_prtkit(["view", str(sh), "--self-shadow", "rasterize", "--no-open", "--port", "0"])
    assert_refused(r, message="--self-shadow applies to LDPRT bakes only")
