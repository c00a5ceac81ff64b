"""Dynamic scenes: form factor of a sphere over a plane, a ray-traced bake of the same frame, animation, CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere
from prtkit.errors import ParameterError
from prtkit.geometry import finish_mesh
from prtkit.geometry.spheres import SphereSet
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.scene import animate_scene, cache_path, prepare_scene, shade_frame
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights import constant, save_light
from prtkit.relight import relight
from prtkit.relight.dynamic import LocalLight
from prtkit.sh import eval_basis
from prtkit.transfer import BakeOptions


def _write(path, specs):
    path.write_bytes(scene_glb(specs))
    return path


def _ball_over_floor(tmp_path, height=1.0, radius=0.5, floor_n=8, floor_size=4.0, extra=()):
    plane = grid_plane(floor_n, floor_size)
    ball = icosphere(2, radius)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 1, 1), translation=(0, height, 0)),
        *extra,
    ]
    return _write(tmp_path / "scene.glb", specs), plane


def _form_factor_shading(p, r, h):
    # A sphere of radius r whose centre is at height h over a point, at distance d, fully above the
    # horizon: its form factor is (r/d)^2 cos(beta) with cos(beta) = h/d, so a white diffuse point
    # under constant radiance 1 reflects 1 - r^2 h / d^3.
    d = np.sqrt(p[:, 0] ** 2 + p[:, 2] ** 2 + h * h)
    return 1.0 - r * r * h / d**3


@pytest.mark.parametrize("order, bound", [(4, 0.012), (6, 0.004)])
def test_sphere_over_plane_matches_the_form_factor(tmp_path, order, bound):
    path, plane = _ball_over_floor(tmp_path)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=order), spheres=1, cache=False)
    # The shading math alone: the exact sphere as the blocker (the fit is tested below and in test_spheres).
    ps.objects[1].spheres = SphereSet(np.zeros((1, 3)), np.array([0.5]))
    v = plane.n_vertices
    for method in ("ol", "hybrid"):
        rad, pos = shade_frame(ps, constant(1.0, order), 0.0, method=method)
        ref = _form_factor_shading(pos[:v], 0.5, 1.0)
        err = np.abs(rad[:v, 0] - ref).max()
        print(f"order {order} {method}: max |B - (1 - r^2 h/d^3)| = {err:.4f} (shadow depth {1 - ref.min():.3f})")
        assert err < bound
    chain, _ = shade_frame(ps, constant(1.0, order), 0.0, exact=True)
    assert np.abs(chain[:v, 0] - ref).max() < bound


def test_fitted_sphere_shadow_and_cache(tmp_path):
    path, plane = _ball_over_floor(tmp_path)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=1)
    assert ps.stats["cache"] == "miss" and cache_path(path).exists()
    assert ps.objects[0].spheres is None  # the open floor casts nothing
    rad, pos = shade_frame(ps, constant(1.0, 4), 0.0)
    v = plane.n_vertices
    assert np.abs(rad[:v, 0] - _form_factor_shading(pos[:v], 0.5, 1.0)).max() < 0.025
    again = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=1)
    assert again.stats["cache"] == "hit"
    assert np.array_equal(again.objects[1].spheres.radii, ps.objects[1].spheres.radii)


def test_four_blockers_against_a_ray_traced_bake_of_the_same_frame(tmp_path):
    plane = grid_plane(6, 3.0)
    balls = [((-0.6, 0.7, -0.5), 0.35), ((0.6, 0.8, 0.2), 0.4), ((0.0, 1.2, 0.7), 0.3), ((-0.3, 0.5, 0.5), 0.25)]
    specs = [NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1))]
    meshes = []
    for i, (c, r) in enumerate(balls):
        b = icosphere(2, r)
        specs.append(NodeSpec(f"ball{i}", b.positions, b.faces, color=(1, 1, 1), translation=c))
        meshes.append(finish_mesh(f"ball{i}", b.positions + np.asarray(c), b.faces))
    path = _write(tmp_path / "four.glb", specs)
    ps = prepare_scene(path, BakeOptions(mode="shadowed", order=4, rays=512), spheres=1, cache=False)
    # Embree reference: the floor baked with the balls as blocker meshes, relit by the same light.
    ref_bake = bake_mesh(plane, BakeOptions(mode="shadowed", order=4, rays=4096), blockers=meshes)
    light = constant(1.0, 4)
    ref = relight(ref_bake.transfer, light)[:, 0]
    errs = {}
    for method, exact in (("ol", False), ("hybrid", False), ("ol", True)):
        rad, _ = shade_frame(ps, light, 0.0, method=method, exact=exact)
        errs["chain" if exact else method] = float(np.abs(rad[: plane.n_vertices, 0] - ref).max())
    print(f"4 blockers, max |B - ray traced|: {errs}")
    assert max(errs.values()) < 0.06


def test_animation_moves_objects_and_lights(tmp_path):
    times = np.array([0.0, 1.0])
    light = {"type": "point", "color": [1.0, 1.0, 1.0], "intensity": 4.0}
    extra = (NodeSpec("lamp", light=light, translation=(0, 3, 0), times=times, translations=[[0, 3, 0], [0.5, 3, 0]]),)
    plane = grid_plane(4, 1.0)
    ball = icosphere(1, 0.2)
    half = [0, math.sin(math.pi / 4), 0, math.cos(math.pi / 4)]  # 90 degrees about +Y
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec(
            "ball",
            ball.positions,
            ball.faces,
            translation=(2, 1, 0),
            times=times,
            translations=[[2, 1, 0], [3, 1, 0]],
            rotations=[[0, 0, 0, 1], half],
        ),
        *extra,
    ]
    path = _write(tmp_path / "anim.glb", specs)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=1, cache=False)
    assert ps.scene.duration == 1.0
    fr = animate_scene(ps, np.zeros((16, 3)), [0.0, 0.5, 1.0])
    v = plane.n_vertices
    rot = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # Ry(90)
    np.testing.assert_allclose(fr.positions[2, v:], ball.positions @ rot.T + (3, 1, 0), atol=1e-6)
    np.testing.assert_allclose(fr.positions[1, v:].mean(0), ball.positions.mean(0) + (2.5, 1, 0), atol=1e-6)
    # The floor is lit by the point light only: against T . L evaluated per vertex with the exact light
    # (no extrapolation), the unshadowed transfer being the clamped cosine about +Y (the far ball barely
    # changes the floor's visibility).
    a = np.array([math.pi, 2 * math.pi / 3, math.pi / 4, 0.0])
    for f, lx in ((0, 0.0), (2, 0.5)):
        q = np.array([lx, 3.0, 0.0])
        w = q - fr.positions[f, :v]
        d = np.linalg.norm(w, axis=1)
        y = eval_basis(w / d[:, None], 4)
        t_up = a / math.pi * eval_basis([0, 1, 0], 4)[[0, 2, 6, 12]]  # (1/pi) A_l Y_l0(n), n = +Y
        per_vertex = 4.0 * (y[:, [0, 2, 6, 12]] @ t_up) / d**2
        err = np.abs(fr.radiance[f, :v, 0] - per_vertex).max() / per_vertex.max()
        # What remains is the gradient extrapolation over the floor (second order, ~(0.7 / 3)^2).
        assert err < 0.1, err
    # An explicit light list replaces the scene's own.
    none = animate_scene(ps, np.zeros((16, 3)), [0.0], lights=[])
    assert np.abs(none.radiance).max() == 0.0
    lamp = LocalLight("point", np.array([0.0, 3.0, 0.0]), np.full(3, 4.0))
    same = animate_scene(ps, np.zeros((16, 3)), [0.0], lights=[lamp])
    np.testing.assert_allclose(same.radiance, fr.radiance[:1], atol=1e-12)


def test_cli_npz_and_gif(tmp_path):
    path, plane = _ball_over_floor(tmp_path)
    light = tmp_path / "white.json"
    save_light(light, constant(1.0, 3))
    out = tmp_path / "frames.npz"
    r = run_prtkit(
        [
            "animate",
            path,
            "--light",
            light,
            "--order",
            "3",
            "--spheres",
            "2",
            "--frames",
            "3",
            "--mode",
            "unshadowed",
            "-o",
            out,
        ]
    )
    assert r.returncode == 0, r.stderr
    with np.load(out) as z:
        v = plane.n_vertices + icosphere(2, 0.5).n_vertices
        assert z["radiance"].shape == (3, v, 3) and z["positions"].shape == (3, v, 3)
        np.testing.assert_allclose(z["times"], [0, 1 / 24, 2 / 24])
        first = out.read_bytes()
    r = run_prtkit(
        [
            "animate",
            path,
            "--light",
            light,
            "--order",
            "3",
            "--spheres",
            "2",
            "--frames",
            "3",
            "--mode",
            "unshadowed",
            "-o",
            out,
        ]
    )
    assert r.returncode == 0 and out.read_bytes() == first  # deterministic, from the cache too
    gif = tmp_path / "frames.gif"
    r = run_prtkit(
        [
            "animate",
            path,
            "--light",
            light,
            "--order",
            "3",
            "--frames",
            "2",
            "--mode",
            "unshadowed",
            "--size",
            "64x48",
            "-o",
            gif,
        ]
    )
    if r.returncode != 0 and "EGL" in r.stderr:
        pytest.skip("no offscreen OpenGL here")
    assert r.returncode == 0, r.stderr
    assert gif.read_bytes()[:3] == b"GIF"


def test_bad_input(tmp_path):
    light = tmp_path / "white.json"
    save_light(light, constant(1.0, 3))
    empty = _write(tmp_path / "empty.glb", [NodeSpec("lamp", light={"type": "point"})])
    out = tmp_path / "o.npz"
    assert_refused(
        run_prtkit(["animate", empty, "--light", light, "--order", "3", "-o", out]), tmp_path, [out], "no meshes"
    )
    path, _ = _ball_over_floor(tmp_path)
    assert_refused(run_prtkit(["animate", path, "--light", light, "--spheres", "0", "-o", out]), tmp_path, [out])
    with pytest.raises(ParameterError, match=r"^spheres: must be 1\.\.256, got 0$"):
        prepare_scene(path, BakeOptions(order=3), spheres=0)
    flat = _write(tmp_path / "nothing.glb", [NodeSpec("dust", np.zeros((3, 3)), np.zeros((0, 3), int))])
    assert_refused(
        run_prtkit(["animate", flat, "--light", light, "--order", "3", "-o", out]), tmp_path, [out], "no triangles"
    )
    assert_refused(run_prtkit(["animate", path, "--light", light, "--order", "4", "-o", out]), tmp_path, [out], "order")


def test_rotated_object_sees_the_world_light(tmp_path):
    # An unshadowed plane turned by its node: its exit radiance must be the world-frame irradiance
    # formula at its turned normal, whatever the light (here a directional light plus a sky).
    from prtkit.lights import diffuse_exit_radiance, directional, hemisphere

    plane = grid_plane(2, 1.0)
    q = np.array([0.3, -0.2, 0.5, 0.8])
    q /= np.linalg.norm(q)
    path = _write(
        tmp_path / "turned.glb",
        [NodeSpec("p", plane.positions, plane.faces, color=(0.5, 0.25, 1), rotation=tuple(q), translation=(1, 2, 3))],
    )
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4), spheres=1, cache=False)
    light = directional((0.3, 0.5, -0.8), 2.0, order=4) + hemisphere(0.5, 0.1, order=4)
    rad, _ = shade_frame(ps, light, 0.0)
    x, y, z, w = q
    n = np.array([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)])  # R @ +Y
    ref = diffuse_exit_radiance(light, np.tile(n, (len(rad), 1))) * (0.5, 0.25, 1)  # times the albedo
    np.testing.assert_allclose(rad, ref, atol=1e-3 * np.abs(ref).max())


def test_sphere_sets_drawn_for_inspection(tmp_path):
    from prtkit.io.gltf_scene import read_mesh_local, read_scene
    from prtkit.kinds.dynamic.scene import spheres_glb

    path, _ = _ball_over_floor(tmp_path, height=1.5)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=3), spheres=3, cache=False)
    out = tmp_path / "spheres.glb"
    out.write_bytes(spheres_glb(ps))
    drawn = read_scene(out)
    s = ps.objects[1].spheres
    assert len(drawn.mesh_nodes) == len(s)
    world = drawn.world_matrices(0.0)
    for k, (node, mesh) in enumerate(drawn.mesh_nodes):
        pos = read_mesh_local(drawn, mesh)[0]
        np.testing.assert_allclose(np.linalg.norm(pos, axis=1), s.radii[k], rtol=1e-5)
        np.testing.assert_allclose(world[node][:3, 3], s.centers[k] + (0, 1.5, 0), atol=1e-5)
    # And through the CLI, next to the frames.
    light = tmp_path / "white.json"
    save_light(light, constant(1.0, 3))
    cli_out = tmp_path / "cli_spheres.glb"
    r = run_prtkit(
        [
            "animate",
            path,
            "--light",
            light,
            "--order",
            "3",
            "--spheres",
            "3",
            "--mode",
            "unshadowed",
            "--frames",
            "1",
            "--draw-spheres",
            cli_out,
            "-o",
            tmp_path / "f.npz",
        ]
    )
    assert r.returncode == 0, r.stderr
    assert len(read_scene(cli_out).mesh_nodes) == len(s)


def test_channel_sampling_and_spot_lights(tmp_path):
    from prtkit.io.gltf_scene import Channel, read_scene, sample_channel
    from prtkit.kinds.dynamic.scene import scene_lights

    times = np.array([0.0, 2.0])
    step = Channel(0, "translation", times, np.array([[0.0, 0, 0], [4.0, 0, 0]]), "STEP")
    assert sample_channel(step, 1.9)[0] == 0.0 and sample_channel(step, 2.5)[0] == 4.0
    # Cubic spline keys (in-tangent, value, out-tangent): at u = 1/2 the Hermite basis is
    # 1/2, 1/8, 1/2, -1/8 for v0, dt b0, v1, dt a1 (glTF 2.0 Appendix C).
    keys = np.array([[[0, 0, 0], [0, 0, 0], [1, 0, 0]], [[3, 0, 0], [2, 0, 0], [0, 0, 0]]], float)
    cubic = Channel(0, "translation", times, keys, "CUBICSPLINE")
    assert sample_channel(cubic, 1.0)[0] == pytest.approx(0.5 * 0 + 0.125 * 2 * 1 + 0.5 * 2 - 0.125 * 2 * 3)
    down = (-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))  # -90 degrees about +X: the node's -Z points down
    spot = {
        "type": "spot",
        "color": [1.0, 0.5, 0.25],
        "intensity": 2.0,
        "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.3},
    }
    plane = grid_plane(2, 1.0)
    path = _write(
        tmp_path / "spot.glb",
        [
            NodeSpec("floor", plane.positions, plane.faces),
            NodeSpec("spot", light=spot, translation=(0, 3, 0), rotation=down),
        ],
    )
    scene = read_scene(path)
    (light,) = scene_lights(scene, scene.world_matrices(0.0))
    assert light.kind == "spot" and (light.inner, light.outer) == (0.1, 0.3)
    np.testing.assert_allclose(light.axis, (0, -1, 0), atol=1e-12)
    np.testing.assert_allclose(light.position, (0, 3, 0))
    np.testing.assert_allclose(light.color, (2.0, 1.0, 0.5))
