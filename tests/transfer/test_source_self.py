"""A source's light on itself (prtkit.transfer.source_self): the self-lighting against Lambert's closed-form form
factor of a polygon and against brute-force ray casting written here (trimesh's ray caster, random cosine
directions), the glow's area weighting, the same bytes for any block size, and bad parameters."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from prtkit.errors import ParameterError
from prtkit.transfer.source_self import self_lighting, vertex_glow


def polygon_form_factor(p, n, corners) -> float:
    """Lambert's point-to-polygon form factor: (1 / 2 pi) sum_i theta_i (N_i . n), theta_i the angle the edge i
    subtends at p, N_i the unit normal of the plane through p and that edge (corners seen counter-clockwise)."""
    r = [c - p for c in corners]
    total = 0.0
    for a, b in zip(r, r[1:] + r[:1]):
        cross = np.cross(a, b)
        theta = np.arctan2(np.linalg.norm(cross), a @ b)
        total += theta * (cross / np.linalg.norm(cross)) @ n
    return abs(total) / (2 * np.pi)


def test_a_panel_above_a_point_gives_lamberts_form_factor():
    # an emissive 1 x 1.6 panel facing down, 0.7 above points on the floor of the same mesh (a floor quad below)
    panel = np.array([[-0.5, 0.7, -0.8], [0.5, 0.7, -0.8], [0.5, 0.7, 0.8], [-0.5, 0.7, 0.8]])
    floor = np.array([[-3.0, 0, -3], [3, 0, -3], [3, 0, 3], [-3, 0, 3]])
    v = np.vstack([panel, floor])
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]])  # the panel faces -Y; the floor +Y
    le = np.array([3.0, 2.0, 1.0])
    emission = np.array([le, le, [0, 0, 0], [0, 0, 0]])
    pts = np.array([[0.0, 0, 0], [0.4, 0, 0.3], [1.2, 0, -0.5], [2.5, 0, 2.0]])
    up = np.tile([0.0, 1.0, 0.0], (len(pts), 1))
    got = self_lighting(v, f, emission, pts, up, rays=16384)
    ref = np.array([polygon_form_factor(p, up[0], list(panel)) for p in pts])[:, None] * le
    print("self-lighting / form factor:", (got[:, 0] / ref[:, 0]).round(4).tolist(), ref[:, 0].round(4).tolist())
    assert np.allclose(got, ref, rtol=0.01, atol=2e-3)  # 16384 stratified rays
    # a one-sided panel seen from behind lights nothing; a double-sided one does
    above = np.array([[0.0, 1.4, 0.0]])
    down = np.array([[0.0, -1.0, 0.0]])
    assert not self_lighting(v, f, emission, above, down).any()
    two = np.array([True, True, False, False])
    assert self_lighting(v, f, emission, above, down, double_sided=two)[0, 0] > 0.5


def reflector_lamp():
    """A bulb (emissive box) inside an open-bottomed shade whose inner walls face in: (v, f, emission, shade faces)."""
    bulb = trimesh.creation.box(extents=(0.16, 0.16, 0.16))
    bulb.apply_translation([0.0, 0.1, 0.0])
    shade = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    keep = shade.face_normals[:, 1] > -0.5  # no bottom
    inner = shade.faces[keep][:, ::-1]  # facing in
    v = np.vstack([bulb.vertices, shade.vertices])
    f = np.vstack([bulb.faces, inner + len(bulb.vertices)])
    emission = np.zeros((len(f), 3))
    emission[: len(bulb.faces)] = [6.0, 5.0, 3.0]
    return v, f, emission, len(bulb.faces)


def test_the_inside_of_a_shade_lit_by_its_bulb_agrees_with_ray_casting():
    v, f, emission, bulb = reflector_lamp()
    mesh = trimesh.Trimesh(v, f, process=False)
    rng = np.random.default_rng(3)
    # points on the inner walls and the inner top, their inward normals
    pts = np.array([[0.0, 0.249, 0.0], [0.249, 0.0, 0.1], [-0.1, -0.15, -0.249], [0.2, 0.2, 0.249]])
    nrm = np.array([[0.0, -1, 0], [-1.0, 0, 0], [0.0, 0, 1], [0.0, 0, -1]])
    got = self_lighting(v, f, emission, pts, nrm, rays=4096)
    rays = 20000
    ref = np.zeros((len(pts), 3))
    for i, (p, n) in enumerate(zip(pts, nrm)):
        u1, u2 = rng.random(rays), rng.random(rays)
        t1 = np.cross(n, [0.37, 0.21, 0.9])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        r, phi = np.sqrt(u1), 2 * np.pi * u2
        w = (r * np.cos(phi))[:, None] * t1 + (r * np.sin(phi))[:, None] * t2 + np.sqrt(1 - u1)[:, None] * n
        tri = mesh.ray.intersects_first(np.tile(p + 1e-6 * n, (rays, 1)), w)
        lit = (tri >= 0) & (tri < bulb)
        lit[lit] &= (mesh.face_normals[tri[lit]] * w[lit]).sum(1) < 0
        ref[i] = lit.mean() * emission[0]
    print("shade inside: prtkit", got[:, 0].round(4).tolist(), "ray casting", ref[:, 0].round(4).tolist())
    sigma = np.sqrt(ref[:, 0] / 6.0 * (1 - ref[:, 0] / 6.0) / rays) * 6.0
    assert np.all(np.abs(got[:, 0] - ref[:, 0]) < 4 * sigma + 0.01 * ref[:, 0] + 1e-3)
    assert ref[:, 0].min() > 0.1  # every point sees the bulb
    assert np.allclose(got[:, 1:] / got[:, :1], [5 / 6, 0.5])


def test_the_same_bytes_whatever_the_block_and_glow_weights_by_area():
    v, f, emission, bulb = reflector_lamp()
    pts = v[8:]  # the shade's corners
    nrm = -(pts / np.linalg.norm(pts, axis=1, keepdims=True))
    a = self_lighting(v, f, emission, pts, nrm, rays=300)
    b = self_lighting(v, f, emission, pts, nrm, rays=300, block=3)
    assert a.tobytes() == b.tobytes()
    glow = vertex_glow(v, f, emission)
    assert np.allclose(glow[:8], [6.0, 5.0, 3.0], rtol=1e-12) and not glow[8:].any()


@pytest.mark.parametrize("rays", [0, 1.5, True, 70000])
def test_bad_rays_name_the_parameter(rays):
    v, f, emission, _ = reflector_lamp()
    with pytest.raises(ParameterError, match="rays"):
        self_lighting(v, f, emission, v[:1], [[0.0, 1, 0]], rays=rays)


def test_per_corner_emission_glows_by_corner_and_lights_by_the_hit_point():
    # the panel of the form-factor test with its emission per corner: 3 at x = -0.5, 0 at x = +0.5 (linear in x)
    panel = np.array([[-0.5, 0.7, -0.8], [0.5, 0.7, -0.8], [0.5, 0.7, 0.8], [-0.5, 0.7, 0.8]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    at = {0: 3.0, 1: 0.0, 2: 0.0, 3: 3.0}
    emission = np.array([[[at[int(i)]] * 3 for i in tri] for tri in f])
    glow = vertex_glow(panel, f, emission)
    assert np.allclose(glow[:, 0], [3.0, 0.0, 0.0, 3.0])
    p, up = np.array([[0.0, 0, 0]]), np.array([[0.0, 1, 0]])
    got = self_lighting(panel, f, emission, p, up, rays=16384)[0, 0]
    # reference: midpoint rule over the panel of L(x) = 3 (0.5 - x) times cos cos / r^2 / pi
    xs = np.linspace(-0.5, 0.5, 401)[:-1] + 1.25e-3
    zs = np.linspace(-0.8, 0.8, 641)[:-1] + 1.25e-3
    x, z = np.meshgrid(xs, zs, indexing="ij")
    r2 = x * x + z * z + 0.49
    ref = float((3 * (0.5 - x) * 0.49 / r2**2).sum() * 2.5e-3 * 2.5e-3 / np.pi)
    print("per-corner panel:", got, ref)
    assert abs(got / ref - 1) < 0.01
