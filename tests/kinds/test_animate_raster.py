"""A skinned LDPRT animation shadowed per frame by hemispherical rasterisation (Kautz, Lehtinen & Aila 2004).

The character-like mesh is a two-bone arm built here: a closed capsule whose forearm turns 90 degrees at the
elbow over the animation, fitted as an LDPRT skinned .glb through the library (SH bake, ``fit_ldprt``, the
registry's ``save_bake``).  References, all independent of the code under test: the skinning written out by
hand (quaternions to matrices, the joint chain, the blend of each vertex's four matrices); and for each of
three frames an Embree ray-traced shadowed bake (prtkit's static baker, 4096 rays) of that frame's posed mesh
under the same light.  The rotated LDPRT lobes, measured beside it, miss the shadow the bent forearm casts.
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from prtkit.cli.animate_ldprt import run as run_animate
from prtkit.cli.animate_ldprt import takes
from prtkit.errors import PrtkitError
from prtkit.geometry import Mesh, finish_mesh
from prtkit.kinds.ldprt.animate_raster import animate_ldprt, skin_frames
from prtkit.kinds.ldprt.model import fit_ldprt
from prtkit.kinds.ldprt.skin import load_animated_ldprt
from prtkit.kinds.ldprt.skin_files import LdprtSkin, bending_tube
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

ORDER = 3
LIGHT_DIR = [-0.6, 1.0, 0.35]  # from above and the inside of the elbow: the forearm shadows the upper arm
TIMES = [0.0, 0.5, 1.0]  # elbow at 0, 45 and 90 degrees


def two_bone_arm(radius=0.25, length=1.0, rings=14, around=16, cap=5):
    """A closed capsule along +Y (upper arm y in [0, 1], forearm [1, 2]) and its skin: joint 0 at the origin,
    joint 1 at the elbow (y = 1), weights blended linearly over y in [0.75, 1.25]; the elbow turns about +Z
    from 0 to 90 degrees over one second (keys every 0.25 s, angle linear in time)."""
    prof = [(-radius * np.cos(a), radius * np.sin(a)) for a in np.linspace(0, np.pi / 2, cap + 1)[1:]]
    prof = [(y, r) for y, r in prof[:-1]] + [(y, radius) for y in np.linspace(0, 2 * length, 2 * rings + 1)]
    prof += [(2 * length + radius * np.sin(a), radius * np.cos(a)) for a in np.linspace(0, np.pi / 2, cap + 1)[1:-1]]
    th = np.linspace(0, 2 * np.pi, around, endpoint=False)
    ring_pts = [np.stack([r * np.sin(th), np.full(around, y), r * np.cos(th)], 1) for y, r in prof]
    bottom, top = np.array([[0.0, -radius, 0.0]]), np.array([[0.0, 2 * length + radius, 0.0]])
    pos = np.vstack([bottom, *ring_pts, top])
    n_rings = len(ring_pts)
    idx = 1 + np.arange(n_rings * around).reshape(n_rings, around)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    faces = [np.stack([a.ravel(), b.ravel(), c.ravel()], 1), np.stack([b.ravel(), d.ravel(), c.ravel()], 1)]
    first, last, top_i = idx[0], idx[-1], len(pos) - 1
    faces.append(np.stack([np.zeros(around, int), np.roll(first, -1), first], 1))
    faces.append(np.stack([last, np.roll(last, -1), np.full(around, top_i)], 1))
    faces = np.vstack(faces)
    w1 = np.clip((pos[:, 1] - (length - 0.25)) / 0.5, 0.0, 1.0)
    joints = np.tile([0, 1, 0, 0], (len(pos), 1))
    weights = np.stack([1 - w1, w1, np.zeros_like(w1), np.zeros_like(w1)], 1)
    times = np.linspace(0.0, 1.0, 5)
    ang = np.radians(90.0) * times
    key = np.zeros((len(times), 2, 4))
    key[..., 3] = 1.0
    key[:, 1, 2], key[:, 1, 3] = np.sin(ang / 2), np.cos(ang / 2)
    skin = LdprtSkin(
        joints, weights, np.array([-1, 0]), np.array([[0.0, 0, 0], [0, length, 0]]), np.tile([0.0, 0, 0, 1], (2, 1)),
        times, key,
    )  # fmt: skip
    return pos, faces, skin


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    t = tmp_path_factory.mktemp("arm")
    pos, faces, skin = two_bone_arm()
    rest = finish_mesh("arm", pos, faces)
    outward = np.einsum("vi,vi->v", rest.normals[:, [0, 2]], pos[:, [0, 2]])
    assert rest.n_vertices == len(pos) and np.all(outward[np.abs(pos[:, 1] - 1) < 0.9] > 0)  # wound outward
    ld = fit_ldprt(bake_mesh(rest, BakeOptions(mode="shadowed", order=ORDER, rays=512)), 3, iterations=10)
    save_bake(t / "arm.glb", ld, skin=skin)
    save_light(t / "l.json", directional(LIGHT_DIR, 1.0, order=ORDER))
    return t, pos, faces, skin


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _by_hand(pos, normals, skin, elbow_deg):
    """Linear blend skinning written out: world matrices of the chain at an elbow angle, times the inverse
    of the rest chain's, blended per vertex by its four weights (normals by the blended 3x3, renormalised)."""

    def chain(q1):
        w0 = np.eye(4)
        local1 = np.eye(4)
        local1[:3, :3], local1[:3, 3] = _quat_matrix(q1), skin.translations[1]
        return [w0, w0 @ local1]

    a = np.radians(elbow_deg)
    posed = chain([0, 0, np.sin(a / 2), np.cos(a / 2)])
    rest = chain([0, 0, 0, 1])
    mats = [posed[j] @ np.linalg.inv(rest[j]) for j in range(2)]
    p_out, n_out = np.zeros_like(pos), np.zeros_like(pos)
    for v in range(len(pos)):
        m = sum(skin.weights[v, k] * mats[skin.joints[v, k]] for k in range(4))
        p_out[v] = m[:3, :3] @ pos[v] + m[:3, 3]
        n = m[:3, :3] @ normals[v]
        n_out[v] = n / np.linalg.norm(n)
    return p_out, n_out


def test_cpu_skinning_against_the_chain_by_hand(arm):
    t, pos, _, skin = arm
    anim = load_animated_ldprt(t / "arm.glb")
    # 0.3 s falls between keys: glTF slerps rotations, and about one fixed axis that is 27 degrees exactly
    p, n, tg = skin_frames(anim, [0.0, 0.3, 1.0])
    for f, deg in enumerate([0.0, 27.0, 90.0]):
        want_p, want_n = _by_hand(anim.bake.positions, anim.bake.normals, skin, deg)
        np.testing.assert_allclose(p[f], want_p, atol=2e-5)
        np.testing.assert_allclose(n[f], want_n, atol=2e-4)
    np.testing.assert_allclose(np.linalg.norm(tg, axis=2), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.einsum("fvi,fvi->fv", n, n), 1.0, atol=1e-9)
    tip = np.argmax(pos[:, 1])  # the forearm's tip: from (0, 2.25, 0) to (-1.25, 1, 0) at 90 degrees
    np.testing.assert_allclose(p[2, tip], [-1.25, 1.0, 0.0], atol=1e-5)


def test_cpu_frames_draw_as_the_vertex_shader_does(arm):
    """The lobes path on the CPU (skinned positions, normals, tangents, the frame and the lobes turned with it)
    against prt_ldprt.vert posing the same bake on the GPU by the same joint matrices: the same picture."""
    from prtkit.kinds.ldprt.skin import joint_matrices
    from prtkit.runtimes import gl as render
    from prtkit.runtimes.gl.ldprt_gl import upload_animated

    anim = load_animated_ldprt(arm[0] / "arm.glb")
    L = directional(LIGHT_DIR, 1.0, order=ORDER)
    cpu = animate_ldprt(anim, L, [1.0], self_shadow="lobes")
    with render.OffscreenRenderer(96, 96, samples=1) as r:
        cam = render.orbit_camera(cpu.positions[0], 96, 96)
        gpu = upload_animated(r, anim)
        gpu.set_joints(joint_matrices(anim, 1.0))
        shader = r.render(gpu, L, cam, linear=True).astype(np.float64)
        colours = render.ColorMesh(r, cpu.positions[0], cpu.faces)
        drawn = r.render(colours, cpu.radiance[0], cam, linear=True).astype(np.float64)
    covered = np.abs(shader - drawn).max(axis=2) < 1e-3
    assert covered.mean() > 0.995, covered.mean()  # silhouette pixels may differ by a triangle's rounding
    assert _rms(shader, drawn) < 1e-3 * np.sqrt(np.mean(shader**2)) + 1e-4


def test_frames_against_embree_bakes_of_each_pose(arm):
    t, _, faces, _ = arm
    anim = load_animated_ldprt(t / "arm.glb")
    L = directional(LIGHT_DIR, 1.0, order=ORDER)
    raster = animate_ldprt(anim, L, TIMES, self_shadow="rasterize")
    lobes = animate_ldprt(anim, L, TIMES, self_shadow="lobes")
    assert raster.radiance.shape == (3, anim.bake.n_vertices, 3) and raster.times.tolist() == TIMES
    np.testing.assert_array_equal(raster.positions, lobes.positions)
    errs = []
    for f in range(len(TIMES)):
        posed = Mesh(raster.positions[f], faces.astype(np.int64), skin_frames(anim, [TIMES[f]])[1][0])
        ref_t = bake_mesh(posed, BakeOptions(mode="shadowed", order=ORDER, rays=4096)).transfer.astype(np.float64)
        ref = np.einsum("vk,kc->vc", ref_t[:, 0], L)
        scale = np.sqrt(np.mean(ref**2))
        errs.append((_rms(raster.radiance[f], ref) / scale, _rms(lobes.radiance[f], ref) / scale))
    print("relative rms vs Embree at 0, 45, 90 degrees (raster, lobes):", np.round(errs, 4).tolist())
    # measured: raster 0.0005, 0.0052, 0.0037; lobes 0.0041, 0.0547, 0.2127 (the 4096-ray reference's noise
    # is below 0.005)
    for e_raster, _ in errs:
        assert e_raster < 0.01
    (r45, l45), (r90, l90) = errs[1], errs[2]  # the bent elbow: the lobes keep the straight arm's shadows
    assert l45 > 4 * r45 and l90 > 10 * r90 and l90 > 0.1


def test_the_tube_through_the_command(tmp_path):
    """The demo tube (4 joints, 100 degrees) through ``animate_ldprt.run``: its .npz holds what the library
    gives, and its mid-loop frame is near an Embree bake of that pose."""
    pos, faces, skin = bending_tube(rings=16, around=12, keys=9)
    ld = fit_ldprt(bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=2, rays=256)), 2,
                   iterations=4)  # fmt: skip
    save_bake(tmp_path / "tube.glb", ld, skin=skin)
    save_light(tmp_path / "l.json", directional([0.8, -0.3, 0.5], 1.0, order=2))
    ns = argparse.Namespace(
        scene=str(tmp_path / "tube.glb"), light=str(tmp_path / "l.json"), output=str(tmp_path / "a.npz"),
        self_shadow="rasterize", raster_radius=None, frames=3, fps=1.0, quiet=True,
    )  # fmt: skip
    assert takes(ns) and run_animate(ns) == 0
    got = np.load(tmp_path / "a.npz")
    assert sorted(got.files) == ["faces", "positions", "radiance", "times"] and got["times"].tolist() == [0, 1, 2]
    ref = bake_mesh(
        Mesh(got["positions"][1].astype(np.float64), got["faces"].astype(np.int64),
             skin_frames(load_animated_ldprt(tmp_path / "tube.glb"), [1.0])[1][0]),
        BakeOptions(mode="shadowed", order=2, rays=4096),
    ).transfer[:, 0].astype(np.float64) @ directional([0.8, -0.3, 0.5], 1.0, order=2)  # fmt: skip
    assert _rms(got["radiance"][1], ref) < 0.02 * np.sqrt(np.mean(ref**2)) + 1e-3


def _ns(t, **kw):
    base = dict(scene=str(t / "arm.glb"), light=str(t / "l.json"), output=str(t / "o.npz"), self_shadow="rasterize",
                raster_radius=None, frames=2, fps=4.0, quiet=True)  # fmt: skip
    base.update(kw)
    return argparse.Namespace(**base)


def _refused(call, message: str) -> None:
    with pytest.raises(PrtkitError) as exc:
        call()
    text = str(exc.value)
    assert "\n" not in text and message in text, text


def test_refusals(arm, tmp_path):
    t = arm[0]
    out = tmp_path / "o.npz"
    _refused(lambda: run_animate(_ns(t, raster_radius=-1.0, output=str(out))), "--raster-radius: expected a distance")
    _refused(lambda: run_animate(_ns(t, raster_radius=0.5, self_shadow="lobes", output=str(out))),
             "--raster-radius applies to --self-shadow rasterize")  # fmt: skip
    _refused(lambda: run_animate(_ns(t, output=str(tmp_path / "o.glb"))), "prtkit view plays the LDPRT .glb")
    # an LDPRT .glb without a skin, and a scene that is no LDPRT bake at all
    pos, faces, _ = bending_tube(rings=4, around=6)
    mesh = finish_mesh("t", pos, faces)
    sh = bake_mesh(mesh, BakeOptions(mode="unshadowed", order=ORDER))
    save_bake(tmp_path / "static.glb", fit_ldprt(sh, 1, iterations=0))
    _refused(lambda: run_animate(_ns(t, scene=str(tmp_path / "static.glb"), output=str(out))),
             "has no skin animation to play")  # fmt: skip
    save_bake(tmp_path / "sh.glb", sh)
    ns = _ns(t, scene=str(tmp_path / "sh.glb"), output=str(out))
    _refused(lambda: takes(ns), "--self-shadow applies to skinned LDPRT .glb scenes only")
    assert not takes(_ns(t, scene=str(tmp_path / "sh.glb"), self_shadow=None))  # the dynamic path's to refuse
    assert not out.exists()
    with pytest.raises(PrtkitError, match="self_shadow: expected one of lobes, rasterize"):
        animate_ldprt(load_animated_ldprt(t / "arm.glb"), directional(LIGHT_DIR, order=ORDER), [0.0], self_shadow="x")
