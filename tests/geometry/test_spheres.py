"""Sphere sets fitted to meshes: a sphere fits itself, every surface point is covered, the fit is deterministic."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from meshes import grid_plane, icosphere
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.geometry.spheres import fit_spheres, interior_samples


@pytest.mark.parametrize("fit, lo, hi", [("volume", 1.42, 1.55), ("cover", 1.45, 1.62)])
def test_a_sphere_mesh_fits_itself(fit, lo, hi):
    mesh = icosphere(3, radius=1.5, center=(0.2, -0.1, 0.4))
    s = fit_spheres(mesh, 1, seed=0, fit=fit)
    assert len(s) == 1
    np.testing.assert_allclose(s.centers[0], (0.2, -0.1, 0.4), atol=0.08)
    assert lo < s.radii[0] < hi


def test_box_surface_is_covered_and_volume_is_modest():
    box = trimesh.creation.box(extents=(2.0, 0.5, 0.5))
    mesh = finish_mesh("box", np.asarray(box.vertices), np.asarray(box.faces))
    s = fit_spheres(mesh, 6, seed=1, fit="cover")
    # Independent coverage check on fresh surface points (trimesh's sampler, not the fit's).
    pts, _ = trimesh.sample.sample_surface(box, 3000, seed=7)
    covered = s.contains(np.asarray(pts), tol=0.02)
    assert covered.mean() > 0.99
    # One sphere around a 2 x 0.5 x 0.5 box has r ~ 1.06 (volume ~5); six are far tighter.
    assert (4 / 3 * np.pi * s.radii**3).sum() < 2.5


def test_volume_fit_approximates_the_box():
    # The symmetric difference between the union of spheres and the box |x| < 1, |y|, |z| < 0.25,
    # measured on fresh points with the box's closed form (not the fit's ray tests).
    box = trimesh.creation.box(extents=(2.0, 0.5, 0.5))
    mesh = finish_mesh("box", np.asarray(box.vertices), np.asarray(box.faces))
    pts = np.random.default_rng(11).uniform(-1.5, 1.5, (60000, 3))
    in_box = (np.abs(pts[:, 0]) < 1) & (np.abs(pts[:, 1]) < 0.25) & (np.abs(pts[:, 2]) < 0.25)
    cell = 27.0 / len(pts)
    errors = {}
    for fit in ("volume", "cover"):
        for k in (1, 8):
            s = fit_spheres(mesh, k, seed=2, fit=fit)
            errors[fit, k] = float((s.contains(pts) != in_box).sum() * cell / 0.5)  # relative to the box volume
    print({f"{f} K={k}": round(v, 3) for (f, k), v in errors.items()})
    assert errors["volume", 8] < 0.5
    assert errors["volume", 8] < errors["volume", 1]
    assert errors["volume", 8] < errors["cover", 8]


def test_interior_samples_are_inside():
    mesh = icosphere(2, radius=1.0)
    pts = interior_samples(mesh, 2000, seed=0)
    assert len(pts) > 0.4 * 2000 * (4 / 3 * np.pi) / 8  # about the ball's share of the box
    assert np.linalg.norm(pts, axis=1).max() < 1.0


def test_deterministic_with_seed():
    mesh = icosphere(2)
    a, b = fit_spheres(mesh, 4, seed=3), fit_spheres(mesh, 4, seed=3)
    assert np.array_equal(a.centers, b.centers) and np.array_equal(a.radii, b.radii)


def test_transformed_moves_and_scales():
    s = fit_spheres(icosphere(2), 1)
    m = np.eye(4)
    m[:3, :3] *= 2.0
    m[:3, 3] = (1, 2, 3)
    t = s.transformed(m)
    np.testing.assert_allclose(t.centers, s.centers * 2 + (1, 2, 3))
    np.testing.assert_allclose(t.radii, s.radii * 2)


def test_bad_input():
    with pytest.raises(InputError, match="sphere count"):
        fit_spheres(icosphere(1), 0, name="ball.glb")
    with pytest.raises(InputError, match="no interior"):
        fit_spheres(grid_plane(4), 2, name="floor")
    with pytest.raises(ValueError, match="fit"):
        fit_spheres(icosphere(1), 1, fit="tree")
