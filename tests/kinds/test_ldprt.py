"""Local, deformable PRT (prtkit.kinds.ldprt.model, prtkit.relight.ldprt, prtkit.geometry.tangents; Sloan 2005).

The references are independent bakes: the rotated mesh and the bent mesh
are baked afresh by the ray tracer and relit with the plain dot product,
and the deformed LDPRT relight must agree up to the fit error and the
Monte Carlo noise, while the frozen (unrotated) transfer must not.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from meshes import grid_plane, icosphere
from prtkit.errors import InputError, PrtkitError
from prtkit.geometry import finish_mesh
from prtkit.geometry.tangents import edge_frames, edge_neighbours, uv_tangents, vertex_frames
from prtkit.kinds.ldprt.glb import load_ldprt_glb, save_ldprt_glb
from prtkit.kinds.ldprt.model import (
    fit_ldprt,
    ldprt_as_bake,
    load_ldprt_npz,
    local_transfer,
    relight_ldprt_bake,
    save_ldprt_npz,
)
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.relight import relight
from prtkit.relight.ldprt import ldprt_transfer, relight_ldprt, sh_rotation_relight
from prtkit.sh import rotation_matrix
from prtkit.transfer import BakeOptions, Dipole, GlossyMaterial

OPT = BakeOptions(mode="shadowed", order=4, rays=512, max_distance=0.5)


def _bumpy(n=20):
    m = grid_plane(n, 4.0)
    p = m.positions.copy()
    p[:, 1] = 0.2 * np.sin(4 * p[:, 0]) * np.cos(4 * p[:, 2])
    return p, m.faces


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def _light():
    d = np.array([0.6, 0.7, 0.4])
    return directional(d / np.linalg.norm(d), 1.0, order=4)


@pytest.fixture(scope="module")
def fitted():
    p, f = _bumpy()
    bake = bake_mesh(finish_mesh("bumpy", p, f), OPT)
    return p, f, bake, fit_ldprt(bake, 3)


def test_frames_are_rotations_with_the_normal_as_y():
    m = icosphere(2)
    frames, nb = vertex_frames(m.positions, m.normals, m.faces)
    np.testing.assert_allclose(
        np.einsum("vji,vjk->vik", frames, frames), np.broadcast_to(np.eye(3), frames.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(frames), 1.0, atol=1e-12)
    np.testing.assert_allclose(frames[:, :, 1], m.normals, atol=1e-12)
    # The tangent points at the chosen neighbour (projected onto the tangent plane).
    e = m.positions[nb] - m.positions
    assert np.all(np.einsum("vi,vi->v", frames[:, :, 0], e) > 0)


def test_edge_frames_follow_a_rigid_motion():
    m = icosphere(2)
    nb = edge_neighbours(m.positions, m.normals, m.faces)
    R = Rotation.random(random_state=1).as_matrix()
    f0 = edge_frames(m.positions, m.normals, nb)
    f1 = edge_frames(m.positions @ R.T + 3.0, m.normals @ R.T, nb)
    np.testing.assert_allclose(f1, np.einsum("ij,vjk->vik", R, f0), atol=1e-12)


def test_uv_tangents_follow_u():
    m = grid_plane(4, 2.0)
    uv = np.stack([m.positions[:, 2], m.positions[:, 0]], 1)  # u along +Z
    t = uv_tangents(m.positions, m.faces, uv)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    np.testing.assert_allclose(t, np.tile([0.0, 0.0, 1.0], (len(t), 1)), atol=1e-12)


def test_local_transfer_is_the_inverse_frame_rotation(fitted):
    _, _, bake, _ = fitted
    frames, _ = vertex_frames(bake.positions, bake.normals, bake.faces)
    loc = local_transfer(bake.transfer, frames)
    back = np.einsum("vij,vcj->vci", rotation_matrix(frames, bake.order), loc)
    np.testing.assert_allclose(back, bake.transfer, atol=1e-5)
    # The O(n^2)-per-lobe relight equals the SH of the posed lobes dotted with the light.
    ld = fitted[3]
    t = ldprt_transfer(frames, ld.axes, ld.coeffs)
    np.testing.assert_allclose(relight_ldprt(frames, ld.axes, ld.coeffs, _light()), relight(t, _light()), atol=1e-5)


def test_rest_pose_matches_the_bake_up_to_the_fit_error(fitted):
    _, _, bake, ld = fitted
    L = _light()
    ref = relight(bake.transfer, L)
    err = _rms(relight_ldprt_bake(ld, L) - ref)
    assert err < 3 * ld.meta["fit"]["relative_rms"] * _rms(ref) + 1e-6
    assert err < 0.01 * _rms(ref)


def test_rigid_rotation_equals_baking_the_rotated_mesh(fitted):
    p, f, bake, ld = fitted
    L = _light()
    R = Rotation.from_euler("YXZ", [40, 70, 20], degrees=True).as_matrix()
    moved = finish_mesh("rotated", p @ R.T + [0.3, -1.0, 2.0], f)
    ref = relight(bake_mesh(moved, OPT).transfer, L)  # independent: the rotated mesh is baked again
    got = relight_ldprt_bake(ld, L, moved.positions, moved.normals)
    frozen = relight(bake.transfer, L)
    scale = _rms(ref)
    # Fit error (~0.3%) plus the noise of two 512-ray bakes.
    assert _rms(got - ref) < 0.015 * scale
    assert _rms(frozen - ref) > 10 * _rms(got - ref)


def test_bent_plane_stays_close_to_a_fresh_local_bake(fitted):
    p, f, bake, ld = fitted
    L = _light()
    r0 = 2.0
    th = p[:, 0] / r0
    bent = np.stack([(r0 + p[:, 1]) * np.sin(th), (r0 + p[:, 1]) * np.cos(th) - r0, p[:, 2]], 1)
    mb = finish_mesh("bent", bent, f)
    ref = relight(bake_mesh(mb, OPT).transfer, L)
    got = relight_ldprt_bake(ld, L, mb.positions, mb.normals)
    frozen = relight(bake.transfer, L)
    assert _rms(got - ref) < 0.04 * _rms(ref)
    assert _rms(frozen - ref) > 8 * _rms(got - ref)


def test_sh_rotation_path_agrees(fitted):
    _, _, bake, ld = fitted
    frames, _ = vertex_frames(bake.positions, bake.normals, bake.faces)
    loc = local_transfer(bake.transfer, frames)
    a = sh_rotation_relight(frames, loc, _light())
    np.testing.assert_allclose(a, relight(bake.transfer, _light()), atol=1e-4)


def test_npz_round_trip_and_as_bake(fitted, tmp_path):
    ld = fitted[3]
    out = tmp_path / "l.npz"
    save_ldprt_npz(out, ld)
    back = load_ldprt_npz(out)
    np.testing.assert_array_equal(back.axes, ld.axes)
    np.testing.assert_array_equal(back.coeffs, ld.coeffs)
    np.testing.assert_array_equal(back.neighbours, ld.neighbours)
    assert back.meta["fit"] == ld.meta["fit"] and back.lobes == 3
    save_ldprt_npz(tmp_path / "again.npz", back)
    assert (tmp_path / "again.npz").read_bytes() == out.read_bytes()
    save_ldprt_glb(tmp_path / "l.glb", ld)
    g = load_ldprt_glb(tmp_path / "l.glb")
    np.testing.assert_array_equal(g.axes, ld.axes)
    np.testing.assert_array_equal(g.coeffs, ld.coeffs)
    np.testing.assert_array_equal(g.neighbours, ld.neighbours)
    np.testing.assert_allclose(g.positions, ld.positions, atol=1e-6)
    b = ldprt_as_bake(back)
    np.testing.assert_allclose(relight(b.transfer, _light()), relight_ldprt_bake(back, _light()), atol=1e-5)


def test_interreflected_and_subsurface_bakes_fit():
    m = icosphere(1)
    inter = bake_mesh(m, BakeOptions(mode="interreflected", order=3, rays=64, bounces=1, channels=3))
    ld = fit_ldprt(inter, 2, iterations=10)
    assert ld.coeffs.shape == (m.n_vertices, 3, 2, 3) and ld.meta["fit"]["relative_rms"] < 0.1
    sss = bake_mesh(m, BakeOptions(mode="subsurface", order=3, rays=32), dipole=Dipole.preset("marble"))
    ld = fit_ldprt(sss, 1, iterations=5)
    assert ld.meta["source_mode"] == "subsurface" and np.isfinite(ld.meta["fit"]["relative_rms"])


def test_refusals(fitted):
    m = icosphere(1)
    glossy = bake_mesh(m, BakeOptions(mode="unshadowed", order=3), material=GlossyMaterial(exponent=8.0))
    with pytest.raises(PrtkitError, match="glossy.*shadowed, interreflected, subsurface"):
        fit_ldprt(glossy, 1)
    with pytest.raises(PrtkitError, match="1..4"):
        fit_ldprt(fitted[2], 5)
    ld = fitted[3]
    with pytest.raises(InputError, match="vertices"):
        relight_ldprt_bake(ld, _light(), ld.positions[:-1], ld.normals[:-1], path="pose.obj")


def test_uv_tangents_frame_the_fit_and_survive_rotation_and_files(tmp_path):
    from prtkit.kinds.ldprt.model import pose_frames

    p, f = _bumpy(12)
    a = 0.7
    d = np.array([np.cos(a), 0.0, np.sin(a)])
    uv = np.stack([p[:, 0] * np.cos(a) + p[:, 2] * np.sin(a), -p[:, 0] * np.sin(a) + p[:, 2] * np.cos(a)], 1)
    bake = bake_mesh(finish_mesh("bumpy", p, f), OPT)
    ld = fit_ldprt(bake, 2, uvs=uv)
    assert ld.meta["frame"] == "uv"
    frames = pose_frames(ld)
    n = frames[:, :, 1]
    want = d - (n @ d)[:, None] * n
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    assert np.min(np.einsum("vi,vi->v", frames[:, :, 0], want)) > 0.95  # u runs along d (up to the bumps)
    L = _light()
    R = Rotation.from_euler("YXZ", [-30, 40, 10], degrees=True).as_matrix()
    moved = finish_mesh("rotated", p @ R.T, f)
    ref = relight(bake_mesh(moved, OPT).transfer, L)
    got = relight_ldprt_bake(ld, L, moved.positions, moved.normals)
    assert _rms(got - ref) < 0.015 * _rms(ref)
    for name, save, load in (("u.npz", save_ldprt_npz, load_ldprt_npz), ("u.glb", save_ldprt_glb, load_ldprt_glb)):
        save(tmp_path / name, ld)
        back = load(tmp_path / name)
        np.testing.assert_allclose(back.uvs, uv, atol=1e-6)
        np.testing.assert_allclose(pose_frames(back), frames, atol=1e-5)
