"""Precomputed shadow fields (Zhou et al. 2005): a sphere's closed-form cap, refinement, blockers over a floor
against an Embree bake of the same frame (beside the sphere sets), bit-identical bakes, the cache."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from scipy.special import eval_legendre

from meshes import grid_plane
from prtkit.errors import ParameterError
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.fields import (
    animate_fields,
    describe_fields,
    fields_cache_path,
    fields_npz,
    prepare_fields,
    shade_frame_fields,
)
from prtkit.kinds.dynamic.scene import prepare_scene, shade_frame
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights import constant
from prtkit.relight import relight
from prtkit.relight.shadow_field import field_occlusion, field_visibility, posed_occlusion
from prtkit.sh import eval_basis, rotate
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field, sample_points

BALL_R = 0.5


def cap_sh(axes, alpha, order):
    """SH (N, n^2) of the indicator of the cap of half-angle ``alpha`` (N,) about unit ``axes`` (N, 3), closed form.

    A zonal function about +axis has c_lm = sqrt(4 pi / (2l + 1)) z_l Y_lm(axis) with
    z_l = 2 pi N_l integral_{cos alpha}^1 P_l(t) dt and N_l = sqrt((2l + 1) / 4 pi), so
    c_lm = 2 pi I_l Y_lm(axis), with I_0 = 1 - cos alpha and I_l = (P_{l-1}(c) - P_{l+1}(c)) / (2l + 1).
    """
    c = np.cos(alpha)
    cols = [1.0 - c] + [(eval_legendre(l - 1, c) - eval_legendre(l + 1, c)) / (2 * l + 1) for l in range(1, order)]
    band = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    return 2.0 * np.pi * np.stack(cols, 1)[:, band] * eval_basis(axes, order)


def _ball():
    s = trimesh.creation.icosphere(3, radius=BALL_R)
    return np.asarray(s.vertices), np.asarray(s.faces)


def _sphere_error(field, pts):
    d = np.linalg.norm(pts, axis=1)
    ref = cap_sh(-pts / d[:, None], np.arcsin(np.minimum(1.0, BALL_R / d)), field.order)
    got = field_occlusion(field, pts)
    return float(np.sqrt(np.mean((got - ref) ** 2) / np.mean(ref**2))), float(np.abs(got - ref).max())


def test_sphere_field_reproduces_the_closed_form_cap():
    v, f = _ball()
    field = bake_occlusion_field(v, f, FieldOptions(order=4, shells=6, inner=1.2, outer=4.0, n_theta=9, n_phi=16))
    pts = sample_points(field.center, field.radii, 9, 16).reshape(-1, 3)
    rel, top = _sphere_error(field, pts)  # at the samples: the rays' quadrature and the facets alone
    print(f"sphere OOF at its samples: relative rms {rel:.4f}, max abs {top:.4f} (c_0 of a half sphere 3.54)")
    assert rel < 0.01 and top < 0.02
    # Beyond the last shell: the last shell's value times (r_S / r)^2, against the cap (c_0 ~ pi (r/d)^2 / sqrt(pi)).
    far = np.array([[0.0, 0.0, 10.0], [6.0, -4.0, 3.0]])
    rel_far, _ = _sphere_error(field, far)
    print(f"extrapolated to 5-8 bounding radii beyond the last shell: relative rms {rel_far:.4f}")
    # What is left is the cap's shape: the last shell's cap (14.5 degrees) is wider than the far one, so its
    # bands l >= 1 are a little weaker than Omega Y_lm; the DC term, the shadow's depth, scales exactly.
    assert rel_far < 0.08


def test_sphere_field_error_falls_as_shells_and_directions_are_refined():
    v, f = _ball()
    rng = np.random.default_rng(1)
    d = rng.uniform(0.6, 3.0, 400)
    u = rng.normal(size=(400, 3))
    pts = u / np.linalg.norm(u, axis=1)[:, None] * d[:, None]
    errs = []
    for shells, t, p in ((4, 5, 8), (6, 9, 16), (12, 17, 32)):
        opt = FieldOptions(order=4, shells=shells, inner=1.0, outer=8.0, n_theta=t, n_phi=p, rays=128)
        errs.append(_sphere_error(bake_occlusion_field(v, f, opt), pts)[0])
    print("sphere OOF between samples, relative rms (4 x 5 x 8, 6 x 9 x 16, 12 x 17 x 32):", np.round(errs, 4))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.05


def _cells_mesh(cells, size):
    """A closed mesh of the union of grid cells (their outer faces, wound outward), centred on its box."""
    cells = {tuple(c) for c in cells}
    quads = []
    for c in cells:
        for ax in range(3):
            for sgn in (-1, 1):
                nb = list(c)
                nb[ax] += sgn
                if tuple(nb) in cells:
                    continue
                a1, a2 = [a for a in range(3) if a != ax]
                p0 = np.array(c, float)
                p0[ax] += sgn > 0
                p1, p3 = p0.copy(), p0.copy()
                p1[a1] += 1
                p3[a2] += 1
                p2 = p1 + p3 - p0
                if np.cross(p1 - p0, p2 - p0)[ax] * sgn < 0:
                    p1, p3 = p3, p1
                quads.append([p0, p1, p2, p3])
    q = np.array(quads) * np.asarray(size)
    v, inv = np.unique(q.reshape(-1, 3).round(9), axis=0, return_inverse=True)
    idx = inv.reshape(-1, 4)
    return v - 0.5 * (v.min(0) + v.max(0)), np.vstack([idx[:, [0, 1, 2]], idx[:, [0, 2, 3]]])


def _box(extents):
    b = trimesh.creation.box(extents=extents)
    return np.asarray(b.vertices), np.asarray(b.faces)


def _quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


SHAPES = {
    "plate": lambda: _box((1.2, 0.06, 1.2)),
    "box": lambda: _box((1.0, 0.5, 1.0)),
    "L-block": lambda: _cells_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], (0.4, 0.4, 0.8)),
}
#: (bound on the fields' rms, on their max abs error) per shape under constant light 1.
BOUNDS = {"plate": (0.03, 0.08), "box": (0.03, 0.15), "L-block": (0.03, 0.25)}
TEST_FIELD = FieldOptions(order=4, shells=10, n_theta=13, n_phi=24, rays=128)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_moving_blocker_over_a_floor_against_an_embree_bake_of_each_frame(tmp_path, shape):
    v, f = SHAPES[shape]()
    plane = grid_plane(24, 3.0)
    times = np.array([0.0, 1.0])
    keys_t = [[0.2, 0.55, -0.1], [-0.3, 0.7, 0.2]]
    keys_r = [_quat((1, 0, 0.3), 25), _quat((0.2, 1, 0.5), 60)]
    path = tmp_path / f"{shape}.glb"
    path.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
                NodeSpec(shape, v, f, color=(1, 1, 1), times=times, translations=keys_t, rotations=keys_r),
            ]
        )
    )
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=4, cache=False)
    fields = prepare_fields(ps, TEST_FIELD, cache=False)
    assert fields[0] is None and fields[1] is not None  # the open floor casts nothing, as with spheres
    light = constant(1.0, 4)
    n = plane.n_vertices
    frames = animate_fields(ps, fields, light, times)
    for k, t in enumerate(times):
        m = ps.scene.world_matrices(float(t))[1]
        posed = finish_mesh(shape, v @ m[:3, :3].T + m[:3, 3], f)
        ref_bake = bake_mesh(plane, BakeOptions(mode="shadowed", order=4, rays=4096), blockers=[posed])
        ref = relight(ref_bake.transfer, light)[:, 0]
        by_fields = frames.radiance[k, :n, 0]
        by_spheres = shade_frame(ps, light, float(t))[0][:n, 0]
        e_f = float(np.sqrt(np.mean((by_fields - ref) ** 2)))
        e_s = float(np.sqrt(np.mean((by_spheres - ref) ** 2)))
        print(
            f"{shape} t={t:.0f}: floor rms against Embree: fields {e_f:.4f} (max {np.abs(by_fields - ref).max():.3f}),"
            f" 4 spheres {e_s:.4f} (max {np.abs(by_spheres - ref).max():.3f}); shadow depth {1 - ref.min():.2f}"
        )
        rms_bound, max_bound = BOUNDS[shape]
        assert e_f < rms_bound and np.abs(by_fields - ref).max() < max_bound
        assert e_f < e_s
        if shape == "plate":
            assert e_s > 0.1  # the case shadow fields are for: spheres cannot be thin
        single, _ = shade_frame_fields(ps, fields, light, float(t))
        assert np.array_equal(single, frames.radiance[k])


def test_field_bytes_do_not_depend_on_threads_or_blocks():
    v, f = SHAPES["L-block"]()
    opt = FieldOptions(order=4, shells=4, n_theta=7, n_phi=12, rays=96)
    runs = [
        bake_occlusion_field(v, f, opt, threads=th, block_points=bp) for th, bp in ((1, None), (2, 7), (3, 50), (1, 1))
    ]
    blobs = {fields_npz({"k": r}) for r in runs}
    assert len(blobs) == 1 and all(r.coeffs.tobytes() == runs[0].coeffs.tobytes() for r in runs)


def test_posed_lookup_rotates_with_the_blocker():
    v, f = SHAPES["plate"]()
    field = bake_occlusion_field(v, f, FieldOptions(order=4, shells=6, n_theta=9, n_phi=16, rays=64))
    r = trimesh.transformations.rotation_matrix(0.7, [0.3, 1.0, -0.2])[:3, :3]
    t, s = np.array([0.1, 2.0, -0.3]), 1.5
    pts = np.random.default_rng(0).normal(size=(20, 3))
    local = (pts - t) @ r / s
    want = np.stack([rotate(o, r) for o in field_occlusion(field, local)])
    assert np.allclose(posed_occlusion(field, pts, r, t, s), want)
    # V = 1 - O for one blocker; two blockers multiply (a far second blocker changes little).
    one = field_visibility(pts, [(field, r, t, s)], 4)
    assert np.allclose(one[:, 1:], -want[:, 1:]) and np.allclose(one[:, 0], np.sqrt(4 * np.pi) - want[:, 0])
    two = field_visibility(pts, [(field, r, t, s), (field, np.eye(3), np.array([40.0, 0, 0]), 1.0)], 4)
    assert np.abs(two - one).max() < 0.02
    assert np.array_equal(field_visibility(pts, [], 4)[:, 0], np.full(20, np.sqrt(4 * np.pi)))


def test_cache_shares_one_field_between_instances_and_checks_what_it_reads(tmp_path, capsys):
    v, f = _box((0.6, 0.3, 0.6))
    plane = grid_plane(4, 3.0)
    path = tmp_path / "two.glb"
    specs = [NodeSpec("floor", plane.positions, plane.faces)]
    specs += [NodeSpec(f"box{i}", v, f, translation=(x, 0.6, 0)) for i, x in enumerate((-0.8, 0.8))]
    path.write_bytes(scene_glb(specs))
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=1, cache=False)
    opt = FieldOptions(order=4, shells=4, n_theta=5, n_phi=8, rays=32)
    first = prepare_fields(ps, opt)
    assert ps.stats["fields"] == "miss" and first[1] is first[2]  # two instances, one field
    info = describe_fields(first)
    assert info["fields"] == 1 and info["instances"] == 2 and info["bytes"] == 4 * 5 * 8 * 16 * 4
    again = prepare_fields(ps, opt)
    assert ps.stats["fields"] == "hit" and again[1].coeffs.tobytes() == first[1].coeffs.tobytes()
    cp = fields_cache_path(path)
    cp.write_bytes(cp.read_bytes()[:-40])  # truncated: a miss with one line of warning, baked again
    capsys.readouterr()
    third = prepare_fields(ps, opt)
    err = capsys.readouterr().err
    assert ps.stats["fields"] == "miss" and err.count("\n") == 1 and "baking the shadow fields again" in err
    assert third[1].coeffs.tobytes() == first[1].coeffs.tobytes()
    with pytest.raises(ParameterError, match="order"):
        prepare_fields(ps, FieldOptions(order=3))
    with pytest.raises(ParameterError, match="rays"):
        FieldOptions(rays=3).check()


def test_animate_blockers_fields_from_the_cli(tmp_path):
    """``prtkit animate --shadows fields``: the plate's shadow on the floor at frame 0 against an Embree bake of
    that frame written here; the sphere-set default is much further off; what fields cannot do is refused."""
    import subprocess
    import sys

    import children

    v, f = SHAPES["plate"]()
    plane = grid_plane(16, 3.0)
    times, keys_t, keys_r = np.array([0.0, 1.0]), [[0.2, 0.55, -0.1], [-0.3, 0.7, 0.2]], [_quat((1, 0, 0.3), 25)] * 2
    scene = tmp_path / "plate.glb"
    scene.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
                NodeSpec("plate", v, f, color=(1, 1, 1), times=times, translations=keys_t, rotations=keys_r),
            ]
        )
    )

    def prtkit(*args):
        proc = children.start([sys.executable, "-m", "prtkit", *map(str, args)], stderr=subprocess.PIPE, text=True)
        _, err = proc.communicate(timeout=300)
        return proc.returncode, err

    assert prtkit("light", "--constant", "1", "--order", "4", "-o", tmp_path / "l.json", "-q")[0] == 0
    common = [scene, "--light", tmp_path / "l.json", "--order", "4", "--mode", "unshadowed", "--frames", "2", "-q"]
    for blockers in ("fields", "spheres"):
        rc, err = prtkit("animate", *common, "--shadows", blockers, "-o", tmp_path / f"{blockers}.npz")
        assert rc == 0, err
    m = trimesh.transformations.quaternion_matrix([keys_r[0][3], *keys_r[0][:3]])[:3, :3]
    posed = finish_mesh("plate", v @ m.T + keys_t[0], f)
    ref_bake = bake_mesh(plane, BakeOptions(mode="shadowed", order=4, rays=4096), blockers=[posed])
    ref = relight(ref_bake.transfer, constant(1.0, 4))[:, 0]
    err = {}
    for blockers in ("fields", "spheres"):
        got = np.load(tmp_path / f"{blockers}.npz")["radiance"][0, : plane.n_vertices, 0]
        err[blockers] = float(np.sqrt(np.mean((got - ref) ** 2)))
    assert err["fields"] < 0.03 < 0.1 < err["spheres"], err
    rc, err_line = prtkit("animate", *common, "--shadows", "fields", "--exact", "-o", tmp_path / "x.npz")
    assert rc == 2 and err_line.count("\n") == 1 and "--exact: applies to --shadows spheres" in err_line
    assert not (tmp_path / "x.npz").exists()
    # -o OUT.glb: the scene for prtkit view shadows with the fields themselves (the page's worker looks them up).
    rc, err = prtkit("animate", *common[:-3], "--shadows", "fields", "-q", "-o", tmp_path / "v.glb")
    assert rc == 0, err
    from prtkit.kinds.registry import describe, kind_of

    assert kind_of(tmp_path / "v.glb").name == "dynamic"
    assert describe(tmp_path / "v.glb")["method"] == "fields"
