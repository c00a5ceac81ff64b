"""Hard edges (issue 24): a mesh without normals has its normals split at a crease angle.

A box used to get angle-weighted normals smoothed across every edge (a corner's normal 54 degrees off
each face), so a room made of boxes baked a dark lens on the floor at the wall.  Here: the split itself
(a cube, an icosphere, every mesh format, colours and UVs kept), then the box room baked per vertex
and per texel, relit under constant white light and compared with the exact form factors between the
floor and the wall (written below in closed form), then the flag's one-line errors.
"""

from __future__ import annotations

import math

import numpy as np
import pygltflib as g
import pytest
import trimesh

from prtkit.cli import main
from prtkit.errors import ParameterError
from prtkit.geometry import angle_weighted_normals, face_normals, finish_mesh, load_mesh
from prtkit.geometry.mesh import DEFAULT_CREASE_ANGLE, crease_split
from prtkit.io.glb_builder import GlbBuilder
from prtkit.kinds.registry import load_any
from prtkit.lights.analytic import constant

# ---------------------------------------------------------------------------
# mesh files without normals


def write_obj(path, v, f, vn=None):
    lines = ["v " + " ".join(repr(float(x)) for x in p) for p in v]
    if vn is not None:
        lines += ["vn " + " ".join(repr(float(x)) for x in n) for n in vn]
        lines += ["f " + " ".join(f"{i + 1}//{i + 1}" for i in t) for t in f]
    else:
        lines += ["f " + " ".join(str(i + 1) for i in t) for t in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_glb(path, v, f, uvs=None, normals=None):
    b = GlbBuilder()
    attrs = {"POSITION": b.add(np.asarray(v, np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True)}
    if normals is not None:
        attrs["NORMAL"] = b.add(np.asarray(normals, np.float32), "VEC3", g.FLOAT, g.ARRAY_BUFFER)
    if uvs is not None:
        attrs["TEXCOORD_0"] = b.add(np.asarray(uvs, np.float32), "VEC2", g.FLOAT, g.ARRAY_BUFFER)
    indices = b.add(np.asarray(f, np.uint32).reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    path.write_bytes(b.single_mesh(attrs, indices, {}))
    return path


def write_mesh(path, v, f):
    """``v, f`` as the file ``path`` (by its suffix) with no normals in it."""
    suffix = path.suffix
    if suffix == ".obj":
        return write_obj(path, v, f)
    if suffix == ".glb":
        return write_glb(path, v, f)
    m = trimesh.Trimesh(v, f, process=False)
    if suffix == ".ply":
        path.write_bytes(trimesh.exchange.ply.export_ply(m, encoding="binary", vertex_normal=False))
    else:
        path.write_text(trimesh.exchange.off.export_off(m))
    return path


def cube():
    c = trimesh.creation.box()
    return np.asarray(c.vertices, float), np.asarray(c.faces, np.int64)


def assert_flat(mesh):
    """Every corner's vertex normal is its face's normal, and the faces are where the file put them."""
    fn, _ = face_normals(mesh.positions, mesh.faces)
    np.testing.assert_allclose(mesh.normals[mesh.faces], np.repeat(fn[:, None], 3, axis=1), atol=1e-12)


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".off", ".glb"])
def test_a_cube_without_normals_is_split_at_the_default_angle(tmp_path, suffix):
    v, f = cube()
    path = write_mesh(tmp_path / f"cube{suffix}", v, f)
    mesh = load_mesh(path)
    assert mesh.n_vertices == 24 and mesh.n_faces == 12
    assert_flat(mesh)
    # The file's vertices first, in its order; the copies have their positions exactly; same triangles.
    np.testing.assert_array_equal(
        mesh.positions[:8], v.astype(mesh.positions.dtype) if suffix != ".glb" else v.astype(np.float32)
    )
    assert {tuple(p) for p in mesh.positions} == {tuple(p) for p in mesh.positions[:8]}
    np.testing.assert_array_equal(mesh.positions[mesh.faces], mesh.positions[:8][f])
    assert mesh.stats["crease_split_vertices"] == 16
    faces, source = crease_split(v, f)  # the arrays' own split: the same
    np.testing.assert_array_equal(faces, mesh.faces)
    np.testing.assert_array_equal(mesh.positions[8:], mesh.positions[source])
    # The same split every run.
    again = load_mesh(path)
    np.testing.assert_array_equal(again.faces, mesh.faces)
    np.testing.assert_array_equal(again.normals, mesh.normals)


def test_at_180_degrees_the_cube_is_smooth(tmp_path):
    v, f = cube()
    mesh = load_mesh(write_obj(tmp_path / "cube.obj", v, f), crease_angle=180)
    assert mesh.n_vertices == 8
    np.testing.assert_array_equal(mesh.faces, f)
    np.testing.assert_allclose(mesh.normals, v / np.linalg.norm(v, axis=1)[:, None], atol=1e-12)
    assert mesh.normals.tobytes() == angle_weighted_normals(v, f).tobytes()
    assert "crease_split_vertices" not in mesh.stats


def test_an_icosphere_is_not_split_at_the_default_angle(tmp_path):
    s = trimesh.creation.icosphere(subdivisions=2)
    v, f = np.asarray(s.vertices), np.asarray(s.faces)
    mesh = load_mesh(write_obj(tmp_path / "ball.obj", v, f))
    assert mesh.n_vertices == len(v)
    np.testing.assert_array_equal(mesh.faces, f)
    assert mesh.normals.tobytes() == angle_weighted_normals(v, f).tobytes()
    assert mesh.stats["normals"] == "computed (angle-weighted)"


def test_a_small_crease_angle_splits_a_coarse_sphere_and_0_splits_every_edge():
    ico = trimesh.creation.icosphere(subdivisions=0)  # neighbouring faces at 41.8 degrees
    v, f = np.asarray(ico.vertices), np.asarray(ico.faces)
    assert finish_mesh("ico", v, f, crease_angle=DEFAULT_CREASE_ANGLE).n_vertices == 60  # every face on its own
    assert finish_mesh("ico", v, f).n_vertices == 12  # arrays keep their vertices unless asked
    assert finish_mesh("ico", v, f, crease_angle=45).n_vertices == 12
    plane = finish_mesh("quad", [[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], [[0, 2, 1], [0, 3, 2]], crease_angle=0)
    assert plane.n_vertices == 4  # coplanar faces stay together even at 0


def test_colours_and_uvs_go_with_the_split_vertices(tmp_path):
    v, f = cube()
    rgb = np.linspace(0.0, 1.0, 24).reshape(8, 3)
    uvs = np.linspace(0.0, 1.0, 16).reshape(8, 2)
    mesh = finish_mesh("cube", v, f, albedo=rgb, uvs=uvs, crease_angle=DEFAULT_CREASE_ANGLE)
    assert mesh.n_vertices == 24
    # Each vertex's copies carry its colour and its texture coordinates: the same by position.
    src = [int(np.flatnonzero(np.all(v == p, axis=1))[0]) for p in mesh.positions]
    np.testing.assert_array_equal(mesh.albedo, rgb[src])
    np.testing.assert_array_equal(mesh.uvs, uvs[src])
    # Through a file too: a PLY with vertex colours (the fast reader), a .glb with TEXCOORD_0.
    m = trimesh.Trimesh(v, f, vertex_colors=(np.arange(24).reshape(8, 3) * 10).astype(np.uint8), process=False)
    (tmp_path / "c.ply").write_bytes(trimesh.exchange.ply.export_ply(m, vertex_normal=False))
    ply = load_mesh(tmp_path / "c.ply")
    assert ply.n_vertices == 24 and ply.albedo is not None
    np.testing.assert_array_equal(ply.albedo, ply.albedo[:8][src])
    glb = load_mesh(write_glb(tmp_path / "c.glb", v, f, uvs))
    assert glb.n_vertices == 24 and glb.uvs is not None
    np.testing.assert_allclose(glb.uvs, uvs[src], atol=1e-7)


def test_a_mesh_with_normals_keeps_its_own(tmp_path):
    v, f = cube()
    vn = v / np.linalg.norm(v, axis=1)[:, None]
    glb = load_mesh(write_glb(tmp_path / "smooth.glb", v, f, normals=vn))
    assert glb.n_vertices == 8 and glb.stats["normals"] == "from file"
    np.testing.assert_allclose(glb.normals, vn, atol=1e-7)
    # A PLY's nx/ny/nz and an OBJ's vn are not read (they never were), but the vertices stay the file's.
    m = trimesh.Trimesh(v, f, vertex_normals=vn, process=False)
    (tmp_path / "smooth.ply").write_bytes(trimesh.exchange.ply.export_ply(m, vertex_normal=True))
    for path in (write_obj(tmp_path / "smooth.obj", v, f, vn), tmp_path / "smooth.ply"):
        mesh = load_mesh(path)
        assert mesh.n_vertices == 8 and "crease_split_vertices" not in mesh.stats, path
        np.testing.assert_array_equal(mesh.faces, f)


@pytest.mark.parametrize("bad", [-1.0, 180.5, math.nan, math.inf, "40", True])
def test_a_bad_crease_angle_names_the_parameter(tmp_path, bad):
    v, f = cube()
    path = write_obj(tmp_path / "cube.obj", v, f)
    for call in (lambda: load_mesh(path, crease_angle=bad), lambda: finish_mesh("c", v, f, crease_angle=bad)):
        with pytest.raises(ParameterError) as info:
            call()
        assert info.value.parameter == "crease_angle" and "0..180" in info.value.problem


def test_the_default_is_a_modelling_tools_angle():
    assert 30.0 <= DEFAULT_CREASE_ANGLE <= 45.0


# ---------------------------------------------------------------------------
# the box room against the exact form factors


def form_factor(p, n, polygon) -> float:
    """Exact unoccluded form factor from a differential area at ``p`` (normal ``n``) to a planar polygon.

    Lambert's closed form for a point and a polygon (Baum, Rushmeier & Winget 1989, eq. 6):
    F = 1/(2 pi) sum over the edges of the angle the edge subtends at p times n . (unit normal of the
    triangle p, v_i, v_i+1); exact for a polygon above the point's tangent plane.
    """
    r = np.asarray(polygon, float) - np.asarray(p, float)
    total = 0.0
    for a, b in zip(r, np.roll(r, -1, axis=0)):
        c = np.cross(a, b)
        total += math.atan2(np.linalg.norm(c), a @ b) * (np.asarray(n, float) @ c) / np.linalg.norm(c)
    return abs(total) / (2 * math.pi)


def test_the_form_factor_reference():
    up = (0.0, 1.0, 0.0)
    # An (almost) infinite wall takes half the hemisphere of a floor point, whatever its distance.
    assert form_factor((0, 0, 0.5), up, [[-1e6, 0, 0], [1e6, 0, 0], [1e6, 1e6, 0], [-1e6, 1e6, 0]]) == pytest.approx(
        0.5, abs=1e-5
    )
    # An infinitely wide wall of height h at distance c: (1 - c / sqrt(c^2 + h^2)) / 2 (the 2-D strip).
    c, h = 0.7, 1.3
    strip = [[-1e7, 0, 0], [1e7, 0, 0], [1e7, h, 0], [-1e7, h, 0]]
    assert form_factor((0, 0, c), up, strip) == pytest.approx(0.5 * (1 - c / math.hypot(c, h)), abs=1e-6)


#: The room: a 2 x 0.2 x 2 floor box (top at y = 0) and a 2 x 2.2 x 0.2 wall box behind it, its front
#: at z = -1 from y = -0.2 (no gap at the seam) to 2: two closed boxes, each with its 8 shared corners.
WALL_FRONT = [[-1, 0, -1], [1, 0, -1], [1, 2, -1], [-1, 2, -1]]  # the part the floor sees
FLOOR_TOP = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]
#: Points closer than this to the seam are left out: a ray origin there lies on the other plane.
SEAM = 0.03


def room(subdivisions: int):
    floor = trimesh.creation.box(extents=(2.0, 0.2, 2.0))
    floor.apply_translation((0.0, -0.1, 0.0))
    wall = trimesh.creation.box(extents=(2.0, 2.2, 0.2))
    wall.apply_translation((0.0, 0.9, -1.1))
    boxes = []
    for b in (floor, wall):
        for _ in range(subdivisions):
            b = b.subdivide()
        boxes.append(b)
    m = trimesh.util.concatenate(boxes)
    return np.asarray(m.vertices), np.asarray(m.faces)


def exact_and_selected(points, face_n):
    """For sample points on faces of normal ``face_n``: (selected, exact relit value 1 - F) of those on the
    floor's top (seeing the wall) and on the wall's front above the floor (seeing the floor)."""
    on_floor = (face_n[:, 1] > 0.999) & (np.abs(points[:, 1]) < 1e-6) & (points[:, 2] > -1 + SEAM)
    on_wall = (face_n[:, 2] > 0.999) & (np.abs(points[:, 2] + 1) < 1e-6) & (points[:, 1] > SEAM)
    exact = np.full(len(points), np.nan)
    for i in np.flatnonzero(on_floor):
        exact[i] = 1.0 - form_factor(points[i], (0, 1, 0), WALL_FRONT)
    for i in np.flatnonzero(on_wall):
        exact[i] = 1.0 - form_factor(points[i], (0, 0, 1), FLOOR_TOP)
    sel = on_floor | on_wall
    return sel, exact


def rms(a) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def bake_room(tmp_path, name, v, f, *flags):
    src = write_obj(tmp_path / f"{name}.obj", v, f)
    out = tmp_path / f"{name}{'-'.join(flags)}.npz"
    assert main(["bake", str(src), "-o", str(out), "--rays", "256", "--order", "2", "--quiet", *flags]) == 0
    return load_any(out)


def vertex_errors(bake):
    """Relit (constant white light, albedo 1) minus exact, at every vertex of the floor's top triangles
    and of the wall's front ones: each vertex taken with the face normal of a triangle it belongs to."""
    radiance = np.asarray(bake.transfer[:, 0] @ constant(1.0, bake.order)[:, 0])  # (V,)
    fn, _ = face_normals(np.asarray(bake.positions, float), bake.faces)
    corners = bake.faces.ravel()
    corner_n = np.repeat(fn, 3, axis=0)
    sel, exact = exact_and_selected(np.asarray(bake.positions, float)[corners], corner_n)
    vertices, first = np.unique(corners[sel], return_index=True)
    return radiance[vertices] - exact[sel][first]


def test_the_box_room_per_vertex_matches_the_exact_form_factors(tmp_path):
    v, f = room(subdivisions=2)  # 5 x 5 vertices a box face
    split = bake_room(tmp_path, "room", v, f)
    smooth = bake_room(tmp_path, "room", v, f, "--crease-angle", "180")
    assert smooth.n_vertices == len(v) and split.n_vertices > len(v)  # the bake stores the split vertices
    assert np.allclose(np.linalg.norm(split.normals, axis=1), 1.0)
    e_split, e_smooth = vertex_errors(split), vertex_errors(smooth)
    assert len(e_split) == len(e_smooth) > 30
    # Right (256 rays: about 0.005 here), and the fix matters: normals bent at every box edge (0.065 here).
    assert rms(e_split) < 0.015, rms(e_split)
    assert rms(e_smooth) > 4 * rms(e_split) and rms(e_smooth) > 0.04, (rms(e_smooth), rms(e_split))


def test_the_box_room_per_texel_matches_the_exact_form_factors(tmp_path):
    from prtkit.kinds.texture.model import rebuild_texels, relight_texture_bake

    v, f = room(subdivisions=0)  # 24 triangles: the floor's top is two, its normals from its 4 corners
    errors = {}
    for angle in ("40", "180"):
        bake = bake_room(tmp_path, "room", v, f, "--texture", "64", "--crease-angle", angle)
        radiance = relight_texture_bake(bake, constant(1.0, bake.order))[:, 0]
        texels = rebuild_texels(bake)
        fn, _ = face_normals(np.asarray(bake.positions, float), bake.faces)
        inside = texels.depth < 0
        sel, exact = exact_and_selected(np.asarray(bake.texel_positions, float), fn[texels.face])
        sel &= inside
        assert sel.sum() > 300
        errors[angle] = radiance[sel] - exact[sel]
    # 0.005 and 0.135 here (issue 24 measured 0.0028 and 0.163 at --texture 256).
    assert rms(errors["40"]) < 0.015, rms(errors["40"])
    assert rms(errors["180"]) > 5 * rms(errors["40"]) and rms(errors["180"]) > 0.05, rms(errors["180"])


# ---------------------------------------------------------------------------
# every bake path takes the flag; its errors


@pytest.mark.parametrize(
    "flags",
    [
        [],
        ["--basis", "wavelet", "--cube-size", "2"],
        ["--adaptive", "--max-subdiv", "0"],
        ["--glb"],
        ["--batch"],
    ],
    ids=["sh", "wavelet", "adaptive", "glb", "batch"],
)
def test_every_bake_path_takes_the_crease_angle(tmp_path, flags):
    v, f = cube()
    src = write_obj(tmp_path / "cube.obj", v, f)
    counts = {}
    for angle in ("40", "180"):
        out_dir = tmp_path / f"out{angle}"
        if flags == ["--batch"]:
            out_dir.mkdir()
            args, out = ["--out-dir", str(out_dir)], out_dir / "cube.npz"
        else:
            out = out_dir.with_suffix(".glb" if flags == ["--glb"] else ".npz")
            args = ["-o", str(out), *(a for a in flags if a != "--glb")]
        assert main(["bake", str(src), *args, "--rays", "8", "--quiet", "--crease-angle", angle]) == 0
        bake = load_any(out)
        counts[angle] = bake.n_vertices
        if angle == "40":
            fn, _ = face_normals(np.asarray(bake.positions, float), bake.faces)
            np.testing.assert_allclose(bake.normals[bake.faces], np.repeat(fn[:, None], 3, axis=1), atol=1e-6)
    assert counts == {"40": 24, "180": 8}


def test_a_relit_ply_carries_the_split_vertices(tmp_path):
    v, f = cube()
    src = write_obj(tmp_path / "cube.obj", v, f)
    assert main(["bake", str(src), "-o", str(tmp_path / "b.npz"), "--rays", "8", "--quiet"]) == 0
    light = tmp_path / "l.json"
    from prtkit.lights.io import save_light

    save_light(light, constant(1.0, 4))
    out = tmp_path / "r.ply"
    assert main(["relight", str(tmp_path / "b.npz"), "--light", str(light), "-o", str(out), "--quiet"]) == 0
    assert len(trimesh.load(str(out), process=False).vertices) == 24


@pytest.mark.parametrize("value", ["200", "-5", "abc", "nan"])
def test_a_bad_crease_angle_is_one_line_naming_the_flag(tmp_path, capsys, value):
    v, f = cube()
    src = write_obj(tmp_path / "cube.obj", v, f)
    out = tmp_path / "b.npz"
    capsys.readouterr()
    try:
        rc = main(["bake", str(src), "-o", str(out), "--rays", "8", "--quiet", f"--crease-angle={value}"])
    except SystemExit as exc:  # refused by argparse (not a number): its one line, exit status 2
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("prtkit: error: --crease-angle: "), err
    assert not out.exists()


def test_the_bake_records_how_its_normals_were_made(tmp_path):
    v, f = cube()
    write_obj(tmp_path / "c.obj", v, f)
    write_glb(tmp_path / "n.glb", v, f, normals=np.asarray(v, float) / np.linalg.norm(v, axis=1)[:, None])
    for name, args, normals, angle in (
        ("c.obj", ["--crease-angle", "30"], "computed (angle-weighted, split at creases over 30 degrees)", 30.0),
        ("c.obj", ["--crease-angle", "180"], "computed (angle-weighted)", 180.0),
        ("n.glb", [], "from file", None),  # a glTF's NORMAL (an OBJ's vn is not read: docs/baking.md)
    ):
        out = tmp_path / f"{name}.{len(args)}.npz"
        assert main(["bake", str(tmp_path / name), "-o", str(out), "--rays", "4", "--order", "2", "-q", *args]) == 0
        meta = load_any(out).meta
        assert meta["normals"] == normals and meta.get("crease_angle") == angle, meta
