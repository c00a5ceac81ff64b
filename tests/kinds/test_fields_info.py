"""``prtkit info SCENE.fields.npz``: the shadow-field cache's fields, grids, bytes and look-up error.

The cache is written by the real command (``prtkit animate --shadows fields``, the default field options).
Its stored error (the relative rms of the look-up between the samples, measured at bake time) is checked
against a brute-force error computed here: random points between the shells, their occlusion by 8192
spherical-Fibonacci rays each through Embree, projected onto SH by the quadrature written in this test.
The other commands refuse the cache in one line naming it; a cache of the previous version is a silent miss.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from meshes import grid_plane
from prtkit.geometry.raycast import RayScene
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.npz import deterministic_npz
from prtkit.kinds.dynamic.fields import prepare_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.relight.shadow_field import field_occlusion
from prtkit.sh import eval_basis
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions, OcclusionField

BOX = (1.0, 0.5, 1.0)
GRID = [16, 17, 32, 16]  # the default FieldOptions: shells, theta, phi, n^2


def prtkit(*args) -> tuple[int, str, str]:
    proc = children.start(
        [sys.executable, "-m", "prtkit", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    out, err = proc.communicate(timeout=300)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> tuple[Path, Path]:
    """(scene, its SCENE.fields.npz): a box over a floor, animated with shadow fields by the CLI."""
    d = tmp_path_factory.mktemp("fields")
    box, plane = trimesh.creation.box(extents=BOX), grid_plane(6, 3.0)
    scene = d / "box.glb"
    scene.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces),
                NodeSpec("box", box.vertices, box.faces, translation=(0, 0.6, 0)),
            ]
        )
    )
    assert prtkit("light", "--constant", "1", "--order", "4", "-o", d / "l.json", "-q")[0] == 0
    rc, _, err = prtkit(
        "animate", scene, "--light", d / "l.json", "--order", "4", "--mode", "unshadowed", "--frames", "1",
        "--shadows", "fields", "-o", d / "out.npz", "-q",
    )  # fmt: skip
    assert rc == 0, err
    return scene, d / "box.fields.npz"


def fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), z, s * np.sin(phi)], axis=1)


def brute_force_error(field: OcclusionField, n_points: int = 160, rays: int = 8192) -> float:
    """Relative rms of the field's look-up at random points between its first and last shell, against the SH
    of the blocked directions there by uniform quadrature (4 pi / rays per ray)."""
    box = trimesh.creation.box(extents=BOX)
    scene = RayScene(np.asarray(box.vertices, float), np.asarray(box.faces, np.int64))
    rng = np.random.default_rng(7)
    r = np.exp(rng.uniform(np.log(field.radii[0]), np.log(field.radii[-1]), n_points))
    u = rng.normal(size=(n_points, 3))
    pts = field.center + r[:, None] * u / np.linalg.norm(u, axis=1, keepdims=True)
    dirs = fibonacci_sphere(rays)
    y = eval_basis(dirs, field.order)
    exact = np.empty((n_points, field.order**2))
    for i, p in enumerate(pts):
        blocked = scene.occluded(np.tile(p, (rays, 1)), dirs).astype(float)
        exact[i] = (4.0 * np.pi / rays) * (blocked @ y)
    got = field_occlusion(field, pts)
    return float(np.sqrt(np.sum((got - exact) ** 2) / np.sum(exact**2)))


def test_info_json_on_a_real_cache(cache):
    _, path = cache
    rc, out, err = prtkit("info", path, "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["file"] == str(path) and d["kind"] == "shadow-field cache" and d["version"] == 2
    assert d["fields"] == 1 and d["order"] == [4] and d["grids"] == [GRID]  # the floor is open: it casts nothing
    z = np.load(path)
    coeffs = z["coeffs_0"]
    assert coeffs.dtype == np.float32 and list(coeffs.shape) == GRID
    assert d["field_bytes"] == [coeffs.nbytes] == [int(np.prod(GRID)) * 4] and d["bytes"] == coeffs.nbytes
    assert len(d["keys"]) == 1 and str(z["key_0"]).startswith(d["keys"][0])
    stored = d["errors"][0]
    field = OcclusionField(z["center_0"], float(z["bound_0"]), z["radii_0"], coeffs)
    brute = brute_force_error(field)
    print(f"box 1 x 0.5 x 1, default field: stored look-up error {stored}, brute force {brute:.4f}")
    # Measured: 0.171 stored (630 points between the samples), 0.187 brute force (160 random points).
    assert 0.05 < stored < 0.3
    assert brute / 1.5 < stored < brute * 1.5


def test_info_text_and_the_other_commands_refuse_the_cache(cache, tmp_path):
    _, path = cache
    rc, out, err = prtkit("info", path)
    assert rc == 0 and "shadow-field cache" in out and "field_bytes: [557056]" in out, err
    light = tmp_path / "l.json"
    assert prtkit("light", "--constant", "1", "--order", "4", "-o", light, "-q")[0] == 0
    for cmd in (
        ["relight", path, "--light", light, "-o", tmp_path / "x.npz"],
        ["compress", path, "-o", tmp_path / "c.npz"],
    ):
        rc, _, err = prtkit(*cmd)
        lines = err.splitlines()
        assert rc == 2 and len(lines) == 1 and str(path) in lines[0] and "shadow-field cache" in lines[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.json"]


def test_a_cache_of_the_previous_version_is_refused_by_info_and_missed_by_animate(cache, tmp_path, capsys):
    scene, path = cache
    z = np.load(path)
    old = tmp_path / "old.fields.npz"  # version 1 wrote no version member and no error
    old.write_bytes(deterministic_npz({k: z[k] for k in ("key_0", "center_0", "bound_0", "radii_0", "coeffs_0")}))
    rc, _, err = prtkit("info", old)
    assert rc == 2 and err.count("\n") == 1 and "shadow-field cache version None, this prtkit reads 2" in err, err

    copy = tmp_path / "old.glb"  # its cache is old.fields.npz
    copy.write_bytes(scene.read_bytes())
    ps = prepare_scene(copy, BakeOptions(mode="unshadowed", order=4), spheres=1, cache=False)
    capsys.readouterr()
    prepare_fields(ps, FieldOptions(order=4, shells=3, n_theta=5, n_phi=8, rays=32))
    assert ps.stats["fields"] == "miss" and capsys.readouterr().err == ""  # a miss, without a warning
    with np.load(old) as again:
        assert int(again["version"]) == 2 and "error_0" in again
