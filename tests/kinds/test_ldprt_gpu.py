"""LDPRT on the GPU (prt_ldprt.vert, prtkit.runtimes.gl.ldprt_gl) and prtkit render --animate.

Reference: the same pose built on the CPU (linear blend skinning in numpy,
frames, lobes turned by prtkit.relight.ldprt into SH vectors) and drawn by
the plain diffuse PRT shader; the LDPRT shader must give the same pixels.
The skin's joint matrices are checked against the closed form of the demo's
bend (rotations about +Z composed along the chain).
"""

from __future__ import annotations

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from prtkit.cli import main
from prtkit.geometry import finish_mesh
from prtkit.geometry.tangents import frames_from_tangents
from prtkit.kinds.ldprt.glb import save_ldprt_glb
from prtkit.kinds.ldprt.model import fit_ldprt, pose_frames
from prtkit.kinds.ldprt.skin_files import bending_tube, skinned_pose
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.relight.ldprt import ldprt_transfer
from prtkit.runtimes import gl as render
from prtkit.transfer import BakeOptions


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    t = tmp_path_factory.mktemp("tube")
    pos, faces, skin = bending_tube(rings=16, around=12)
    bake = bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=3, rays=64, max_distance=0.3))
    ld = fit_ldprt(bake, 2, iterations=10)
    save_ldprt_glb(t / "tube.glb", ld, skin)
    save_light(t / "l.json", directional([0.5, 0.7, 0.5], 1.0, order=3))
    return t, ld, skin


def test_joint_matrices_follow_the_bend(tube):
    from prtkit.runtimes.gl.ldprt_gl import joint_matrices, load_animated_ldprt

    t, ld, skin = tube
    anim = load_animated_ldprt(t / "tube.glb")
    assert anim.duration == pytest.approx(2.0)
    np.testing.assert_allclose(joint_matrices(anim, 0.0), np.tile(np.eye(4), (4, 1, 1)), atol=1e-6)
    # At t = 1 s each of joints 1..3 turns by 100/3 degrees about +Z: joint k's total is k * 100/3.
    mats = joint_matrices(anim, 1.0)
    for k in range(4):
        a = np.radians(100.0 / 3 * k)
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        np.testing.assert_allclose(mats[k, :3, :3], rz, atol=1e-5)
    np.testing.assert_array_equal(anim.joints, skin.joints)


def test_gpu_lobes_match_the_cpu_pose(tube):
    from prtkit.runtimes.gl.ldprt_gl import joint_matrices, load_animated_ldprt, upload_animated

    t, ld, _ = tube
    anim = load_animated_ldprt(t / "tube.glb")
    light = directional([0.5, 0.7, 0.5], 1.0, order=3)
    mats = joint_matrices(anim, 1.0)
    fr = pose_frames(anim.bake)
    p, n, tg = skinned_pose(anim.joints, anim.weights, mats, anim.bake.positions, fr[:, :, 1], fr[:, :, 0])
    sh = ldprt_transfer(frames_from_tangents(n, tg), anim.bake.axes, anim.bake.coeffs).astype(np.float32)
    with render.OffscreenRenderer(96, 96, samples=1) as r:
        cam = render.orbit_camera(p, 96, 96)
        gpu = upload_animated(r, anim)
        gpu.set_joints(mats)
        got = r.render(gpu, light, cam, linear=True)
        ref = r.render(render.PrtMesh(r, p, anim.bake.faces, sh), light, cam, linear=True)
        rest = r.render(render.PrtMesh(r, anim.bake.positions, anim.bake.faces, sh), light, cam, linear=True)
    assert np.abs(got - ref).max() < 1e-3
    assert np.abs(rest - ref).max() > 0.1  # the pose matters: the unposed mesh looks different


def test_render_animate_cli(tube):
    t, _, _ = tube
    args = ["render", t / "tube.glb", "--light", t / "l.json", "--animate", "--frames", "4", "--size", "64x64"]
    assert main([str(a) for a in [*args, "-o", t / "a.gif", "--quiet"]]) == 0
    import imageio.v3 as iio

    frames = iio.imread(t / "a.gif", index=None)
    assert frames.shape[0] == 4 and np.abs(frames[0].astype(int) - frames[1].astype(int)).max() > 20
    assert (
        main(
            [
                str(a)
                for a in [
                    "render",
                    t / "tube.glb",
                    "--light",
                    t / "l.json",
                    "--size",
                    "64x64",
                    "-o",
                    t / "still.png",
                    "--quiet",
                ]
            ]
        )
        == 0
    )
    r = run_prtkit(
        [str(a) for a in ["render", t / "tube.glb", "--light", t / "l.json", "--turntable", "3", "-o", t / "o.gif"]]
    )
    assert_refused(r, t, [t / "o.gif"], "--turntable does not apply to LDPRT")


def test_animate_needs_an_ldprt_glb(tmp_path):
    from meshes import icosphere

    m = icosphere(1)
    b = bake_mesh(m, BakeOptions(mode="unshadowed", order=3))
    from prtkit.kinds.registry import save_bake

    save_bake(tmp_path / "b.npz", b)
    save_light(tmp_path / "l.json", directional([0, 1, 0], 1.0, order=3))
    r = run_prtkit(
        [
            "render",
            str(tmp_path / "b.npz"),
            "--light",
            str(tmp_path / "l.json"),
            "--animate",
            "-o",
            str(tmp_path / "o.gif"),
        ]
    )
    assert_refused(r, tmp_path, [tmp_path / "o.gif"], "--animate plays the skin animation of an LDPRT .glb")


def test_skin_round_trip_and_cli_skin(tmp_path):
    from prtkit.kinds.ldprt.skin_files import read_skin, save_skinned_mesh

    pos, faces, skin = bending_tube(rings=6, around=8)
    save_skinned_mesh(tmp_path / "asset.glb", pos, faces, skin)
    back = read_skin(tmp_path / "asset.glb", len(pos))
    np.testing.assert_array_equal(back.joints, skin.joints)
    np.testing.assert_allclose(back.weights, skin.weights, atol=1e-7)
    np.testing.assert_allclose(back.times, skin.times, atol=1e-6)
    np.testing.assert_allclose(back.key_rotations, skin.key_rotations, atol=1e-6)
    np.testing.assert_allclose(back.inverse_bind, np.linalg.inv(skin.rest_world()), atol=1e-6)
    # The user's path: bake the skinned asset, fit, attach its skin.
    common = ["--order", "3", "--rays", "32", "--max-distance", "0.3", "--quiet"]
    assert main([str(a) for a in ["bake", tmp_path / "asset.glb", "-o", tmp_path / "b.npz", *common]]) == 0
    args = ["ldprt", tmp_path / "b.npz", "-o", tmp_path / "l.glb", "--skin", tmp_path / "asset.glb", "--quiet"]
    assert main([str(a) for a in args]) == 0
    from prtkit.runtimes.gl.ldprt_gl import load_animated_ldprt

    assert load_animated_ldprt(tmp_path / "l.glb").duration == pytest.approx(2.0)
    r = run_prtkit(
        [str(a) for a in ["ldprt", tmp_path / "b.npz", "-o", tmp_path / "o.npz", "--skin", tmp_path / "asset.glb"]]
    )
    assert_refused(r, tmp_path, [tmp_path / "o.npz"], "--skin: the skin goes into a .glb output")
    pos2, faces2, _ = bending_tube(rings=4, around=8)
    save_skinned_mesh(tmp_path / "other.glb", pos2, faces2, bending_tube(rings=4, around=8)[2])
    r = run_prtkit(
        [str(a) for a in ["ldprt", tmp_path / "b.npz", "-o", tmp_path / "o.glb", "--skin", tmp_path / "other.glb"]]
    )
    assert_refused(r, tmp_path, [tmp_path / "o.glb"], "vertices")
