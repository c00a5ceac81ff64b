"""Texture-space bakes: texels against vertices and closed forms, dilation, light leaks (docs/texture-space.md)."""

import math

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.geometry.atlas import check_uv_atlas, make_atlas
from prtkit.geometry.texels import bilinear, bilinear_taps, dilate, rasterize_texels
from prtkit.kinds.texture.model import bake_texture_mesh, lightmap, relight_texture_bake, transfer_image
from prtkit.transfer import BakeOptions, bake_diffuse
from prtkit.transfer.texels import bake_texels

Y0 = 0.5 / math.sqrt(math.pi)


def _plane_on_texel_centres(n=3, size=16, spacing=5):
    """An n x n quad plane (4 x 4 units, facing +Y) whose vertices sit exactly on texel centres."""
    p = grid_plane(n, 4.0)
    ij = np.round((p.positions[:, [0, 2]] + 2.0) / 4.0 * n)
    uvs = (ij * spacing + 0.5) / size
    return finish_mesh("plane", p.positions, p.faces, uvs=uvs), (ij * spacing).astype(int)


def _texel_of(texels, cr):
    lookup = {(int(c), int(r)): i for i, (c, r) in enumerate(texels.index)}
    return np.array([lookup[(int(c), int(r))] for c, r in cr])


@pytest.mark.parametrize("mode", ["unshadowed", "shadowed", "interreflected"])
def test_texels_on_vertices_match_the_vertex_bake(mode):
    plane, cr = _plane_on_texel_centres()
    sphere = icosphere(2, 0.6, (0.3, 1.0, 0.2))
    opt = BakeOptions(mode=mode, order=3, rays=1024, seed=3, bounces=1)
    texels = rasterize_texels(plane.positions, plane.normals, plane.faces, plane.uvs, (16, 16))
    t = bake_texels(plane, texels, opt, blockers=[sphere]).transfer
    v = bake_diffuse(plane, opt, blockers=[sphere]).transfer
    at = _texel_of(texels, cr)
    np.testing.assert_allclose(texels.positions[at], plane.positions, atol=1e-12)
    if mode == "unshadowed":  # closed form in both
        np.testing.assert_allclose(t[at], v, atol=1e-6)
    else:  # two Monte Carlo estimates (different frame spins) of the same integral
        assert np.abs(t[at] - v).max() < 0.03
        assert np.abs(t[at, :, 0] - v[:, :, 0]).mean() < 0.006


def test_plane_under_a_sphere_against_the_form_factor():
    """T_0 = Y_0 (1 - F) with F = (r/d)^2 cos(theta), the form factor of a sphere fully above the horizon."""
    plane = grid_plane(4, 4.0)
    plane = finish_mesh("plane", plane.positions, plane.faces, uvs=(plane.positions[:, [0, 2]] + 2.0) / 4.0)
    r, c = 0.5, np.array([0.0, 1.5, 0.0])
    sphere = icosphere(4, r, c)
    texels = rasterize_texels(plane.positions, plane.normals, plane.faces, plane.uvs, (32, 32))
    t = bake_texels(plane, texels, BakeOptions(order=2, rays=4096, seed=1), blockers=[sphere]).transfer
    d_vec = c - texels.positions
    d = np.linalg.norm(d_vec, axis=1)
    cos = d_vec[:, 1] / d
    above = np.arccos(cos) + np.arcsin(r / d) < math.pi / 2
    assert above.sum() > 500
    expect = Y0 * (1.0 - (r / d) ** 2 * cos)
    err = np.abs(t[above, 0, 0] - expect[above])
    assert err.max() < 2.5e-3 and err.mean() < 6e-4, (err.max(), err.mean())


def test_thin_triangles_get_texels_and_bilinear_taps_are_filled():
    sliver = finish_mesh(
        "sliver",
        np.array([[0, 0, 0], [1, 0, 0], [0.5, 0, 0.001], [0, 0, 1.0]]),
        np.array([[0, 2, 1], [0, 3, 2]]),
        uvs=np.array([[0.1, 0.1], [0.9, 0.1], [0.5, 0.102], [0.1, 0.9]]),
    )
    texels = rasterize_texels(sliver.positions, sliver.normals, sliver.faces, sliver.uvs, (32, 32))
    assert np.any(texels.face == 0)  # the sliver is 0.06 texel thin in UV
    for mesh, size, padding in ((sliver, 32, 1), (icosphere(2), 64, 1), (icosphere(2), 64, 4)):
        if mesh is not sliver:
            at = make_atlas(mesh, size, "auto", padding)
            mesh = at.mesh
        texels = rasterize_texels(mesh.positions, mesh.normals, mesh.faces, mesh.uvs, (size, size))
        _, filled = dilate(np.zeros((size, size, 1)), texels.mask(), padding)
        rng = np.random.default_rng(0)
        b = rng.dirichlet([1, 1, 1], size=len(mesh.faces) * 50)
        fi = np.repeat(np.arange(len(mesh.faces)), 50)
        uv = np.einsum("nk,nkj->nj", b, mesh.uvs[mesh.faces[fi]])
        idx, w = bilinear_taps(uv, (size, size))
        touched = idx[w > 0]
        assert filled.ravel()[touched].all()
        # Without the dilation some taps would read empty texels: the check can fail.
        assert not texels.mask().ravel()[touched].all()


def test_dilation_fills_with_neighbour_means():
    img = np.zeros((4, 4, 1))
    valid = np.zeros((4, 4), bool)
    img[1, 1], valid[1, 1] = 2.0, True
    img[1, 2], valid[1, 2] = 4.0, True
    out, ok = dilate(img, valid, 1)
    assert out[0, 0, 0] == 2.0 and out[0, 3, 0] == 4.0 and out[0, 1, 0] == 3.0 and ok[2, 2] and not ok[3, 0]


def test_bilinear_matches_a_hand_computed_lookup():
    img = np.arange(16.0).reshape(4, 4, 1)
    # u, v at the centre between texels (1,1), (2,1), (1,2), (2,2): their mean
    got = bilinear(img, np.array([[2.0 / 4, 2.0 / 4]]))
    assert got[0, 0] == pytest.approx((5 + 6 + 9 + 10) / 4)


def _box(lo, hi, inward):
    """An axis-aligned box, 4 vertices per face (flat normals, shared edges), outward or inward faces."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pos, faces = [], []
    for axis in range(3):
        for side in (0, 1):
            u_ax, v_ax = [a for a in range(3) if a != axis]
            quad = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.empty(3)
                p[axis] = hi[axis] if side else lo[axis]
                p[u_ax] = hi[u_ax] if a else lo[u_ax]
                p[v_ax] = hi[v_ax] if b else lo[v_ax]
                quad.append(p)
            base = len(pos)
            pos.extend(quad)
            normal = np.zeros(3)
            normal[axis] = 1.0 if side else -1.0
            tri = np.array([[0, 1, 2], [0, 2, 3]])
            q = np.array(quad)
            n_tri = np.cross(q[1] - q[0], q[2] - q[0])
            if (np.dot(n_tri, normal) < 0) != inward:
                tri = tri[:, ::-1]
            faces.extend((tri + base).tolist())
    return finish_mesh("box", np.array(pos), np.array(faces))


def test_closed_room_and_object_pressed_into_a_wall_do_not_leak():
    """Inside a closed room no ray escapes, so every visible point's transfer is exactly 0.

    The check is independent of the baker's rules: it samples points on the
    surfaces, keeps those a viewer inside the room can see (inside the room,
    outside the cube, by the box inequalities), and reads the dilated texture
    bilinearly there as the renderer does.
    """
    room = _box((-1, -1, -1), (1, 1, 1), inward=True)
    cube = _box((0.4, -0.3, -0.3), (1.04, 0.3, 0.3), inward=False)  # pressed 0.04 into the wall x = 1
    pos = np.vstack([room.positions, cube.positions])
    faces = np.vstack([room.faces, cube.faces + room.n_vertices])
    scene = finish_mesh("scene", pos, faces, normals=np.vstack([room.normals, cube.normals]))
    size = 64
    bake = bake_texture_mesh(scene, size, BakeOptions(order=2, rays=128, seed=0), padding=2)
    assert bake.stats["buried"] > 0
    rng = np.random.default_rng(1)
    b = rng.dirichlet([1, 1, 1], size=len(bake.faces) * 400)
    fi = np.repeat(np.arange(len(bake.faces)), 400)
    p = np.einsum("nk,nkj->nj", b, bake.positions[bake.faces[fi]])
    uv = np.einsum("nk,nkj->nj", b, bake.uvs[bake.faces[fi]])
    on_room = fi < room.n_faces  # xatlas keeps the triangle order
    under_cube = np.all((p > (0.4, -0.3, -0.3)) & (p < (1.04, 0.3, 0.3)), axis=1)
    visible = np.where(on_room, ~under_cube, p[:, 0] < 1.0 - 1e-6)
    img = transfer_image(bake)[:, :, 0, 0]
    got = bilinear(img[:, :, None], uv[visible])[:, 0]
    assert visible.sum() > 1000
    assert np.abs(got).max() == 0.0, np.abs(got).max()
    # The same scene with the burial rule off: light from outside the room reaches visible pixels.
    at = make_atlas(scene, size, "auto", 2)
    tex = rasterize_texels(at.mesh.positions, at.mesh.normals, at.mesh.faces, at.mesh.uvs, at.size)
    leaky = bake_texels(at.mesh, tex, BakeOptions(order=2, rays=128, seed=0), backface_tolerance=1.0).transfer
    img2, _ = dilate(tex.image(leaky[:, 0, :1]), tex.mask(), 2)
    assert np.abs(bilinear(img2, uv[visible])).max() > 0.01


def test_uv0_is_checked():
    plane, _ = _plane_on_texel_centres()
    check_uv_atlas(plane, (16, 16))
    tri_uv = [[0.1, 0.1], [0.8, 0.2], [0.3, 0.9]]
    overlapping = finish_mesh(  # two triangles apart in space, one place in UV
        "o",
        np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [2, 0, 0], [3, 0, 0], [2, 0, 1.0]]),
        np.array([[0, 2, 1], [3, 5, 4]]),
        uvs=np.array(tri_uv + tri_uv),
    )
    with pytest.raises(InputError, match="overlap"):
        check_uv_atlas(overlapping, (16, 16))
    with pytest.raises(InputError, match="no texture coordinates"):
        make_atlas(grid_plane(2), 16, "uv0")
    with pytest.raises(InputError, match="outside 0..1"):
        check_uv_atlas(finish_mesh("w", plane.positions, plane.faces, uvs=plane.uvs * 2), (16, 16))
    with pytest.raises(ValueError, match="16..8192"):
        make_atlas(plane, 8, "uv0")


def test_relight_and_lightmap_are_the_dot_product():
    plane, cr = _plane_on_texel_centres()
    bake = bake_texture_mesh(plane, 16, BakeOptions(mode="unshadowed", order=2, channels=3), atlas="uv0", padding=1)
    light = np.random.default_rng(0).normal(size=(4, 3))
    rad = relight_texture_bake(bake, light)
    np.testing.assert_allclose(rad, np.einsum("nck,kc->nc", np.repeat(bake.transfer, 1, 1), light), rtol=1e-5)
    img = lightmap(bake, rad)
    c, r = bake.texel_index[:, 0], bake.texel_index[:, 1]
    np.testing.assert_allclose(img[r, c], rad, rtol=1e-6)
