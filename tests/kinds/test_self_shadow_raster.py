"""Rasterised self-shadowing of a bent LDPRT tube against an Embree bake of the bent mesh itself.

The reference is prtkit's ray-traced shadowed bake (Embree) of the posed
mesh, with many rays; the rasterised transfer of that pose must be near it,
and the LDPRT lobes (fitted to the rest pose, rotated into the bend) are
measured beside it.  Also the CLI route ``prtkit relight --deform POSE
--self-shadow rasterize`` and its one-line refusals.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hostile import assert_refused, run_prtkit
from prtkit.cli import main
from prtkit.geometry import Mesh, finish_mesh, load_mesh
from prtkit.geometry.tangents import frames_from_tangents
from prtkit.kinds.ldprt.glb import save_ldprt_glb
from prtkit.kinds.ldprt.model import fit_ldprt, pose_frames
from prtkit.kinds.ldprt.skin import joint_matrices, load_animated_ldprt
from prtkit.kinds.ldprt.skin_files import bending_tube, skinned_pose
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.relight.ldprt import ldprt_transfer
from prtkit.relight.self_shadow import self_shadow_frames
from prtkit.transfer import BakeOptions
from prtkit.transfer.diffuse import unshadowed_transfer
from prtkit.transfer.hemi_raster import raster_transfer


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


@pytest.fixture(scope="module")
def bent(tmp_path_factory):
    t = tmp_path_factory.mktemp("bent")
    pos, faces, skin = bending_tube(rings=24, around=16)
    rest = finish_mesh("tube", pos, faces)
    ld = fit_ldprt(bake_mesh(rest, BakeOptions(mode="shadowed", order=3, rays=256)), 3, iterations=10)
    save_ldprt_glb(t / "tube.glb", ld, skin)
    anim = load_animated_ldprt(t / "tube.glb")
    fr = pose_frames(anim.bake)
    mats = joint_matrices(anim, 1.0)  # the full 100 degree bend
    p, n, tg = skinned_pose(anim.joints, anim.weights, mats, anim.bake.positions, fr[:, :, 1], fr[:, :, 0])
    ref = bake_mesh(Mesh(p, faces.astype(np.int64), n), BakeOptions(mode="shadowed", order=3, rays=4096)).transfer
    lobes = ldprt_transfer(frames_from_tangents(n, tg), anim.bake.axes, anim.bake.coeffs)
    trimesh.Trimesh(p, faces, vertex_normals=n, process=False).export(t / "pose.ply")
    save_light(t / "l.json", directional([0.8, -0.3, 0.5], 1.0, order=3))
    return t, p, n, faces, ref.astype(np.float64), lobes


def test_bent_tube_against_an_embree_bake_of_the_pose(bent):
    _, p, n, faces, ref, lobes = bent
    got = raster_transfer(p, n, faces, 3)
    scale = np.sqrt(np.mean(ref**2))
    err_raster, err_lobes = _rms(got, ref) / scale, _rms(lobes, ref) / scale
    err_open = _rms(unshadowed_transfer(n, 3)[:, None], ref) / scale
    print(f"relative rms vs Embree: raster {err_raster:.4f}, LDPRT lobes {err_lobes:.4f}, unshadowed {err_open:.4f}")
    # measured: raster 0.0037 (the 4096-ray reference has noise of that size), LDPRT lobes 0.056, unshadowed 0.059
    assert err_raster < 0.01
    assert err_raster < 0.5 * err_lobes and err_raster < 0.5 * err_open


def test_frames_of_poses_and_a_cut_off(bent):
    _, p, n, faces, ref, _ = bent
    L = directional([0.8, -0.3, 0.5], 1.0, order=3)
    frames = self_shadow_frames(np.stack([p, p]), np.stack([n, n]), faces, L)
    np.testing.assert_array_equal(frames[0], frames[1])
    np.testing.assert_allclose(frames[0], np.einsum("vk,kc->vc", ref[:, 0], L), atol=0.03)
    near = raster_transfer(p, n, faces, 3, radius=0.4)
    assert _rms(near, ref) < 2 * _rms(raster_transfer(p, n, faces, 3), ref) + 0.01


def test_cli_route(bent, capsys):
    t, p, _, faces, _, _ = bent
    mesh = load_mesh(t / "pose.ply", crease_angle=180)
    ref_t = bake_mesh(mesh, BakeOptions(mode="shadowed", order=3, rays=4096)).transfer.astype(np.float64)
    args = ["relight", t / "tube.glb", "--light", t / "l.json", "--deform", t / "pose.ply", "-o"]
    assert main([str(a) for a in [*args, t / "r.npz", "--self-shadow", "rasterize"]]) == 0
    assert "rasterised self-shadowing" in capsys.readouterr().err
    assert main([str(a) for a in [*args, t / "lobes.npz"]]) == 0
    L = directional([0.8, -0.3, 0.5], 1.0, order=3)
    ref = np.einsum("vk,kc->vc", ref_t[:, 0], L)
    got, lobes = np.load(t / "r.npz")["radiance"], np.load(t / "lobes.npz")["radiance"]
    assert _rms(got, ref) < 0.5 * _rms(lobes, ref)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--raster-radius", "0.5"], "--raster-radius applies to --self-shadow rasterize"),
        (["--self-shadow", "rasterize", "--raster-radius", "-1"], "--raster-radius"),
        (["--self-shadow", "bogus"], "--self-shadow"),
    ],
)
def test_refusals(bent, extra, message):
    t = bent[0]
    args = ["relight", t / "tube.glb", "--light", t / "l.json", "--deform", t / "pose.ply", "-o", t / "o.npz"]
    assert_refused(run_prtkit([*args, *extra]), t, [t / "o.npz"], message)


def test_sh_bakes_refuse_the_flag(tmp_path):
    pos, faces, _ = bending_tube(rings=4, around=6)
    bake_path = tmp_path / "b.npz"
    from prtkit.kinds.registry import save_bake

    save_bake(bake_path, bake_mesh(finish_mesh("t", pos, faces), BakeOptions(mode="unshadowed", order=2)))
    save_light(tmp_path / "l.json", directional([0, 1.0, 0], 1.0, order=2))
    r = run_prtkit(
        ["relight", bake_path, "--light", tmp_path / "l.json", "--self-shadow", "rasterize", "-o", tmp_path / "o.npz"]
    )
    assert_refused(r, tmp_path, [tmp_path / "o.npz"], "--self-shadow applies to LDPRT bakes only")
