"""Wavelet occlusion fields (Zhou et al. 2005 in Haar wavelets): a sphere's blocked cap against its closed form,
refinement of the look-up, the rotation by resampling against a bake of the turned object, the triple product
against the texel sum written here, bit-identical bakes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse
import trimesh

from meshes import ray_triangle_hits
from prtkit import wavelet
from prtkit.errors import ParameterError
from prtkit.relight.wavelet_field import posed_cubes, resample_cubes, shade_visible, wavelet_visibility
from prtkit.transfer.shadow_field import sample_points
from prtkit.transfer.wavelet_field import (
    WaveletFieldOptions,
    bake_wavelet_field,
    sample_frames,
    top_terms,
)

R = 0.5
N = 16


def _ball(sub=4):
    s = trimesh.creation.icosphere(sub, radius=R)
    return np.asarray(s.vertices), np.asarray(s.faces)


def _cap_fraction(points, size=N, sub=4):
    """The exact blocked fraction per texel (P, 6 N^2) of a sphere of radius R at the origin seen from ``points``:
    the share of each texel's sub x sub sub-texel directions inside the cone of half-angle asin(R / d) about -p."""
    d = np.linalg.norm(points, axis=1)
    u = points / d[:, None]
    dirs, _ = wavelet.supersample(size, sub)
    dirs = dirs.reshape(6 * size * size, sub * sub, 3)
    cos_cap = np.sqrt(np.maximum(0.0, 1.0 - (R / d) ** 2))
    inside = -np.einsum("msk,pk->pms", dirs, u) >= cos_cap[:, None, None]
    return inside.mean(axis=2)


def _cap_solid_angle(points):
    d = np.linalg.norm(points, axis=1)
    return 2.0 * np.pi * (1.0 - np.sqrt(1.0 - (R / d) ** 2))


def _random_points(n, lo, hi, seed=1):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(lo, hi, n)[:, None]


def _errors(field, pts):
    omega = wavelet.texel_solid_angles(N).reshape(-1)
    got = posed_cubes(field, pts, np.eye(3), np.zeros(3))
    ref = _cap_fraction(pts)
    solid = (got * omega).sum(axis=1) / _cap_solid_angle(pts) - 1.0
    texel = np.sqrt(np.sum((got - ref) ** 2 * omega) / np.sum(ref**2 * omega))
    return float(np.sqrt(np.mean(solid**2))), float(texel)


def test_sphere_field_reproduces_the_closed_form_cap():
    v, f = _ball()
    opt = WaveletFieldOptions(N, 6 * N * N, shells=6, inner=1.4, outer=6.0, n_theta=9, n_phi=16)
    field = bake_wavelet_field(v, f, opt)
    # At the samples, each stored cube (in its frame, the sphere about -Y) is the cap's texel fractions.
    pts = sample_points(field.center, field.radii, 9, 16).reshape(-1, 3)
    local = wavelet.wavelet_to_cube(field.dense().reshape(len(pts), -1), N).reshape(len(pts), -1)
    frames = np.broadcast_to(sample_frames(9, 16), (6, 9, 16, 3, 3)).reshape(-1, 3, 3)
    omega = wavelet.texel_solid_angles(N).reshape(-1)
    solid = (local * omega).sum(axis=1) / _cap_solid_angle(pts) - 1.0
    # The same rays as the baker's (2 x 2 per texel) on the exact sphere, about local -Y: what is left is the facets.
    d = np.linalg.norm(pts, axis=1)
    same_rays = _cap_fraction(d[:, None] * np.array([0.0, 1.0, 0.0]), sub=2)
    local_rms = float(np.sqrt(np.sum((local - same_rays) ** 2 * omega) / np.sum(same_rays**2 * omega)))
    world = resample_cubes(local, frames, N, sub=4)
    ref = _cap_fraction(pts)
    texel = float(np.sqrt(np.sum((world - ref) ** 2 * omega) / np.sum(ref**2 * omega)))
    print(
        f"sphere at its samples: blocked solid angle max rel error {np.abs(solid).max():.4f}, stored texels against"
        f" the same rays {local_rms:.4f}, turned to the object frame against the exact fractions {texel:.4f}"
    )
    # The farthest shell's cap (9.6 degrees) spans a few texels; 2 x 2 rays each resolve its edge to a quarter texel.
    assert np.abs(solid).max() < 0.05
    assert local_rms < 0.05  # the icosphere's facets
    assert texel < 0.15  # the cap's edge: texels it cuts, read again when turned to the object frame
    # Between the samples (1.6 .. 6 R: 0.044 measured), and beyond the last shell (6 .. 12 R: 0.10), where the cap
    # (9.6 .. 4.8 degrees) spans one to four texels of 5.6 degrees: the cube's resolution, not the look-up, limits.
    between = _errors(field, _random_points(60, 0.8, 3.0))
    beyond = _errors(field, _random_points(60, 3.0, 6.0))
    print(f"sphere between the samples: solid angle rel rms {between[0]:.4f}, texels {between[1]:.4f}; beyond the"
          f" last shell {beyond[0]:.4f}, {beyond[1]:.4f}")  # fmt: skip
    assert between[0] < 0.06 and between[1] < 0.2
    assert beyond[0] < 0.15 and beyond[1] < 0.35


def test_lookup_error_falls_as_shells_and_directions_are_refined():
    v, f = _ball(3)
    pts = _random_points(200, 0.6, 3.0)
    errs = []
    for shells, t, p in ((3, 5, 8), (6, 9, 16), (12, 17, 32)):
        opt = WaveletFieldOptions(N, 256, shells=shells, inner=1.0, outer=8.0, n_theta=t, n_phi=p)
        errs.append(_errors(bake_wavelet_field(v, f, opt), pts))
    print("sphere look-up between samples (solid angle rel rms, texels):", np.round(errs, 4).tolist())
    # Measured: solid angle 1.08, 0.108, 0.069; texels 0.79, 0.26, 0.15.
    assert errs[0][0] > errs[1][0] > errs[2][0] and errs[2][0] < 0.09
    assert errs[0][1] > errs[1][1] > errs[2][1]


def _plate():
    b = trimesh.creation.box(extents=(1.2, 0.06, 1.2))
    return np.asarray(b.vertices), np.asarray(b.faces)


def _traced_fraction(points, positions, faces, sub=2):
    """The blocked fraction per texel (P, 6 N^2) of the triangles seen from ``points``, by brute-force ray casting
    (Moller-Trumbore over every triangle, tests/meshes.py) of each texel's sub x sub sub-texel centres."""
    dirs, _ = wavelet.supersample(N, sub)
    d = dirs.reshape(-1, 3)
    tris = positions[faces]
    out = []
    for p in points:
        hit = ray_triangle_hits(np.broadcast_to(p, d.shape), d, tris)
        out.append(hit.reshape(6 * N * N, sub * sub).mean(axis=1))
    return np.array(out)


def test_posed_lookup_turns_with_the_blocker_against_ray_casting():
    """The plate's field posed by (R, t) in the receiver's frame (rotation by resampling), against ray casting of
    the turned plate's triangles from the same points, between the field's samples."""
    v, f = _plate()
    rot = trimesh.transformations.rotation_matrix(0.7, [0.3, 1.0, -0.2])[:3, :3]
    t = np.array([0.1, 0.2, -0.3])
    field = bake_wavelet_field(v, f, WaveletFieldOptions(N, 256))  # the defaults' grid: 12 x 13 x 24
    pts = np.array([[0.2, -0.9, 0.1], [0.5, 1.2, -0.4], [-1.5, 0.3, 0.8], [0.1, 2.5, 0.0], [0.9, -0.4, 0.6]])
    got = posed_cubes(field, pts, rot, t)
    ref = _traced_fraction(pts, v @ rot.T + t, f)
    omega = wavelet.texel_solid_angles(N).reshape(-1)
    sg, sr = (got * omega).sum(1), (ref * omega).sum(1)
    texel = np.sqrt(np.sum((got - ref) ** 2 * omega, axis=1) / np.sum(ref**2 * omega, axis=1))
    print("posed plate: blocked solid angles", sg.round(4).tolist(), "traced", sr.round(4).tolist(),
          "texels rel rms", texel.round(3).tolist())  # fmt: skip
    # Measured: 0.84 / 0.98 / 0.011 / 0.24 / 0.31 sr against 0.83 / 0.98 / 0.038 / 0.25 / 0.31; texels 0.15 / 0.15 /
    # 0.88 / 0.19 / 0.32.  The third point sees the thin plate edge-on: a sliver of texels the look-up mostly loses.
    face_on = [0, 1, 3, 4]
    assert np.all(sr[face_on] > 0.2) and np.allclose(sg[face_on], sr[face_on], rtol=0.06)
    assert np.all(texel[face_on] < 0.35) and abs(sg[2] - sr[2]) < 0.05
    # One blocker: V = 1 - O; a second one far away changes little; blockers multiply texel by texel.
    one = wavelet_visibility(pts, [(field, rot, t, 1.0)], N)
    far = (field, np.eye(3), np.array([60.0, 0, 0]), 1.0)
    two = wavelet_visibility(pts, [(field, rot, t, 1.0), far], N)
    assert np.allclose(one, 1.0 - got) and np.mean(np.abs(two - one)) < 1e-3
    assert np.allclose(two, one * wavelet_visibility(pts, [far], N))
    # Culling the texels outside the blocker's support cone drops only the top-K cut's faint residue there.
    rng = np.random.default_rng(5)
    many = rng.normal(size=(400, 3)) * 1.5
    culled, full = posed_cubes(field, many, rot, t, cull=True), posed_cubes(field, many, rot, t, cull=False)
    print(f"culling: max change {np.abs(culled - full).max():.4f}, texels zero {(culled == 0).mean():.2f}")
    assert np.abs(culled - full).max() < 0.01


def test_triple_product_shading_is_the_texel_sum():
    """int L V T dw as the Haar triple product, and by the default texel path, equals sum_p L_p V_p T_p written here."""
    rng = np.random.default_rng(4)
    n = 8
    m = 6 * n * n
    light = rng.random((3, 6, n, n))
    vis = (rng.random((5, m)) > 0.3) * rng.random((5, m))
    t = rng.random((5, 6, n, n)) * (rng.random((5, 6, n, n)) > 0.5)
    want = np.einsum("cp,vp->vc", light.reshape(3, m), vis * t.reshape(5, m))
    lhat, that = wavelet.cube_to_wavelet(light), wavelet.cube_to_wavelet(t)
    triple = shade_visible(lhat, vis, that, n, method="triple")
    texels = shade_visible(lhat, vis, scipy.sparse.csr_matrix(that), n)
    assert np.allclose(triple, want, rtol=1e-12, atol=1e-12) and np.allclose(texels, want, rtol=1e-12, atol=1e-12)


def test_field_bytes_do_not_depend_on_threads_and_options_are_checked():
    v, f = _plate()
    opt = WaveletFieldOptions(8, 64, shells=3, n_theta=5, n_phi=8)
    runs = [bake_wavelet_field(v, f, opt, threads=th) for th in (1, 3)]
    assert runs[0].indices.tobytes() == runs[1].indices.tobytes()
    assert runs[0].values.tobytes() == runs[1].values.tobytes()
    assert runs[0].nbytes == opt.storage_bytes() == 3 * 5 * 8 * 64 * 8
    i, val = top_terms(np.array([[1.0, -1.0, 0.5, 1.0]]), 2)  # ties: the lower index first
    assert i.tolist() == [[0, 1]] and val.tolist() == [[1.0, -1.0]]
    for bad, name in (
        (dict(cube_size=12), "cube_size"),
        (dict(terms=0), "field_terms"),
        (dict(sub=9), "sub"),
        (dict(inner=2.0, outer=1.0), "inner"),
    ):
        with pytest.raises(ParameterError, match=name):
            WaveletFieldOptions(**{"cube_size": 8, "terms": 64, **bad}).check()


def test_resampling_kernel_and_numpy_give_the_same_bits():
    pytest.importorskip("numba")
    rng = np.random.default_rng(2)
    cubes = rng.random((40, 6 * 8 * 8))
    q, _ = np.linalg.qr(rng.normal(size=(40, 3, 3)))
    frames = q * np.sign(np.linalg.det(q))[:, None, None]  # proper rotations
    shrink = rng.uniform(0.5, 3.0, 40)
    cone = np.concatenate([rng.normal(size=(40, 3)), rng.uniform(-1.0, 1.0, (40, 1))], axis=1)
    cone[:, :3] /= np.linalg.norm(cone[:, :3], axis=1)[:, None]
    for c in (None, cone):
        a = resample_cubes(cubes, frames, 8, 2, shrink, backend="numba", cone=c)
        b = resample_cubes(cubes, frames, 8, 2, shrink, backend="numpy", cone=c)
        assert a.tobytes() == b.tobytes()
    # A turn by a quarter about +Y moves face px (glTF -X) onto pz and back, texel for texel at the face centres.
    quarter = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    c = rng.random((1, 6 * 8 * 8))
    there = resample_cubes(resample_cubes(c, quarter[None], 8), quarter.T[None], 8)
    assert np.allclose(there, c)


def _unfused(field, pts, rot, t):
    """O by the unfused path (the interpolated Haar cubes inverse-transformed, then resampled), nothing culled."""
    from prtkit.relight.wavelet_field import field_cubes

    local = (pts - t) @ rot
    shells, frames = field_cubes(field, local)
    m = np.einsum("ij,njk->nik", rot, frames)
    return sum(w[:, None] * resample_cubes(c, m, field.size, 2, k) for w, c, k in shells)


def test_blockers_below_the_horizon_or_far_are_culled_and_the_radiance_is_unchanged():
    """A ball under a floor's receivers (normal +Y) or far away is skipped per receiver (its O row all 0); the
    floor's radiance under a random light, with its cosine transfer written here, equals the unculled one; a ball
    above is not skipped and its fused look-up equals the unfused one; numba and numpy give the same bits."""
    v, f = _ball(2)
    n = 8
    field = bake_wavelet_field(v, f, WaveletFieldOptions(n, 6 * n * n, shells=3, inner=1.5, outer=4.0))
    rng = np.random.default_rng(5)
    pts = np.stack([rng.uniform(-1, 1, 12), np.zeros(12), rng.uniform(-1, 1, 12)], axis=1)
    up = np.tile([0.0, 1.0, 0.0], (12, 1))
    dirs, omega = wavelet.supersample(n, 4)
    cosine = (np.maximum(dirs[..., 1], 0.0) * omega).sum(-1).reshape(1, -1) / np.pi  # int max(0, n.w) dw / pi
    transfer = wavelet.cube_to_wavelet(np.repeat(cosine, 12, axis=0).reshape(12, 6, n, n))
    light = wavelet.cube_to_wavelet(rng.uniform(0.5, 60.0, (3, 6, n, n)))
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rot = rot * np.sign(np.linalg.det(rot))
    far = 5.0 * np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])  # beyond the last shell (2)
    zeroed = dataclasses.replace(field, values=field.values * np.array([1, 1, 0], np.float32)[:, None, None, None])
    for t, fld in ((np.array([0.0, -6.0, 0.0]), field), (far, zeroed)):
        culled = posed_cubes(fld, pts, rot, t, normals=up, tiny=False)
        assert not culled.any()  # every receiver skipped
        full = posed_cubes(fld, pts, rot, t, cull=False)
        got = shade_visible(light, 1.0 - culled, transfer, n)
        want = shade_visible(light, 1.0 - full, transfer, n)
        assert np.abs(got - want).max() < 1e-6
    # The approximate cull: the ball subtends under half a texel 40 away (its cap 5e-4 sr, a texel 0.02 sr)
    tiny = 40.0 * np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    assert not posed_cubes(field, pts, rot, tiny).any() and posed_cubes(field, pts, rot, tiny, tiny=False).any()
    above = np.array([0.2, 1.2, -0.1])
    near = posed_cubes(field, pts, rot, above, normals=up)
    assert (near.sum(axis=1) > 0).all()
    assert np.abs(posed_cubes(field, pts, rot, above, cull=False) - _unfused(field, pts, rot, above)).max() < 1e-12
    # Grazing: its cone dips below the horizon, where texels are not read; the shading does not see them.
    for t in (above, np.array([2.5, -0.6, 0.3])):
        horizon = posed_cubes(field, pts, rot, t, normals=up, tiny=False)
        plain = posed_cubes(field, pts, rot, t, tiny=False)
        assert (
            np.abs(
                shade_visible(light, 1.0 - horizon, transfer, n) - shade_visible(light, 1.0 - plain, transfer, n)
            ).max()
            < 1e-6
        )
    assert (plain != horizon).any()
    pytest.importorskip("numba")
    for t in (above, np.array([0.0, -6.0, 0.0]), np.array([2.5, -0.6, 0.3])):
        a = posed_cubes(field, pts, rot, t, normals=up, backend="numba")
        b = posed_cubes(field, pts, rot, t, normals=up, backend="numpy")
        assert a.tobytes() == b.tobytes()
