"""``prtkit animate LDPRT.glb --self-shadow rasterize`` and ``prtkit render LDPRT.glb --animate --self-shadow
rasterize`` end to end, on the demo tube (4 joints bending 100 degrees).

The animate tests run once cmd_animate.py takes ``--self-shadow`` (the wiring of cli/animate_ldprt.py); the
references are Embree shadowed bakes (4096 rays) of the posed tube, and for the render the GPU lobes of
prt_ldprt.vert in the rest pose, where lobes and rasterised shadows agree.
"""

from __future__ import annotations

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from prtkit.cli import main
from prtkit.geometry import Mesh, finish_mesh
from prtkit.io.images import read_image
from prtkit.kinds.ldprt.animate_raster import skin_frames
from prtkit.kinds.ldprt.model import fit_ldprt
from prtkit.kinds.ldprt.skin import load_animated_ldprt
from prtkit.kinds.ldprt.skin_files import bending_tube
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

LIGHT_DIR = [0.8, -0.3, 0.5]


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    t = tmp_path_factory.mktemp("tube")
    pos, faces, skin = bending_tube(rings=16, around=12, keys=9)
    sh = bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=3, rays=256))
    save_bake(t / "tube.glb", fit_ldprt(sh, 2, iterations=6), skin=skin)
    save_bake(t / "static.glb", fit_ldprt(sh, 1, iterations=0))
    save_bake(t / "sh.glb", sh)
    save_light(t / "l.json", directional(LIGHT_DIR, 1.0, order=3))
    return t


def _embree_radiance(t, positions, time):
    anim = load_animated_ldprt(t / "tube.glb")
    mesh = Mesh(positions.astype(np.float64), anim.bake.faces.astype(np.int64), skin_frames(anim, [time])[1][0])
    transfer = bake_mesh(mesh, BakeOptions(mode="shadowed", order=3, rays=4096)).transfer[:, 0].astype(np.float64)
    return transfer @ directional(LIGHT_DIR, 1.0, order=3)


def test_animate_rasterize_against_embree(tube):
    t = tube
    base = ["animate", t / "tube.glb", "--light", t / "l.json", "--frames", "3", "--fps", "1", "--quiet"]
    assert main([str(a) for a in [*base, "--self-shadow", "rasterize", "-o", t / "r.npz"]]) == 0
    assert main([str(a) for a in [*base, "-o", t / "lobes.npz"]]) == 0  # --self-shadow lobes, the default
    r, lobes = np.load(t / "r.npz"), np.load(t / "lobes.npz")
    assert r["times"].tolist() == [0.0, 1.0, 2.0] and r["radiance"].shape == r["positions"].shape
    np.testing.assert_array_equal(r["positions"], lobes["positions"])
    ref = _embree_radiance(t, r["positions"][1], 1.0)  # the full bend
    err_r, err_l, scale = _rms(r["radiance"][1], ref), _rms(lobes["radiance"][1], ref), np.sqrt(np.mean(ref**2))
    print(f"rms vs Embree at the full bend: rasterised {err_r:.4f}, lobes {err_l:.4f}, radiance rms {scale:.4f}")
    # measured: rasterised 0.0007, lobes 0.0269, radiance rms 0.327
    assert err_r < 0.01 * scale and err_r < 0.2 * err_l


def test_animate_rasterize_gif(tube):
    from PIL import Image

    t = tube
    args = ["animate", t / "tube.glb", "--light", t / "l.json", "--self-shadow", "rasterize", "--frames", "2"]
    assert main([str(a) for a in [*args, "--size", "64x48", "--quiet", "-o", t / "a.gif"]]) == 0
    with Image.open(t / "a.gif") as im:
        assert im.n_frames == 2 and im.size == (64, 48)


@pytest.mark.parametrize(
    "scene, extra, message",
    [
        ("sh.glb", ["--self-shadow", "rasterize"], "--self-shadow applies to skinned LDPRT .glb scenes only"),
        ("static.glb", ["--self-shadow", "rasterize"], "has no skin animation to play"),
        ("tube.glb", ["--self-shadow", "rasterize", "--raster-radius", "-1"], "--raster-radius"),
        ("tube.glb", ["--raster-radius", "0.5"], "--raster-radius applies to --self-shadow rasterize"),
        # dynamic-scene flags that would have no effect on one skinned bake
        ("tube.glb", ["--order", "6"], "--order: applies to dynamic scenes, not to LDPRT bakes"),
        ("tube.glb", ["--rays", "64"], "--rays: applies to dynamic scenes"),
        ("tube.glb", ["--basis", "wavelet"], "--basis wavelet: applies to dynamic scenes"),
        ("tube.glb", ["--cube-size", "8"], "--cube-size: applies to dynamic scenes"),
        ("tube.glb", ["--no-cache"], "--no-cache: applies to dynamic scenes"),
    ],
)
def test_animate_refusals(tube, scene, extra, message):
    t = tube
    r = run_prtkit(["animate", t / scene, "--light", t / "l.json", *extra, "-o", t / "bad.npz"])
    assert_refused(r, t, [t / "bad.npz"], message)


def test_render_rasterize_matches_the_gpu_lobes_at_rest(tube):
    """In the rest pose rasterised shadows and the fitted lobes agree (both near the rest bake): the CPU path
    draws the same picture as prt_ldprt.vert, camera and all; at the full bend they part."""
    t = tube
    base = ["render", t / "tube.glb", "--light", t / "l.json", "--size", "96x96", "--quiet"]
    shots = {}
    for time in ("0", "1"):
        for how in ("lobes", "rasterize"):
            out = t / f"{how}{time}.exr"
            assert main([str(a) for a in [*base, "--time", time, "--self-shadow", how, "-o", out]]) == 0
            shots[how, time] = read_image(out).pixels.astype(np.float64)
    scale = np.sqrt(np.mean(shots["lobes", "0"] ** 2))
    rest = _rms(shots["lobes", "0"], shots["rasterize", "0"]) / scale
    bent = _rms(shots["lobes", "1"], shots["rasterize", "1"]) / scale
    print(f"image rms, rasterised vs GPU lobes: rest {rest:.4f}, full bend {bent:.4f}")
    assert rest < 0.01 and bent > 5 * rest  # measured: rest 0.0015, full bend 0.0179


def test_render_animate_rasterize_gif(tube):
    from PIL import Image

    t = tube
    args = ["render", t / "tube.glb", "--light", t / "l.json", "--animate", "--frames", "4", "--size", "48x48"]
    assert main([str(a) for a in [*args, "--self-shadow", "rasterize", "--quiet", "-o", t / "r.gif"]]) == 0
    with Image.open(t / "r.gif") as im:
        assert im.n_frames == 4  # poses 0, 0.5, 1, 1.5 s: no two neighbours alike (GIF merges those)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--animate", "--self-shadow", "rasterize", "--raster-radius", "0"], "--raster-radius"),
        (["--animate", "--raster-radius", "0.5"], "--raster-radius applies to --self-shadow rasterize"),
    ],
)
def test_render_refusals(tube, extra, message):
    t = tube
    r = run_prtkit(["render", t / "tube.glb", "--light", t / "l.json", *extra, "-o", t / "bad.gif"])
    assert_refused(r, t, [t / "bad.gif"], message)


def test_render_refuses_self_shadow_for_other_kinds(tube):
    t = tube
    r = run_prtkit(["render", t / "sh.glb", "--light", t / "l.json", "--self-shadow", "rasterize", "-o", t / "b.png"])
    assert_refused(r, t, [t / "b.png"], "--self-shadow applies to LDPRT bakes only")
