"""prtkit's compiled per-ray loops (prtkit.geometry.embree_loops) against embreex, brute force and numpy.

The loops cast through Embree's C API on embreex's own scene build, so every answer must be embreex's bit
for bit: visibility, closest prim, barycentrics and distance, ray by ray, for contiguous and strided rays.
The rays they make from vertex frames must be the numpy formula's bits (:meth:`Tracer.rays` without the
loops), and every bake traced through them must have the bytes of the same bake through embreex
(``PRTKIT_NATIVE=0``).  Independent references: embreex itself, Möller–Trumbore in the test helpers.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from meshes import grid_plane, icosphere, random_rays, ray_triangle_hits, two_spheres_over_a_plane
from prtkit import sh
from prtkit.geometry import RayScene, combine, embree_loops, finish_mesh, ray_epsilon
from prtkit.geometry.raycast import point_hits
from prtkit.geometry.texels import rasterize_texels
from prtkit.kinds.probes import bake_probes
from prtkit.transfer import (
    BakeOptions,
    GlossyMaterial,
    Tracer,
    bake_diffuse,
    bake_glossy,
    hemisphere_pattern,
    vertex_frames,
)
from prtkit.transfer.texels import bake_texels


@pytest.fixture(scope="module")
def scene():
    return two_spheres_over_a_plane()


def _embreex(monkeypatch, positions, faces):
    monkeypatch.setenv("PRTKIT_NATIVE", "0")
    s = RayScene(positions, faces)
    monkeypatch.delenv("PRTKIT_NATIVE")
    assert s.loops is None
    return s


def test_the_loops_are_built_and_chosen(scene, monkeypatch):
    # make test installs the package with setup.py's extension: a silent fallback would hide a 10-25 % loss.
    assert embree_loops.library_file() is not None, "prtkit's compiled ray loops were not built (setup.py)"
    assert RayScene(*scene).loops is not None and RayScene(*scene).strided_rays
    monkeypatch.setenv("PRTKIT_NATIVE", "0")
    assert embree_loops.loops() is None and RayScene(*scene).loops is None


def test_hits_are_embreex_bit_for_bit(scene, monkeypatch):
    positions, faces = scene
    native, plain = RayScene(positions, faces), _embreex(monkeypatch, positions, faces)
    o, d = random_rays(30000, 7)
    occ = native.occluded(o, d)
    assert 0.2 < occ.mean() < 0.8
    assert np.array_equal(occ, plain.occluded(o, d))
    brute = ray_triangle_hits(o.astype(float), d.astype(float), positions[faces[:-1]])
    assert np.sum(occ != brute) <= 3  # edge-grazing rays only
    t = np.random.default_rng(1).uniform(0.05, 2.0, len(o)).astype(np.float32)
    assert np.array_equal(native.occluded(o, d, t), plain.occluded(o, d, t))
    prim, u, v, dist = native.intersect(o, d, t)
    ep, eu, ev, et = plain.intersect(o, d, t)
    hit = ep >= 0
    assert np.array_equal(prim, ep) and hit.any() and not hit.all()
    for a, b in ((u, eu), (v, ev), (dist, et)):
        assert np.array_equal(a[hit], b[hit])  # the same floats
    assert np.array_equal(dist[~hit], t[~hit]) and np.all(u[~hit] == 0)
    # Strided views of planar buffers (what the tracer hands over) and two threads: the same answers.
    planes = np.ascontiguousarray(np.stack([o.T, d.T]))
    assert np.array_equal(native.occluded(planes[0].T, planes[1].T, threads=2), occ)
    assert np.array_equal(native.intersect(planes[0].T, planes[1].T, t, threads=2)[0], prim)


def _tracer(scene_obj, n=300, rays=64, seed=3, tfar=None):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1.5, 1.5, (n, 3)) + [0, 0.8, 0]  # random_rays' box, around the scene
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    a, b, g = vertex_frames(normals, seed)
    frames = sh.euler_yxy_matrix(a, b, g)
    return Tracer(scene_obj, points, normals, frames, hemisphere_pattern(rays, seed), 1e-3, tfar)


@pytest.mark.parametrize("tfar", (None, 0.4))
def test_rays_made_in_the_loops_are_the_numpy_rays(scene, monkeypatch, tfar):
    native, plain = RayScene(*scene), _embreex(monkeypatch, *scene)
    fused, ref = _tracer(native, tfar=tfar), _tracer(plain, tfar=tfar)
    assert fused._loops is not None and ref._loops is None
    o, d = fused.rays(20, 260)  # written by the C loop
    ro, rd = ref.rays(20, 260)  # numpy's three products and two adds
    assert o.tobytes() == ro.tobytes() and d.tobytes() == rd.tobytes()
    vis = fused.visibility(20, 260)
    assert vis.dtype == bool and vis.shape == (240, 64) and 0.05 < vis.mean() < 0.95
    assert np.array_equal(vis, ref.visibility(20, 260))
    code = fused.facing(20, 260)
    assert set(np.unique(code)) <= {0, 1, 2} and (code == 1).any() and (code == 2).any()
    assert np.array_equal(code, ref.facing(20, 260))
    # The independent reading of the codes: embreex's closest prim and the face normal's sign.
    prim = plain.intersect(ro, rd, tfar)[0]
    n = plain.face_normal[np.maximum(prim, 0)]
    front = np.einsum("ij,ij->i", n, rd.astype(float)) < 0
    assert np.array_equal(code.reshape(-1), np.where(prim < 0, 0, np.where(front, 1, 2)))


def test_bad_arguments_name_the_parameter(scene):
    loops = RayScene(*scene).loops
    o, d = random_rays(10, 1)
    t = np.full(10, np.inf, np.float32)
    with pytest.raises(ValueError, match="float32"):
        loops.occluded(o.astype(float), d, t)
    with pytest.raises(ValueError, match="tfar"):
        loops.occluded(o, d, t[:5])
    tr = _tracer(RayScene(*scene))
    with pytest.raises(ValueError, match="origins/frames"):
        loops.frame_occluded(tr.origins, tr.frames, tr.pattern, 0, 10**6, np.inf)
    with pytest.raises(ValueError, match="normals"):
        loops.frame_facing(tr.origins, tr.frames, tr.pattern, np.zeros((3, 3), np.float32), 0, 1, np.inf)
    with pytest.raises(ValueError, match="rays"):
        loops.frame_rays(tr.origins, tr.frames, tr.pattern, 0, 2, np.empty((3, 3), np.float32), np.empty((3, 3)))


def test_loops_keep_their_scene_and_refuse_a_closed_one(scene):
    # The loops hold the Embree scene: a RayScene dropped while its loops are kept must not free it (they
    # traced a freed BVH: wrong answers, then a crash), and a closed scene is refused, not traced.
    o, d = random_rays(20000, 4)
    t = np.full(len(o), np.inf, np.float32)
    ref = _embreex_plain(scene).occluded(o, d)
    loops = RayScene(*scene).loops
    gc.collect()
    others = [RayScene(scene[0] * 3 + 7, scene[1]) for _ in range(3)]  # memory a freed scene would reuse
    assert np.array_equal(loops.occluded(o, d, t), ref) and others
    s = RayScene(*scene)
    kept = s.loops
    s._scene.close()
    with pytest.raises(ValueError, match="closed"):
        kept.occluded(o, d, t)


def _embreex_plain(scene):
    mp = pytest.MonkeyPatch()
    try:
        return _embreex(mp, *scene)
    finally:
        mp.undo()


def test_fortran_order_inputs_and_no_tfar(scene, monkeypatch):
    # A mesh's arrays may come in Fortran order (finish_mesh keeps them): the loops get C-order copies, and
    # trace what embreex traces.  tfar None is no limit, as in Tracer (np.float32(None) would be NaN).
    plain = _embreex(monkeypatch, *scene)
    rng = np.random.default_rng(5)
    p, n = rng.uniform(-1.5, 1.5, (40, 3)) + [0, 0.8, 0], np.tile([0.0, 1, 0], (40, 1))
    frames, pattern = np.tile(np.eye(3), (40, 1, 1)), hemisphere_pattern(32, 5)
    fused = Tracer(RayScene(*scene), np.asfortranarray(p), np.asfortranarray(n), frames, pattern, 1e-3, None)
    ref = Tracer(plain, p, n, frames, pattern, 1e-3, None)
    vis = fused.visibility(0, 40)
    assert np.array_equal(vis, ref.visibility(0, 40)) and 0 < vis.mean() < 1
    got = fused._loops.frame_occluded(fused.origins, fused.frames, fused.pattern, 0, 40, None)
    assert np.array_equal(got, vis)


def _probe_arrays(bake):
    parts = (bake.transfer, bake.positions, bake.valid, bake.moved, bake.back_fraction, bake.mean_distance, bake.depth)
    return np.concatenate([np.asarray(a, np.float64).ravel() for a in parts])


def test_point_hits_are_the_numpy_hits(scene, monkeypatch):
    """Rays from points along shared directions (the probe tracer's): made and cast in the C loop, against the
    rays repeated and tiled in numpy and cast by embreex, and the back test against the face normal's sign."""
    native, plain = RayScene(*scene), _embreex(monkeypatch, *scene)
    points, _ = random_rays(40, 4)
    _, dirs = random_rays(300, 5)
    got = point_hits(native, points, dirs, 0.9)
    ref = point_hits(plain, points, dirs, 0.9)
    for a, b in zip(got, ref):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    prim, back = ref[0], ref[4]
    o, d = np.repeat(points, len(dirs), axis=0), np.tile(dirs, (len(points), 1))
    assert np.array_equal(prim, plain.intersect(o, d, 0.9)[0]) and 0.05 < (prim >= 0).mean() < 0.95
    n = plain.face_normal[np.maximum(prim, 0)]
    assert np.array_equal(back, (prim >= 0) & (np.einsum("ij,ij->i", n, d.astype(float)) > 0)) and back.any()


def _scene_mesh():
    positions, faces, _ = combine([icosphere(2, 0.5, (0, 0.5, 0)), grid_plane(6, 3.0)])
    return finish_mesh("scene", positions, faces)


@pytest.mark.parametrize(
    "bake",
    (
        lambda m: bake_diffuse(m, BakeOptions(mode="shadowed", order=3, rays=64, seed=2, threads=2)).transfer,
        lambda m: bake_diffuse(m, BakeOptions(mode="interreflected", order=3, rays=32, bounces=1)).transfer,
        lambda m: bake_glossy(m, GlossyMaterial(), BakeOptions(order=3, rays=32, threads=2)).transfer,
        lambda m: (
            bake_texels(
                m, rasterize_texels(m.positions, m.normals, m.faces, m.uvs, (32, 32)), BakeOptions(order=3, rays=32)
            ).transfer
        ),
        lambda m: _probe_arrays(bake_probes(m, (3, 2, 3), order=3, rays=64)),
        lambda m: _probe_arrays(bake_probes(m, (2, 2, 2), order=2, rays=32, mode="interreflected", surface_rays=16)),
    ),
    ids=("shadowed", "interreflected", "glossy", "texels", "probes", "probes-interreflected"),
)
def test_bakes_have_embreex_bytes(monkeypatch, bake):
    mesh = _scene_mesh()
    p = mesh.positions
    uvs = (p[:, [0, 2]] - p[:, [0, 2]].min(0)) / np.ptp(p[:, [0, 2]], axis=0).max()
    mesh = finish_mesh("scene", p, mesh.faces, uvs=uvs)
    assert RayScene(mesh.positions, mesh.faces).loops is not None
    got = np.asarray(bake(mesh))
    monkeypatch.setenv("PRTKIT_NATIVE", "0")
    ref = np.asarray(bake(mesh))
    assert got.tobytes() == ref.tobytes()
    assert np.ptp(ref) > 0 and ray_epsilon(1.0) > 0


def test_point_hits_back_test_is_the_ordered_float64_sum(monkeypatch):
    """The back test is (n0 d0 + n1 d1) + n2 d2 > 0 in float64, that order, in the C loop and in numpy: face
    normals made so that only that order and type decide.  n = (d1, -d0, c): n0 d0 + n1 d1 is exactly 0 (two
    equal exact products of float32 values), so the sum is c d2 in the written order, but 0 summed
    n0 d0 + (n1 d1 + n2 d2) for a tiny c d2, and 0 in float32; c = 0 tells > 0 from >= 0."""
    plane = grid_plane(6, 3.0)
    tri = plane.positions[plane.faces]
    d = np.array([[0.3, -0.8, 0.52]], np.float32)
    points = (tri.mean(1) - d.astype(float)).astype(np.float32)  # ray k hits face k at its centroid
    d0, d1, d2 = (float(x) for x in d[0])
    kinds = np.arange(len(plane.faces)) % 4
    c = np.choose(kinds, [1e-300 / d2, 0.0, -1e-300 / d2, 0.0])
    normals = np.stack([np.full(len(c), d1), np.full(len(c), -d0), c], 1)
    normals[kinds == 3] = np.random.default_rng(2).normal(size=((kinds == 3).sum(), 3))  # any sign
    want = [(n0 * d0 + n1 * d1) + n2 * d2 > 0 for n0, n1, n2 in normals.tolist()]  # Python floats: IEEE doubles
    monkeypatch.setattr(RayScene, "face_normal", normals)
    native, plain = RayScene(plane.positions, plane.faces), _embreex(monkeypatch, plane.positions, plane.faces)
    for s in (native, plain):
        prim, _, _, _, back = point_hits(s, points, d)
        assert np.array_equal(prim, np.arange(len(plane.faces)))
        assert back.tolist() == want and back[kinds == 0].all() and not back[kinds == 1].any()


def test_a_library_built_from_an_older_c_file_is_not_used(scene, monkeypatch):
    """An editable install not rebuilt since embree_rays.c gained a function: the library lacks it, so the
    loops are not used (a warning; embreex casts, the same answers) instead of every RayScene failing."""
    import ctypes.util

    libm = ctypes.util.find_library("m")
    if libm is None:
        pytest.skip("no C math library to stand in for an old build")
    monkeypatch.setattr(embree_loops, "library_file", lambda: libm)
    monkeypatch.setattr(embree_loops, "_STATE", {})
    with pytest.warns(RuntimeWarning, match="prtkit_occluded"):
        assert embree_loops.loops() is None
    s = RayScene(*scene)
    o, d = random_rays(2000, 3)
    assert s.loops is None and np.array_equal(s.occluded(o, d), _embreex(monkeypatch, *scene).occluded(o, d))


def test_the_loops_refuse_normals_shorter_than_the_faces(scene):
    s = RayScene(*scene)
    o, d = random_rays(10, 3)
    with pytest.raises(ValueError, match="normals"):
        s.loops.point_hits(o, d, np.ascontiguousarray(s.face_normal[:-1]), None)


@pytest.mark.parametrize("native", ("1", "0"))
def test_bake_json_names_what_cast_the_rays(tmp_path, monkeypatch, capsys, native):
    from prtkit.cli import main

    monkeypatch.setenv("PRTKIT_NATIVE", native)
    mesh = _scene_mesh()
    src = tmp_path / "scene.ply"
    import trimesh

    trimesh.Trimesh(mesh.positions, mesh.faces, process=False).export(src)
    capsys.readouterr()
    assert main(["bake", str(src), "-o", str(tmp_path / "b.npz"), "--rays", "8", "--order", "2", "--json", "-q"]) == 0
    report = __import__("json").loads(capsys.readouterr().out)
    assert report["tracer"] == ("embree/prtkit-loops" if native == "1" else "embree/embreex")
