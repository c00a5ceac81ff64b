"""LDPRT in the viewer and in ``prtkit info`` (issue 15; docs/viewer.md "LDPRT bakes", docs/ldprt.md).

The browser test plays a skinned, animated LDPRT .glb (the bending bumpy tube of the demo) in headless
Chromium (SwiftShader, playwright-core): three.js's SkinnedMesh and AnimationMixer pose it, the shared
prt_ldprt.vert turns the lobes.  Its screenshots at fixed animation times are compared with
``prtkit render LDPRT.glb --time T`` (Mesa, the same GLSL fed by prtkit.runtimes.gl.ldprt_gl), with the
tolerances of tests/viewer/test_viewer.py; the frames at two times must differ (the animation moves).
``prtkit info`` is checked against the file read directly (pygltflib, numpy) and the fixture's numbers.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from browser import needs_browser, read_png, run_page
from hostile import assert_refused, run_prtkit
from prtkit.cli import viewer_server as vs
from prtkit.geometry import finish_mesh
from prtkit.kinds.ldprt.glb import save_ldprt_glb
from prtkit.kinds.ldprt.model import fit_ldprt, save_ldprt_npz
from prtkit.kinds.ldprt.skin_files import bending_tube
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.resources import hdri_dir
from prtkit.transfer import BakeOptions

HDRI = hdri_dir() / "venice_sunset_512.exr"
PRTKIT = [sys.executable, "-m", "prtkit"]
#: Screenshot vs prtkit render (8-bit display values, all pixels), as tests/viewer/test_viewer.py's tolerances.
MEAN_TOL, P99_TOL = 3.0, 20.0
#: And a tighter mean over the object for this small, smooth tube (few silhouette pixels): measured 0.2-0.3/255.
#: A lobe axis with its tangent and bitangent components swapped gives 1.3-2.8/255 (and p99 up to 24).
LDPRT_MEAN_TOL = 1.0
#: The shots: (name, animation time in seconds, light rotation).  The loop is 2 s; 1.0 s is the deepest bend,
#: 0.3 s lies between animation keys (the slerp of both sides).
SHOTS = [("t03", 0.3, (0, 0, 0)), ("t10", 1.0, (0, 0, 0)), ("t10rot", 1.0, (60, 20, 0))]
#: The same under a sun (an order-3 SH light JSON, drawn over black): harder light, so the lobes' directions
#: show more (a lobe axis with its tangent and bitangent swapped changes the radiance by ~5 %, ~1.5 % under the map).
SUN_SHOTS = [("sun_t05", 0.5, (0, 0, 0)), ("sun_t15rot", 1.5, (-70, 10, 0))]
LOBES, ORDER, JOINTS = 2, 3, 4


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    t = tmp_path_factory.mktemp("ldprt_view")
    pos, faces, skin = bending_tube(rings=20, around=16, n_joints=JOINTS)
    bake = bake_mesh(
        finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=ORDER, rays=64, max_distance=0.3)
    )
    ld = fit_ldprt(bake, LOBES, iterations=10)
    save_ldprt_glb(t / "tube.glb", ld, skin)
    save_ldprt_npz(t / "tube.npz", ld)
    save_bake(t / "sh.npz", bake)  # not LDPRT: --time has no pose to pick in it
    save_light(t / "l4.json", directional([0.5, 0.7, 0.5], 1.0, order=4))
    save_light(t / "sun.json", directional([0.6, 0.5, 0.6], 1.0, order=ORDER))
    return t, ld


def test_info_ldprt_glb_and_npz(tube):
    import pygltflib

    t, ld = tube
    r = run_prtkit(["info", str(t / "tube.glb"), "--json"])
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    g = pygltflib.GLTF2().load(str(t / "tube.glb"))
    v = g.accessors[g.meshes[0].primitives[0].attributes.POSITION].count
    assert d["basis"] == "ldprt" and d["vertices"] == v == 21 * 16
    assert (d["lobes"], d["order"], d["channels"]) == (LOBES, ORDER, ld.channels)
    assert d["joints"] == len(g.skins[0].joints) == JOINTS
    times = g.accessors[g.animations[0].samplers[0].input].max[0]
    assert d["animation_seconds"] == pytest.approx(times) and times == pytest.approx(2.0)
    assert d["fit_relative_rms"] == pytest.approx(ld.meta["fit"]["relative_rms"])
    assert 0 < d["fit_relative_rms"] < 0.2
    assert d["lobe_bytes"] == 4 * v * LOBES * (3 + ld.channels * ORDER)
    assert d["sh_bytes"] == 4 * v * ld.channels * ORDER**2
    assert d["file_bytes"] == (t / "tube.glb").stat().st_size
    r = run_prtkit(["info", str(t / "tube.npz")])
    assert r.returncode == 0, r.stderr
    assert "lobes: 2" in r.stdout and "none (.npz" in r.stdout and "fit_relative_rms" in r.stdout, r.stdout
    with np.load(t / "tube.npz") as z:
        assert z["ldprt_axes"].shape == (v, LOBES, 3)


def test_view_refuses_what_the_page_cannot_play(tube):
    t, _ = tube
    r = run_prtkit(["view", str(t / "tube.npz"), "--no-open", "--port", "0"])
    assert_refused(r, message="the viewer plays LDPRT bakes as .glb")
    r = run_prtkit(["view", str(t / "tube.glb"), "--light", str(t / "l4.json"), "--no-open", "--port", "0"])
    assert_refused(r, message="light has order 4 but the LDPRT bake has order 3")


PAGE = """
  res.states = {};
  for (const [i, pg] of cfg.pages.entries()) {
    await page.goto(pg.url);
    await ready(page);
    res.error = await page.evaluate(() => window.prtkitError);
    if (res.error) break;
    for (const [name, time, rot] of pg.shots) {
      await page.evaluate(async ([t, r]) => {
        await window.prtkit.setTime(t);
        await window.prtkit.setLightRotation(...r);
      }, [time, rot]);
      await page.locator("canvas").screenshot({ path: join(cfg.out, `${name}.png`) });
      res.states[name] = await page.evaluate(() => window.prtkit.state());
    }
    if (i > 0) continue;
    const drawn = await page.evaluate(() => window.prtkitFrame);
    await page.evaluate(() => window.prtkit.play(true));
    await page.waitForFunction((n) => window.prtkitFrame >= n + 3, drawn);  // frames drawn while playing
    res.playing = await page.evaluate(() => window.prtkit.state());
    res.readout = await page.evaluate(() => document.getElementById("fps").textContent);
  }
"""


@needs_browser
def test_viewer_plays_ldprt_like_prtkit_render(tube):
    t, _ = tube
    glb, size = t / "tube.glb", "256x256"
    jobs = [(HDRI, s) for s in SHOTS] + [(t / "sun.json", s) for s in SUN_SHOTS]
    renders = [
        subprocess.run(
            PRTKIT
            + [
                "render",
                str(glb),
                "--light",
                str(light),
                "--camera=30,15",
                "--time",
                str(time),
                f"--rotate-light={','.join(map(str, rot))}",
                "--background",
                "0,0,0",
                "--size",
                size,
                "-q",
                "-o",
                str(t / f"ref_{name}.png"),
            ],
            capture_output=True,
            text=True,
        )  # fmt: skip
        for light, (name, time, rot) in jobs
    ]
    assert all(p.returncode == 0 for p in renders), [p.stderr for p in renders]
    with vs.ViewerServer(glb, HDRI, port=0).start() as env, vs.ViewerServer(glb, t / "sun.json", port=0).start() as sun:
        pages = [
            {"url": srv.page_url(size=size, camera="30,15", time=0, ui=0, loop=0, bg="0,0,0"),
             "shots": [list(x) for x in sh]}
            for srv, sh in zip((env, sun), (SHOTS, SUN_SHOTS))
        ]  # fmt: skip
        res = run_page(PAGE, {"pages": pages}, t, "ldprt", timeout=180)
    st = res["states"]["t10rot"]
    assert st["basis"] == "ldprt" and st["lobes"] == LOBES and st["joints"] == JOINTS and st["time"] == 1.0
    assert st["duration"] == pytest.approx(2.0) and not st["playing"], st
    assert res["playing"]["playing"] and res["playing"]["time"] != 1.0, res["playing"]
    assert "ms" in res["readout"], res["readout"]
    stats = {}
    for name, _, _ in SHOTS + SUN_SHOTS:
        a, b = read_png(t / f"{name}.png"), read_png(t / f"ref_{name}.png")
        assert a.shape == b.shape, (a.shape, b.shape)
        d = np.abs(a - b).max(axis=2)
        obj = (a.max(axis=2) > 0) | (b.max(axis=2) > 0)  # drawn over black: the object's pixels in either
        stats[name] = (
            float(d[obj].mean()),
            float(np.percentile(d[obj], 99)),
            float(d[~obj].mean()),
            float(b[obj].mean()),
        )
    print(
        f"\nLDPRT viewer vs prtkit render (8-bit over the object: mean, p99; background mean; reference mean): {stats}"
    )
    for name, (mean, p99, bg, ref_mean) in stats.items():
        assert ref_mean > 20, f"{name}: the reference is dark"
        assert mean < LDPRT_MEAN_TOL and p99 < P99_TOL and bg < 1.0, f"{name}: {mean:.2f}, {p99:.1f} (in {t})"
    # The animation moves: the page's own frames at 0.3 s and 1.0 s differ in shape, not only in shading
    # (so the comparison above would catch a page that ignored the time).
    a, b = read_png(t / "t03.png"), read_png(t / "t10.png")
    moved = (a.max(axis=2) > 0) != (b.max(axis=2) > 0)
    assert np.abs(a - b).max(axis=2).mean() > 2 * MEAN_TOL and moved.mean() > 0.02, (moved.mean(), np.abs(a - b).mean())


def test_render_time_refusals(tube):
    t, _ = tube
    common = ["--light", str(t / "sun.json"), "--size", "32x32"]
    r = run_prtkit(["render", str(t / "tube.glb"), *common, "--animate", "--time", "1", "-o", str(t / "x.gif")])
    assert_refused(r, t, [t / "x.gif"], "--time picks the pose of a still")
    r = run_prtkit(["render", str(t / "tube.glb"), *common, "--time", "-1", "-o", str(t / "x.png")])
    assert_refused(r, t, [t / "x.png"], "--time")
    r = run_prtkit(["render", str(t / "sh.npz"), *common, "--time", "1", "-o", str(t / "x.png")])
    assert_refused(r, t, [t / "x.png"], "--time picks a pose of it")
