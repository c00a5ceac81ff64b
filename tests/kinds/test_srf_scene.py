"""Source radiance fields in dynamic scenes: a lamp (an emissive box in a shade open at the bottom) over a floor,
moving and turning, with a blocker between, against brute-force ray casting of each frame's geometry; the
cache; hostile emissive materials."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
import trimesh

from meshes import grid_plane
from prtkit.errors import InputError
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.fields import prepare_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.sources import prepare_sources, scene_emission, shade_frame_sources, sources_cache_path
from prtkit.sh import eval_basis, gaunt_tensor
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions

LE = np.array([6.0, 5.0, 3.0])  # emissiveFactor (1, 5/6, 1/2) x emissiveStrength 6
ORDER = 4
OPT = FieldOptions(order=ORDER, shells=10, n_theta=13, n_phi=24, rays=256)


def lamp():
    """(vertices, faces, emitter face count): an emissive 0.16 cube high inside a 0.5 cube shade without its
    bottom (light leaves downwards only, in a cone of about 50 degrees), centred on the lamp's origin."""
    bulb = trimesh.creation.box(extents=(0.16, 0.16, 0.16))
    bulb.apply_translation([0.0, 0.1, 0.0])
    shade = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    keep = shade.face_normals[:, 1] > -0.5  # drop the two bottom triangles
    v = np.vstack([bulb.vertices, shade.vertices])
    f = np.vstack([bulb.faces, shade.faces[keep] + len(bulb.vertices)])
    return v, f, len(bulb.faces)


def quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def edit_glb(glb: bytes, edit) -> bytes:
    """``glb`` with its JSON chunk passed through ``edit(dict)`` (the BIN chunk kept as it is)."""
    n = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + n])
    edit(doc)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = glb[20 + n :]
    return (
        b"glTF"
        + struct.pack("<II", 2, 20 + len(text) + len(rest))
        + struct.pack("<I", len(text))
        + b"JSON"
        + text
        + rest
    )


def make_emissive(doc, mesh_index: int, emitter_faces: int, strength=6.0, factor=None) -> None:
    """Split mesh ``mesh_index``'s one primitive into its first ``emitter_faces`` triangles, given an emissive
    material (KHR_materials_emissive_strength), and the rest, keeping the plain one."""
    prim = doc["meshes"][mesh_index]["primitives"][0]
    acc = doc["accessors"][prim["indices"]]
    rest = dict(acc, count=acc["count"] - 3 * emitter_faces, byteOffset=acc.get("byteOffset", 0) + 12 * emitter_faces)
    acc["count"] = 3 * emitter_faces
    doc["accessors"].append(rest)
    doc["materials"].append(
        {
            "emissiveFactor": list(LE / 6.0) if factor is None else factor,
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": strength}},
        }
    )
    shade = dict(prim, indices=len(doc["accessors"]) - 1)
    prim["material"] = len(doc["materials"]) - 1
    doc["meshes"][mesh_index]["primitives"].append(shade)
    doc.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")


def lamp_scene(path, blocker=False, strength=6.0, factor=None):
    v, f, bulb = lamp()
    plane = grid_plane(20, 4.0)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec(
            "lamp",
            v,
            f,
            times=np.array([0.0, 1.0]),
            translations=[[0.0, 1.1, 0.0], [0.45, 0.95, -0.3]],
            rotations=[quat((1, 0, 0), 0), quat((1, 0, 0.6), 35)],
        ),
    ]
    if blocker:
        plate = trimesh.creation.box(extents=(0.5, 0.04, 0.5))
        specs.append(NodeSpec("plate", plate.vertices, plate.faces, translation=(0.3, 0.5, 0.1)))
    glb = edit_glb(scene_glb(specs), lambda doc: make_emissive(doc, 1, bulb, strength, factor))
    path.write_bytes(glb)
    return path


def posed(v, m):
    return v @ m[:3, :3].T + m[:3, 3]


def cone_directions(p, center, radius, rays, rng):
    """(w (rays, 3), solid angle per ray): random directions from ``p``, uniform over the cone that holds the
    sphere (center, radius)."""
    axis = (center - p) / np.linalg.norm(center - p)
    cos_a = math.sqrt(1 - min(1.0, (radius / np.linalg.norm(center - p)) ** 2))
    ct = 1 - rng.random(rays) * (1 - cos_a)
    ph = 2 * np.pi * rng.random(rays)
    e1 = np.cross(axis, [0.3, 0.1, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    st = np.sqrt(1 - ct**2)
    w = ct[:, None] * axis + (st * np.cos(ph))[:, None] * e1 + (st * np.sin(ph))[:, None] * e2
    return w, 2 * np.pi * (1 - cos_a) / rays


def enclosing(v):
    c = 0.5 * (v.min(0) + v.max(0))
    return c, 1.01 * np.linalg.norm(v - c, axis=1).max()


def frame_meshes(ps, t, blocker):
    """The lamp (bulb faces first) and, with ``blocker``, the plate, posed at time t: trimesh meshes."""
    world = ps.scene.world_matrices(t)
    v, f, bulb = lamp()
    lamp_mesh = trimesh.Trimesh(posed(v, world[ps.objects[1].node]), f, process=False)
    if not blocker:
        return lamp_mesh, bulb, None
    plate = ps.objects[2].mesh
    return (
        lamp_mesh,
        bulb,
        trimesh.Trimesh(posed(plate.positions, world[ps.objects[2].node]), plate.faces, process=False),
    )


def arriving(mesh, bulb, p, w):
    """Radiance (rays, 3) along rays p + t w: LE where the first hit on ``mesh`` is the front of a bulb face."""
    tri = mesh.ray.intersects_first(np.tile(p, (len(w), 1)), w)
    lit = np.zeros(len(w), bool)
    hit = (tri >= 0) & (tri < bulb)
    lit[hit] = (mesh.face_normals[tri[hit]] * w[hit]).sum(1) < 0
    return np.where(lit[:, None], LE, 0.0)


def brute_force_floor(ps, t, rays, rng, blocker=False, order=ORDER):
    """(exact, order-n) radiance (V, 3) of the floor: Monte Carlo over the cone that holds the bulb (no other ray
    carries light), each ray's first hit on the posed lamp (and blocker) by trimesh's ray caster.  exact: times
    the clamped cosine / pi; order-n: times the floor's own transfer T . Y(w) (what T . S integrates), so the
    second isolates the fields from the SH order's truncation of the cosine."""
    lamp_mesh, bulb, plate = frame_meshes(ps, t, blocker)
    mesh = lamp_mesh if plate is None else trimesh.util.concatenate([lamp_mesh, plate])  # the lamp's faces first
    c, big = enclosing(lamp_mesh.vertices[np.unique(lamp_mesh.faces[:bulb])])
    floor = ps.objects[0]
    exact, sh = np.zeros((floor.mesh.n_vertices, 3)), np.zeros((floor.mesh.n_vertices, 3))
    for i, p in enumerate(floor.mesh.positions):
        w, weight = cone_directions(p, c, big, rays, rng)
        radiance = arriving(mesh, bulb, p, w)
        exact[i] = weight * (np.maximum(w[:, 1], 0.0) / np.pi) @ radiance
        sh[i] = weight * (eval_basis(w, order) @ floor.transfer[i, 0]) @ radiance
    return exact, sh


def brute_force_triple_product(ps, t, rays, rng, order):
    """The floor's T . (S * V) (V, 3) with S (the lamp's radiance) and V (1 - the plate's occlusion) each projected
    to SH by Monte Carlo at every floor vertex and their product truncated to ``order`` (Gaunt coefficients): what
    the fields compute, but for their bake and look-up."""
    lamp_mesh, bulb, plate = frame_meshes(ps, t, True)
    c, big = enclosing(lamp_mesh.vertices[np.unique(lamp_mesh.faces[:bulb])])
    pc, pb = enclosing(plate.vertices)
    g = gaunt_tensor(order, order, order)
    floor = ps.objects[0]
    out = np.zeros((floor.mesh.n_vertices, 3))
    for i, p in enumerate(floor.mesh.positions):
        w, weight = cone_directions(p, c, big, rays, rng)
        s = weight * eval_basis(w, order).T @ arriving(lamp_mesh, bulb, p, w)
        w, weight = cone_directions(p, pc, pb, rays, rng)
        v = -weight * eval_basis(w, order).T @ (plate.ray.intersects_first(np.tile(p, (rays, 1)), w) >= 0)
        v[0] += math.sqrt(4 * math.pi)
        out[i] = np.einsum("i,j,ijk,kc->c", floor.transfer[i, 0], v, g, s)
    return out


def rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = lamp_scene(tmp_path_factory.mktemp("srf") / "lamp.glb", blocker=False)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=ORDER), spheres=4, cache=False)
    return ps, prepare_sources(ps, OPT, cache=False)


def test_a_shaded_lamp_moving_and_turning_lights_the_floor_as_ray_casting_says(scene):
    ps, sources = scene
    assert sources[0] is None and sources[1] is not None  # the floor emits nothing; the lamp, open, is a source
    n = ps.objects[0].mesh.n_vertices
    rng = np.random.default_rng(5)
    for t in (0.0, 1.0):
        got = shade_frame_sources(ps, None, sources, t)[:n]
        exact, sh = brute_force_floor(ps, t, 3000, rng)
        peak = exact[:, 0].max()
        e_sh, e_exact = rms(got, sh) / peak, rms(got, exact) / peak
        print(
            f"t={t:.0f}: floor rms / peak {peak:.3f}: against the order-{ORDER} brute force {e_sh:.4f}, against the"
            f" exact {e_exact:.4f} (the order-{ORDER} brute force against the exact: {rms(sh, exact) / peak:.4f})"
        )
        assert e_sh < 0.03  # the field's look-up and bake
        assert e_exact < 0.08  # plus the SH order's truncation of the cosine against a small bright source
        # Outside the shade's cone of light the floor stays dark, but for the look-up's blur at the cone's edge.
        pos = ps.objects[0].mesh.positions
        dark, lit = exact[:, 0] == 0, pos[exact[:, 0] > 0]
        far = dark & (np.array([np.linalg.norm(lit - p, axis=1).min() for p in pos]) > 0.4)
        print(
            f"  dark vertices: {dark.sum()}, max {np.abs(got[dark]).max() / peak:.4f} of the peak; 0.4 from the light:"
            f" {far.sum()}, max {np.abs(got[far]).max() / peak:.4f}"
        )
        assert far.sum() > n // 4 and np.abs(got[far]).max() < 0.01 * peak


#: (bound on the rms / peak against the brute-force triple product, on the relative error of the light the plate
#: takes) per SH order.  What the orders miss against ray casting is the product's truncation (the plate's sharp
#: shadow times the small bulb), not the fields: measured 0.022 rms / peak against the triple product at both
#: orders, and the light the plate takes 22% short of ray casting's at order 4, 11% over at order 6.
BLOCKED = {4: (0.035, 0.3), 6: (0.035, 0.15)}


@pytest.mark.parametrize("order", list(BLOCKED))
def test_a_blocker_between_lamp_and_floor_darkens_as_ray_casting_says(tmp_path, order):
    path = lamp_scene(tmp_path / "blocked.glb", blocker=True)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=order), spheres=4, cache=False)
    opt = FieldOptions(order=order, shells=10, n_theta=13, n_phi=24, rays=256)
    fields = prepare_fields(ps, opt, cache=False)
    sources = prepare_sources(ps, opt, cache=False)
    assert fields[2] is not None and sources[2] is None  # the plate blocks and does not emit
    n = ps.objects[0].mesh.n_vertices
    rng = np.random.default_rng(9)
    open_sky = brute_force_floor(ps, 0.0, 3000, rng, order=order)[0]
    exact = brute_force_floor(ps, 0.0, 3000, rng, blocker=True, order=order)[0]
    triple = brute_force_triple_product(ps, 0.0, 3000, rng, order)
    by_fields = shade_frame_sources(ps, fields, sources, 0.0)[:n]
    by_spheres = shade_frame_sources(ps, None, sources, 0.0)[:n]
    unblocked = shade_frame_sources(ps, fields[:2] + [None], sources, 0.0)[:n]
    peak = open_sky[:, 0].max()
    lost_ref = float((open_sky - exact)[:, 0].sum())
    lost = float((unblocked - by_fields)[:, 0].sum())
    print(
        f"order {order}, blocked floor rms / peak: fields against the brute-force triple product"
        f" {rms(by_fields, triple) / peak:.4f}, against the exact {rms(by_fields, exact) / peak:.4f}, the sphere set"
        f" against the exact {rms(by_spheres, exact) / peak:.4f}; light the plate takes {lost:.3f}, ray casting"
        f" {lost_ref:.3f}"
    )
    assert lost_ref > 0.1 * float(open_sky[:, 0].sum())  # the plate takes a real part of the light
    rms_bound, lost_bound = BLOCKED[order]
    assert rms(by_fields, triple) / peak < rms_bound
    assert abs(lost - lost_ref) < lost_bound * lost_ref


def test_the_emission_of_each_face_follows_its_primitives_material(tmp_path):
    path = lamp_scene(tmp_path / "lamp.glb")
    path.write_bytes(edit_glb(path.read_bytes(), lambda doc: doc["materials"][2].update(doubleSided=True)))
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    emitted = scene_emission(ps)
    _, f, bulb = lamp()
    assert emitted[0] is None and len(emitted[1][0]) == len(f)
    assert np.array_equal(emitted[1][0][:bulb], np.tile(LE, (bulb, 1))) and not emitted[1][0][bulb:].any()
    assert emitted[1][1][:bulb].all() and not emitted[1][1][bulb:].any()  # doubleSided: the bulb's material only


def test_sources_are_cached_beside_the_scene(tmp_path, capsys):
    path = lamp_scene(tmp_path / "lamp.glb")
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    opt = FieldOptions(order=2, shells=3, n_theta=5, n_phi=8, rays=32)
    first = prepare_sources(ps, opt)
    assert ps.stats["sources"] == "miss" and sources_cache_path(path).exists()
    again = prepare_sources(ps, opt)
    assert ps.stats["sources"] == "hit" and np.array_equal(again[1].coeffs, first[1].coeffs)
    sources_cache_path(path).write_bytes(b"PK\x03\x04 not a zip")
    third = prepare_sources(ps, opt)
    assert ps.stats["sources"] == "miss" and np.array_equal(third[1].coeffs, first[1].coeffs)
    assert "baking the source fields again" in capsys.readouterr().err
    # A second grid's fields join the first's in the cache: alternating the two re-bakes neither.
    other = FieldOptions(order=2, shells=2, n_theta=3, n_phi=4, rays=16)
    prepare_sources(ps, other)
    assert ps.stats["sources"] == "miss"
    for o in (opt, other):
        prepare_sources(ps, o)
        assert ps.stats["sources"] == "hit", o


@pytest.mark.parametrize("strength, shown", [(float("nan"), "nan"), (-2.0, "-2.0"), ("bright", "'bright'")])
def test_a_bad_emissive_strength_is_refused_in_one_line_naming_the_file(tmp_path, strength, shown):
    path = lamp_scene(tmp_path / "bad.glb", strength=strength)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    with pytest.raises(InputError) as e:
        prepare_sources(ps, FieldOptions(order=2, shells=2, n_theta=3, n_phi=4, rays=16))
    text = str(e.value)
    assert text.startswith(str(path)) and "emissiveStrength must be a finite number >= 0" in text
    assert text.endswith(f"got {shown}") and "\n" not in text
    assert not sources_cache_path(path).exists()


@pytest.mark.parametrize("factor", [[1.5, 0.0, 0.0], [float("nan"), 0.0, 0.0], [1.0, 1.0], [-0.1, 0.0, 0.0]])
def test_a_bad_emissive_factor_is_refused_in_one_line_naming_the_file(tmp_path, factor):
    path = lamp_scene(tmp_path / "bad.glb", factor=factor)
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    with pytest.raises(InputError) as e:
        prepare_sources(ps, FieldOptions(order=2, shells=2, n_theta=3, n_phi=4, rays=16))
    text = str(e.value)
    assert text.startswith(f"{path}: material 2: emissiveFactor must be three numbers in [0, 1], got ")
    assert "\n" not in text


def test_animate_lights_the_floor_by_the_lamps_field_from_the_cli(tmp_path):
    """``prtkit animate`` adds the emissive meshes' light (under a black distant light, all there is) at both
    frames, against ray casting; ``--no-local-lights`` leaves it out; a bad emissive strength is one line."""
    import subprocess
    import sys

    import children

    path = lamp_scene(tmp_path / "lamp.glb")

    def prtkit(*args):
        proc = children.start([sys.executable, "-m", "prtkit", *map(str, args)], stderr=subprocess.PIPE, text=True)
        _, err = proc.communicate(timeout=300)
        return proc.returncode, err

    assert prtkit("light", "--constant", "0", "--order", "4", "-o", tmp_path / "l.json", "-q")[0] == 0
    common = ["--light", tmp_path / "l.json", "--order", "4", "--mode", "unshadowed", "--frames", "2", "--fps", "1"]
    for name, extra in (("lit", []), ("fields", ["--shadows", "fields"]), ("dark", ["--no-local-lights"])):
        rc, err = prtkit("animate", path, *common, *extra, "-q", "-o", tmp_path / f"{name}.npz")
        assert rc == 0, err
    assert (tmp_path / "lamp.sources.npz").exists()
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=ORDER), spheres=4, cache=False)
    n = ps.objects[0].mesh.n_vertices
    rng = np.random.default_rng(2)
    for k, t in enumerate((0.0, 1.0)):
        exact = brute_force_floor(ps, t, 3000, rng)[0]
        peak = exact[:, 0].max()
        for name in ("lit", "fields"):
            got = np.load(tmp_path / f"{name}.npz")["radiance"][k, :n]
            assert rms(got, exact) / peak < 0.05, (name, t)
            # the bulb's 8 corners (the lamp's first vertices) glow with its emission, lit by nothing else here
            bulb = np.load(tmp_path / f"{name}.npz")["radiance"][k, n : n + 8]
            assert np.allclose(bulb, LE, rtol=1e-6), (name, bulb[:2])
        assert np.all(np.load(tmp_path / "dark.npz")["radiance"] == 0)
    bad = lamp_scene(tmp_path / "bad.glb", strength=-1.0)
    rc, err = prtkit("animate", bad, *common, "-q", "-o", tmp_path / "bad.npz")
    assert rc == 2 and err.count("\n") == 1 and f"{bad}: material 2: emissiveStrength must be" in err
    assert not (tmp_path / "bad.npz").exists()
