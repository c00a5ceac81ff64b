"""A dynamic object lit by a probe grid (prtkit.kinds.probes.object_radiance, prtkit render --probes; docs/probes.md).

* in an open sky, under a constant radiance L, a diffuse object of albedo a reflects a L at every vertex
  (E = pi L, B = a E / pi); under L(w) = c + b . w it reflects a (c + 2/3 b . n) (the clamped cosine's
  integral: int max(0, n . w) dw = pi, int max(0, n . w) w dw = 2 pi / 3 n);
* in a scene (a floor and a wall) the object is darker by the wall than in the open;
* ``prtkit render SCENE --probes P --object MESH`` writes a picture whose object pixels are the library's
  radiance tone-mapped; the path, the trail and the animation are written, the wrong inputs refused in one line.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from meshes import icosphere
from prtkit import sh
from prtkit.geometry import finish_mesh, load_mesh
from prtkit.kinds.probes import (
    bake_probes,
    load_probes,
    object_radiance,
    path_points,
    place_object,
    probe_light,
    relight_probes,
)


def _unit_sky(order):
    light = np.zeros((order * order, 3))
    light[0] = 2.0 * math.sqrt(math.pi)  # L(w) = 1: L_00 = integral of y_00
    return light


def _ball(subdivisions=3):
    s = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(s.vertices)
    return v, np.asarray(s.faces), v / np.linalg.norm(v, axis=1, keepdims=True)


def _room():
    """A floor (top at y = 0) and a wall (front at z = -2), closed slabs, as tools/room_demo.py's."""
    floor = trimesh.creation.box(extents=(4.0, 0.1, 4.0))
    floor.apply_translation((0.0, -0.05, 0.0))
    wall = trimesh.creation.box(extents=(4.0, 2.0, 0.1))
    wall.apply_translation((0.0, 1.0, -2.05))
    return trimesh.util.concatenate([floor, wall])


def test_in_an_open_sky_the_object_reflects_the_closed_form(rng):
    speck = icosphere(0, 0.01, (0, -100, 0))
    bake = bake_probes(speck, (3, 2, 3), bounds=((-1, 0, -1), (1, 1, 1)), order=3, rays=256)
    v, _, n = _ball()
    x = place_object(v, (0.2, 0.5, -0.1), 0.3)
    assert np.allclose(np.linalg.norm(x - (0.2, 0.5, -0.1), axis=1), 0.3)
    albedo = np.array([0.8, 0.5, 0.25])
    b = object_radiance(bake, relight_probes(bake, _unit_sky(3)), x, n, albedo)
    assert np.abs(b - albedo).max() < 1e-5  # a L with L = 1
    # L(w) = c + g . w (bands 0 and 1 only), projected by a quadrature exact for it.
    c, g = 1.5, np.array([0.3, -0.6, 0.4])
    q = sh.gauss_legendre(4)
    radiance = c + q.dirs @ g
    coeffs = (q.weights * radiance) @ sh.eval_basis(q.dirs, 3)  # (9,)
    light = np.repeat(coeffs[:, None], 3, axis=1)
    b = object_radiance(bake, relight_probes(bake, light), x, n, albedo, leak="none")
    want = albedo * (c + (2.0 / 3.0) * (n @ g))[:, None]
    assert np.abs(b - want).max() < 1e-5 * np.abs(want).max()


def test_by_the_wall_the_object_is_darker_than_in_the_open():
    room = _room()
    scene = finish_mesh("room", np.asarray(room.vertices), np.asarray(room.faces))
    bake = bake_probes(scene, (4, 3, 4), bounds=((-2, 0, -2), (2, 2, 2)), order=3, rays=512)
    assert bake.valid.all()
    incident = relight_probes(bake, _unit_sky(3))
    v, _, n = _ball()
    mean = {}
    for name, at in (("open", (0.0, 0.6, 1.0)), ("wall", (0.0, 0.6, -1.75))):
        mean[name] = object_radiance(bake, incident, place_object(v, at, 0.2), n)[:, 0].mean()
    # Averaged over a ball's normals B is 0.8 times the visible fraction of the sky: in the open the floor
    # hides a little less than the lower half (its edges are 2 m away), by the wall the wall hides more.
    assert 0.4 < mean["open"] < 0.6
    assert mean["wall"] < 0.8 * mean["open"], mean


def test_path_points_are_even_by_arc_length():
    p = path_points([[0, 0, 0], [1, 0, 0], [1, 3, 0]], 5)
    assert np.allclose(p, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 2, 0], [1, 3, 0]])
    assert np.allclose(path_points([[1, 2, 3]], 3), [[1, 2, 3]] * 3)


def _prtkit(*args):
    return subprocess.run(
        [sys.executable, "-m", "prtkit", *[str(a) for a in args]],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ},
    )


@pytest.fixture(scope="module")
def scene_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("probes_render")
    _room().export(d / "room.ply")
    trimesh.creation.icosphere(subdivisions=3).export(d / "ball.ply")
    r = _prtkit("bake", d / "room.ply", "--order", 3, "--rays", 64, "-q", "-o", d / "room.npz")
    assert r.returncode == 0, r.stderr
    r = _prtkit(
        "bake", d / "room.ply", "--probes", "4,3,4", "--bounds", "-2,0,-2,2,2,2", "--order", 3, "--rays", 256,
        "-q", "-o", d / "probes.npz",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    light = np.zeros((9, 3))
    light[0] = (1.2, 1.0, 0.8)  # a warm sky brighter above (+y) and toward +z
    light[1] = (0.5, 0.45, 0.4)
    light[2] = (0.3, 0.3, 0.3)
    from prtkit.lights import save_light

    save_light(d / "light.json", light)
    return d


def test_the_picture_shows_the_library_radiance(scene_files):
    from PIL import Image

    from prtkit.cli._args import parse_camera
    from prtkit.runtimes import gl as render

    d = scene_files
    at, radius, size = (0.3, 0.7, 0.5), 0.3, 128
    out = d / "still.png"
    r = _prtkit(
        "render", d / "room.npz", "--probes", d / "probes.npz", "--object", d / "ball.ply", "--path",
        f"{at[0]},{at[1]},{at[2]};1,0.5,1", "--object-radius", radius, "--framing", "object", "--light",
        d / "light.json", "--size", f"{size}x{size}", "--samples", 1, "--background", "0,0,0", "-o", out,
    )  # fmt: skip
    assert r.returncode == 0 and out.is_file(), r.stderr
    mesh = load_mesh(d / "ball.ply")
    placed = place_object(mesh.positions, at, radius)
    probes = load_probes(d / "probes.npz")
    want = object_radiance(probes, relight_probes(probes, probe_light(d / "light.json", 3)), placed, mesh.normals)
    yaw, pitch, _ = parse_camera("auto")
    cam = render.orbit_camera(placed, size, size, yaw, pitch, None, 35.0)
    xy, _, front = cam.project(placed)
    to_eye = np.asarray(cam.eye) - placed
    facing = (mesh.normals * to_eye).sum(1) / np.linalg.norm(to_eye, axis=1) > 0.5
    seen = front & facing
    assert seen.sum() > 50
    with Image.open(out) as im:
        img = np.asarray(im.convert("RGB"), np.float64)  # the 8-bit display values as written
    j, i = np.floor(xy[seen, 0]).astype(int), np.floor(xy[seen, 1]).astype(int)
    got = img[i, j, :3]
    expect = render.tone_map(want[seen]).astype(np.float64)
    diff = np.abs(got - expect)
    print(f"pixels {seen.sum()}: median {np.median(diff)}, max {diff.max()} of 255")
    assert np.median(diff) <= 1.0 and diff.max() <= 3.0, (np.median(diff), diff.max())
    assert expect.std() > 5  # the radiance varies over the ball: the test compares shading, not a flat colour


def test_trail_animation_and_refusals(scene_files):
    d = scene_files
    common = ("--probes", d / "probes.npz", "--object", d / "ball.ply", "--light", d / "light.json")
    path = ("--path=-1,0.4,1;0,0.8,0;1,0.4,-1", "--size", "96x64", "-q")
    r = _prtkit("render", d / "room.npz", *common, *path, "--trail", "-o", d / "trail.png")
    assert r.returncode == 0 and (d / "trail.png").is_file(), r.stderr
    r = _prtkit("render", d / "room.npz", *common, *path, "--animate", "--frames", 3, "-o", d / "anim.gif")
    assert r.returncode == 0 and (d / "anim.gif").is_file(), r.stderr
    from PIL import Image

    with Image.open(d / "anim.gif") as im:
        assert im.n_frames == 3
    for args, words in (
        (("render", d / "room.npz", "--object", d / "ball.ply", "--light", d / "light.json"), "--probes"),
        (("render", d / "probes.npz", *common), "probe grid"),
        (("render", d / "room.npz", *common, "--path", "1,2"), "--path"),
        (("render", d / "room.npz", *common, "--turntable", 4), "--turntable"),
        (("render", d / "room.npz", "--probes", d / "room.npz", "--object", d / "ball.ply", "--light",
          d / "light.json"), "room.npz"),
    ):  # fmt: skip
        r = _prtkit(*args, "-o", d / "x.png")
        lines = r.stderr.splitlines()
        assert r.returncode == 2 and len(lines) == 1 and words in lines[0], r.stderr
    assert not (d / "x.png").exists()
