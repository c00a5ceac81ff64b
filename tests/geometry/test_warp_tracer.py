"""The Warp tracer (prtkit.geometry.warp_raycast) on Warp's CPU device, against Embree and brute force.

Ray by ray: visibility, closest prim, barycentrics and distance agree with Embree except at
float32 edge cases (rays through a shared edge); hit points rebuilt from (prim, u, v) lie on
the ray (the barycentric convention); a bake traced by Warp equals Embree's bake statistically.
Warp compiles its two kernels on first use (cached by Warp afterwards).
"""

from __future__ import annotations

import numpy as np
import pytest

from meshes import assert_hits_agree, grid_plane, icosphere, random_rays, ray_triangle_hits, two_spheres_over_a_plane
from prtkit.errors import PrtkitError
from prtkit.geometry import RayScene, combine, finish_mesh
from prtkit.geometry.warp_raycast import WarpScene, check_device, make_ray_scene
from prtkit.transfer import BakeOptions, bake_diffuse

pytest.importorskip("warp")


@pytest.fixture(scope="module")
def scene():
    return two_spheres_over_a_plane()


def test_device_names():
    assert [check_device(d) for d in ("cpu", "cuda", "cuda:1", "warp-cpu")] == ["cpu", "cuda", "cuda:1", "warp-cpu"]
    for bad in ("gpu", "cuda:", "CPU", "cuda:x"):
        with pytest.raises(ValueError, match="device"):
            check_device(bad)
    with pytest.raises(ValueError, match="device"):
        BakeOptions(device="gpu").check()
    assert isinstance(make_ray_scene(np.eye(3), np.array([[0, 1, 2]]), "cpu"), RayScene)


def test_visibility_agrees_with_embree_and_brute_force(scene):
    positions, faces = scene
    o, d = random_rays(4000, 1)
    warp_scene = make_ray_scene(positions, faces, "warp-cpu")
    assert isinstance(warp_scene, WarpScene)
    got = warp_scene.occluded(o, d)
    embree = RayScene(positions, faces).occluded(o, d)
    brute = ray_triangle_hits(o.astype(float), d.astype(float), positions[faces[:-1]])
    assert 0.2 < got.mean() < 0.8  # the rays see both hits and misses
    assert np.sum(got != embree) <= 2  # edge-grazing rays at most
    assert np.sum(got != brute) <= 2
    # A finite tfar: occluders beyond it do not count.
    tfar = np.full(len(o), 0.3, np.float32)  # per ray (a scalar broadcasts the same)
    near = warp_scene.occluded(o, d, tfar)
    assert np.sum(near != RayScene(positions, faces).occluded(o, d, tfar)) <= 2
    assert np.sum(near != RayScene(positions, faces).occluded(o, d, 0.3)) <= 2
    assert near.sum() < got.sum()


def test_closest_hits_agree_with_embree(scene):
    positions, faces = scene
    o, d = random_rays(4000, 2)
    prim, u, v, t = make_ray_scene(positions, faces, "warp-cpu").intersect(o, d)
    ep, eu, ev, et = RayScene(positions, faces).intersect(o, d)
    assert_hits_agree((prim, u, v, t), (ep, eu, ev, et), positions, faces, o, d)
    assert np.all(np.isinf(et[prim < 0])) or np.all(t[prim < 0] >= et[prim < 0].min())


def test_empty_inputs_and_a_scene_of_degenerate_faces():
    s = WarpScene(np.zeros((3, 3)), np.array([[0, 1, 2]]), "cpu")
    o, d = random_rays(5, 3)
    assert not s.occluded(o, d).any()
    assert np.all(s.intersect(o, d)[0] == -1)
    assert s.occluded(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)


@pytest.mark.parametrize("mode", ("shadowed", "interreflected"))
def test_bake_with_warp_agrees_with_embree(mode):
    # The same seeded rays through both tracers: transfer equal up to the rare edge-case ray.
    meshes = [icosphere(2, 0.5, (0, 0.5, 0)), grid_plane(8, 3.0)]
    positions, faces, _ = combine(meshes)
    mesh = finish_mesh("scene", positions, faces)
    opts = dict(mode=mode, order=3, rays=64, bounces=1, seed=4)
    ref = bake_diffuse(mesh, BakeOptions(**opts)).transfer
    got = bake_diffuse(mesh, BakeOptions(**opts, device="warp-cpu")).transfer
    rms = np.sqrt(np.mean((got - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    assert rms < 2e-3, rms
    from prtkit.kinds.sh.build import bake_mesh

    assert bake_mesh(mesh, BakeOptions(**opts, device="warp-cpu")).meta["tracer"] == "warp-cpu"
    assert "tracer" not in bake_mesh(mesh, BakeOptions(**opts)).meta
    # A different seed is a different estimate: the tracers agree far better than two seeds do.
    other = bake_diffuse(mesh, BakeOptions(**{**opts, "seed": 5})).transfer
    assert np.sqrt(np.mean((other - ref) ** 2)) / np.sqrt(np.mean(ref**2)) > 10 * rms


def test_cuda_without_a_gpu_is_a_one_line_error():
    import warp as wp

    if wp.is_cuda_available():
        pytest.skip("this machine has a CUDA GPU")
    with pytest.raises(PrtkitError, match="no CUDA GPU"):
        make_ray_scene(np.eye(3), np.array([[0, 1, 2]]), "cuda")


def test_cli_device_flag(tmp_path):
    from hostile import assert_refused, run_prtkit
    from prtkit.kinds.registry import load_bake

    src = tmp_path / "scene.obj"
    meshes = [icosphere(1, 0.5, (0, 0.5, 0)), grid_plane(4, 3.0)]
    positions, faces, _ = combine(meshes)
    src.write_text(
        "".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in positions)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
    )
    out = tmp_path / "gpu.npz"
    assert_refused(run_prtkit(["bake", src, "-o", out, "--device", "gpu"]), tmp_path, [out], "--device")
    import warp as wp

    if not wp.is_cuda_available():
        assert_refused(run_prtkit(["bake", src, "-o", out, "--device", "cuda"]), tmp_path, [out], "no CUDA GPU")
    ref = tmp_path / "cpu.npz"
    for device, path in (("warp-cpu", out), ("cpu", ref)):
        r = run_prtkit(["bake", src, "-o", path, "--rays", "32", "--device", device, "--quiet"], memory=1 << 36)
        assert r.returncode == 0, r.stderr
    a, b = load_bake(out).transfer, load_bake(ref).transfer
    assert np.sqrt(np.mean((a - b) ** 2)) < 2e-3 * np.sqrt(np.mean(b**2))
