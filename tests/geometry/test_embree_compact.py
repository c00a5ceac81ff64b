"""The compact Embree scene (prtkit.geometry.embree_compact) against embreex and brute force.

RayScene uses it by itself from COMPACT_FACES faces (large meshes, a third of the
memory); here it is forced on small scenes, traced by prtkit's compiled loops and by
numba's.  Ray by ray: visibility, closest prim, barycentrics and distance agree with
embreex (the same library, another BVH) and with Möller–Trumbore written in the test
helpers; a bake traced through it equals the embreex bake up to the rare edge-case ray.
"""

from __future__ import annotations

import numpy as np
import pytest

from meshes import assert_hits_agree, grid_plane, icosphere, random_rays, ray_triangle_hits, two_spheres_over_a_plane
from prtkit.geometry import RayScene, combine, embree_compact, embree_loops, finish_mesh, raycast
from prtkit.transfer import BakeOptions, bake_diffuse


@pytest.fixture(scope="module")
def scene():
    return two_spheres_over_a_plane()


@pytest.fixture(autouse=True, params=("compiled loops", "numba loops"))
def loops(request, monkeypatch):
    """Every test twice: the compact scene traced by prtkit's compiled loops, and by numba's (no loops built)."""
    if request.param == "numba loops":
        monkeypatch.setattr(embree_loops, "loops", lambda: None)
    elif embree_loops.loops() is None:
        pytest.fail("prtkit's compiled ray loops are not built (setup.py; make test installs them)")
    return request.param


def test_visibility_agrees_with_embreex_and_brute_force(scene):
    positions, faces = scene
    o, d = random_rays(4000, 1)
    compact = RayScene(positions, faces, compact=True)
    assert compact.compact and not RayScene(positions, faces).compact
    got = compact.occluded(o, d)
    brute = ray_triangle_hits(o.astype(float), d.astype(float), positions[faces[:-1]])
    assert 0.2 < got.mean() < 0.8  # the rays see both hits and misses
    assert np.sum(got != RayScene(positions, faces, compact=False).occluded(o, d)) <= 2  # edge-grazing rays
    assert np.sum(got != brute) <= 2
    # A finite tfar, per ray or scalar: occluders beyond it do not count.
    near = compact.occluded(o, d, np.full(len(o), 0.3, np.float32))
    assert np.sum(near != RayScene(positions, faces, compact=False).occluded(o, d, 0.3)) <= 2
    assert np.array_equal(near, compact.occluded(o, d, 0.3))
    assert near.sum() < got.sum()
    # Threads split the batch: the same answers.
    big_o, big_d = random_rays(20000, 5)
    assert np.array_equal(compact.occluded(big_o, big_d, threads=1), compact.occluded(big_o, big_d, threads=2))


def test_closest_hits_agree_with_embreex(scene):
    positions, faces = scene
    o, d = random_rays(4000, 2)
    prim, u, v, t = RayScene(positions, faces, compact=True).intersect(o, d)
    ep, eu, ev, et = RayScene(positions, faces, compact=False).intersect(o, d)
    assert_hits_agree((prim, u, v, t), (ep, eu, ev, et), positions, faces, o, d)
    assert np.all(np.isinf(t[prim < 0])) and np.all(u[prim < 0] == 0)  # a miss keeps tfar


def test_buffers_are_shared_and_inputs_untouched(scene):
    positions, faces = scene
    before = positions.copy(), faces.copy()
    s = RayScene(positions, faces, compact=True)
    assert s.positions.dtype == np.float32 and s.faces.dtype == np.int32
    np.testing.assert_array_equal(s.positions, positions.astype(np.float32))
    np.testing.assert_array_equal(s.faces, faces)
    assert np.array_equal(positions, before[0]) and np.array_equal(faces, before[1])
    assert s.occluded(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)
    assert s.intersect(np.zeros((0, 3)), np.zeros((0, 3)))[0].shape == (0,)
    # Only degenerate faces: nothing is ever hit.
    flat = RayScene(np.zeros((3, 3)), np.array([[0, 1, 2]]), compact=True)
    o, d = random_rays(50, 3)
    assert not flat.occluded(o, d).any() and np.all(flat.intersect(o, d)[0] == -1)


def test_chosen_by_size(monkeypatch, scene):
    positions, faces = scene
    assert raycast.COMPACT_FACES > len(faces)
    monkeypatch.setattr(raycast, "COMPACT_FACES", len(faces))
    assert RayScene(positions, faces).compact
    assert not RayScene(positions, faces[:-1]).compact


@pytest.mark.parametrize("mode", ("shadowed", "interreflected"))
def test_bake_through_the_compact_scene_agrees_with_embreex(monkeypatch, mode):
    meshes = [icosphere(2, 0.5, (0, 0.5, 0)), grid_plane(8, 3.0)]
    positions, faces, _ = combine(meshes)
    mesh = finish_mesh("scene", positions, faces)
    opts = BakeOptions(mode=mode, order=3, rays=64, bounces=1, seed=4)
    ref = bake_diffuse(mesh, opts).transfer
    monkeypatch.setattr(raycast, "COMPACT_FACES", 0)
    built = []
    init = embree_compact.CapiScene.__init__
    monkeypatch.setattr(
        embree_compact.CapiScene, "__init__", lambda self, *a, **k: built.append(k["compact"]) or init(self, *a, **k)
    )
    got = bake_diffuse(mesh, opts).transfer
    assert built == [True]  # the bake traced through the compact scene
    rms = np.sqrt(np.mean((got - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    assert rms < 1e-3, rms
    # Another seed is another estimate: the two scenes agree far better than two seeds do.
    other = bake_diffuse(mesh, BakeOptions(mode=mode, order=3, rays=64, bounces=1, seed=5)).transfer
    assert np.sqrt(np.mean((other - ref) ** 2)) / np.sqrt(np.mean(ref**2)) > 10 * max(rms, 1e-6)
