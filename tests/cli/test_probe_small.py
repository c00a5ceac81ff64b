"""What the adversarial probe of issue 31 found in its smaller items, and the xatlas memory bomb.

Each case is the probe's reproduction on small inputs.  CLI cases run ``python -m prtkit`` in a child
(:func:`children.start`: killed when its test ends, pass or fail) with a timeout, under an address-space cap
where the probe had one.  The contract (README): exit 2 with exactly one line ``prtkit: error: ...`` on
stderr, or success; never a traceback, a native assertion or a forged second line.

References are independent of the code under test: xatlas called directly, the exact SH rotation of a
rotated node, the per-sphere sum of log-visibility, counts of lines and of calls.
"""

from __future__ import annotations

import math
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from hostile import Result, assert_refused
from meshes import icosphere
from prtkit.errors import InputError
from prtkit.io.gltf_scene import NodeSpec, scene_glb

CAP = int(2.5 * 10**9)
FAST = ["--rays", "4", "--order", "2", "--seed", "0", "--quiet"]


def _cap(memory: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return apply


def prtkit(args, cwd, *, memory: int | None = CAP, timeout: float = 240) -> Result:
    """``python -m prtkit ARGS`` in a child (under ``memory`` bytes of address space); killed at the test's end."""
    proc = children.start(
        [sys.executable, "-m", "prtkit", *[str(a) for a in args]],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=None if memory is None else _cap(memory),
    )
    out, err = proc.communicate(timeout=timeout)
    return Result(proc.returncode, out, err)


# --- 1. xatlas: far-off or huge coordinates, non-finite and degenerate input --------------------------------


@pytest.mark.parametrize("half, offset", [(5e11, 0.0), (5e11, 3e13), (1.0, 1e7)])
def test_a_box_at_5e11_bakes_a_texture_without_the_xatlas_assertion(tmp_path, half, offset):
    # The probe: xatlas printed "ASSERT: isNormalized(normal)", grew ~420 MB/s ignoring SIGTERM; under a
    # cap it segfaulted (exit 139).  xatlas only needs the shape: the bake succeeds.  In a capped child:
    # native code that runs away cannot be stopped in this process.
    box = trimesh.creation.box(extents=(2 * half,) * 3)
    box.apply_translation((offset, 0.0, 0.0))
    box.export(tmp_path / "box.obj")
    r = prtkit(["bake", "box.obj", "--texture", "16", *FAST, "-o", "t.npz"], tmp_path, timeout=120)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    assert "ASSERT" not in r.stderr and (tmp_path / "t.npz").is_file()


@pytest.mark.parametrize("half, offset", [(1e-7, 0.0), (1e-7, 1e-4)])
def test_xatlas_gets_tiny_meshes_at_unit_size(half, offset):
    # xatlas made no chart of a box under ~0.1 (its tolerances are absolute).  Only small inputs here, in
    # this process: huge ones run in a capped child (above).
    from prtkit.geometry.atlas import make_atlas
    from prtkit.geometry.mesh import Mesh

    box = trimesh.creation.box(extents=(2 * half,) * 3)
    v = np.asarray(box.vertices) + offset
    mesh = Mesh(v, np.asarray(box.faces, np.int64), np.asarray(box.vertex_normals), None, name="box")
    at = make_atlas(mesh, 64, "auto", 2)
    assert at.charts >= 1 and at.mesh.n_faces == 12
    assert np.all((at.mesh.uvs >= 0) & (at.mesh.uvs <= 1))


def test_the_atlas_of_an_ordinary_mesh_is_xatlas_own():
    """The positions xatlas gets are scaled by a power of two (exact): an ordinary mesh gets the atlas
    xatlas makes of its own float32 positions."""
    import xatlas

    from prtkit.geometry.atlas import make_atlas

    for radius in (1.0, 37.0):
        mesh = icosphere(2, radius)
        at = make_atlas(mesh, 64, "auto", 2)
        a = xatlas.Atlas()
        a.add_mesh(np.ascontiguousarray(mesh.positions, np.float32), np.ascontiguousarray(mesh.faces, np.uint32))
        pack = xatlas.PackOptions()
        pack.padding, pack.bilinear, pack.resolution = int(np.ceil(2 * 1.4)), True, 64
        a.generate(pack_options=pack)
        vmap, idx, _ = a[0]
        assert at.charts == a.chart_count
        assert np.array_equal(at.source_vertex, np.asarray(vmap, np.int64))
        assert np.array_equal(at.mesh.faces, np.asarray(idx, np.int64))


@pytest.mark.parametrize(
    "positions, message",
    [
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.inf]]), "non-finite"),
        (np.zeros((4, 3)), "no extent"),
        (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]), "no triangle with area"),
    ],
)
def test_non_finite_and_degenerate_meshes_are_refused_before_xatlas(positions, message):
    from prtkit.geometry.atlas import xatlas_positions
    from prtkit.geometry.mesh import Mesh

    faces = np.array([[0, 1, 2], [0, 2, 3]])
    mesh = Mesh(np.asarray(positions, float), faces, np.tile([0.0, 0.0, 1.0], (4, 1)), None, name="m")
    with pytest.raises(InputError, match=message) as e:
        xatlas_positions(mesh, "m.obj")
    assert "\n" not in str(e.value) and "m.obj" in str(e.value)


# --- 2. --scheduler tls:// ---------------------------------------------------------------------------------


def test_a_tls_scheduler_without_certificates_is_one_line(tmp_path):
    trimesh.creation.icosphere(1).export(tmp_path / "s.obj")
    r = prtkit(["bake", "s.obj", "--scheduler", "tls://127.0.0.1:8786", *FAST, "-o", "o.npz"], tmp_path, memory=None)
    line = assert_refused(r, tmp_path, [tmp_path / "o.npz"], "tls://127.0.0.1:8786")
    assert r.returncode == 2 and "--scheduler" in line


# --- 3. animate of a glTF without scenes -------------------------------------------------------------------

TET = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 0.2
TET_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def _tets(n: int) -> list[NodeSpec]:
    return [NodeSpec(f"t{i}", TET, TET_FACES, translation=(0.5 * (i % 8), 0.0, 0.5 * (i // 8))) for i in range(n)]


def test_animate_to_glb_of_a_gltf_without_scenes(tmp_path):
    import pygltflib as g

    from prtkit.lights import constant, save_light

    (tmp_path / "s.glb").write_bytes(scene_glb(_tets(3)))
    doc = g.GLTF2().load(str(tmp_path / "s.glb"))
    doc.scenes, doc.scene = [], None  # glTF allows a file without scenes
    doc.save(str(tmp_path / "s.glb"))
    save_light(tmp_path / "l.json", constant(1.0, 2))
    r = prtkit(
        ["animate", "s.glb", "--light", "l.json", "--order", "2", "--rays", "4", "--no-cache", "-o", "o.glb"],
        tmp_path,
    )
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    out = g.GLTF2().load(str(tmp_path / "o.glb"))
    assert out.scenes[0].nodes == [0, 1, 2]  # the root nodes


# --- 4. many mesh nodes: no Python pass per (object, blocker) pair -----------------------------------------


def test_shading_a_frame_makes_one_pass_per_object_not_per_blocker(tmp_path, monkeypatch):
    """The probe: 3,000 mesh nodes took over 90 s (quadratic).  Every receiver meets every blocker sphere (the
    method's own V x K arithmetic), but the numpy path made one Python pass per (object, sphere) pair: with
    n objects of k spheres, n (n - 1) k passes.  Counted here: the SH basis evaluations of one frame."""
    from prtkit.kinds.dynamic.scene import prepare_scene, shade_frame
    from prtkit.lights import constant
    from prtkit.sh import sphere_blockers
    from prtkit.transfer import BakeOptions

    n = 24
    (tmp_path / "s.glb").write_bytes(scene_glb(_tets(n)))
    ps = prepare_scene(tmp_path / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=2, cache=False)
    k = sum(len(o.spheres.radii) for o in ps.objects if o.spheres is not None)
    assert k >= n  # every object has spheres: a pass per pair would be >= n (n - 1)
    calls = []
    real = sphere_blockers._fast_basis
    monkeypatch.setattr(sphere_blockers, "_fast_basis", lambda d, order: calls.append(len(d)) or real(d, order))
    monkeypatch.setenv("PRTKIT_NUMBA", "0")  # the numpy path (the fused kernel has no Python loop)
    rad, _ = shade_frame(ps, constant(1.0, 2), 0.0)
    assert np.all(np.isfinite(rad))
    assert len(calls) <= 2 * n, f"{len(calls)} basis passes for {n} objects of {k} spheres in all"


def test_the_blocker_runs_sum_as_one_sphere_at_a_time():
    from prtkit.sh.sphere_blockers import sphere_log_visibility

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(7, 3))
    centers = rng.normal(size=(300, 3)) * 3
    radii = rng.uniform(0.05, 0.5, 300)
    for order in (2, 4):
        got = sphere_log_visibility(pts, centers, radii, order)
        ref = sum(sphere_log_visibility(pts, centers[k : k + 1], radii[k : k + 1], order) for k in range(300))
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)


# --- 5. a texture .glb with a rotated or non-uniformly scaled node -----------------------------------------


@pytest.fixture(scope="module")
def texture_glb(tmp_path_factory):
    d = tmp_path_factory.mktemp("texglb")
    trimesh.creation.icosphere(1).export(d / "ico.ply")
    r = prtkit(["bake", "ico.ply", "--texture", "16", "--mode", "unshadowed", *FAST, "-o", "t.glb"], d)
    assert r.returncode == 0, r.stderr[-2000:]
    return d / "t.glb"


def _with_node(src: Path, dst: Path, **fields) -> Path:
    import pygltflib as g

    doc = g.GLTF2().load(str(src))
    node = next(n for n in doc.nodes if n.mesh == 0)
    for k, v in fields.items():
        setattr(node, k, v)
    doc.save(str(dst))
    return dst


def test_a_texture_glb_follows_its_node_rotation(texture_glb, tmp_path):
    from prtkit.kinds.texture.glb import load_texture_glb
    from prtkit.sh import rotation_matrix

    half = math.sqrt(0.5)
    turned = _with_node(texture_glb, tmp_path / "r.glb", rotation=[half, 0.0, 0.0, half])  # 90 deg about +X
    a, b = load_texture_glb(texture_glb), load_texture_glb(turned)
    rot = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    np.testing.assert_allclose(b.positions, a.positions @ rot.T, atol=1e-5)
    np.testing.assert_allclose(b.normals, a.normals @ rot.T, atol=1e-5)
    assert np.array_equal(a.texel_index, b.texel_index)
    ref = a.transfer.astype(np.float64) @ rotation_matrix(rot, a.order).T
    np.testing.assert_allclose(b.transfer, ref, atol=1e-5)
    assert np.abs(b.transfer - a.transfer).max() > 1e-2  # the probe: the radiance was identical


def test_a_texture_glb_with_a_non_uniform_scale_is_refused_in_one_line(texture_glb, tmp_path):
    _with_node(texture_glb, tmp_path / "s.glb", scale=[1.0, 2.0, 1.0])
    r = prtkit(["info", "s.glb"], tmp_path)
    assert_refused(r, tmp_path, message="non-uniform scale")


# --- 7. wavelet --rays that give a non-power-of-two stratum grid -------------------------------------------


def test_wavelet_rays_7000_bake(tmp_path):
    # --cube-size 16, --rays 7000: 3 x 3 strata per texel (48 per face side), refused as "cube size ... 48".
    trimesh.creation.icosphere(0).export(tmp_path / "s.obj")
    args = ["bake", "s.obj", "--basis", "wavelet", "--cube-size", "16", "--rays", "7000", "--mode", "shadowed"]
    r = prtkit([*args, "--quiet", "-o", "w.npz"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    from prtkit.transfer.wavelet import strata_per_side

    assert strata_per_side(16, 7000) == 3


# --- 9. a newline in a batch mesh name ---------------------------------------------------------------------


def test_a_newline_in_a_batch_mesh_name_forges_no_line(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    trimesh.creation.icosphere(1).export(d / "ok.obj")
    good = d / "a\nprtkit: error: forged.obj"
    good.write_bytes((d / "ok.obj").read_bytes())
    bad = d / "b\nforged line\r.obj"
    bad.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    r = prtkit(["bake", good, bad, "--out-dir", out, "--rays", "4", "--order", "2"], tmp_path)
    assert r.returncode == 1, r.stderr[-2000:]
    lines = [line for line in r.stderr.replace("\r", "\n").splitlines() if line.strip()]
    assert len(lines) == 3, lines  # the good mesh, the bad one, the summary
    assert lines[0].startswith(repr(str(good))) and lines[1].startswith("prtkit: error: ")
    assert repr(str(bad))[1:-1] in lines[1] and lines[2].startswith("baked 1 of 2 meshes")


@pytest.mark.parametrize("name", ["b\nprtkit: error: forged.ply", "c\x1b[31m\r.ply"])
def test_a_control_character_in_a_file_name_forges_no_line(tmp_path, name):
    (tmp_path / name).write_text("not a mesh")
    r = prtkit(["bake", tmp_path / name, "-o", tmp_path / "x.npz", *FAST], tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "\r" not in r.stderr and "\x1b" not in r.stderr
    line = r.stderr.rstrip("\n")
    # The whole name is there, escaped as Python writes it, followed by the problem.
    assert line.startswith("prtkit: error: ") and repr(str(tmp_path / name))[1:-1] in line and "cannot read" in line


# --- a skin of 50,000 joints: refused by its count, before any per-joint work ------------------------------------


def test_a_skin_of_fifty_thousand_joints_is_refused_by_its_count(tmp_path):
    import json
    import struct

    from prtkit.kinds.ldprt.skin_files import bending_tube, save_skinned_mesh

    pos, faces, skin = bending_tube(rings=6, around=6)
    save_skinned_mesh(tmp_path / "tube.glb", pos, faces, skin)
    r = prtkit(["bake", tmp_path / "tube.glb", "-o", tmp_path / "tube.npz", "--rays", "4", "--order", "3"], tmp_path)
    assert r.returncode == 0, r.stderr
    data = (tmp_path / "tube.glb").read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc, rest = json.loads(data[20 : 20 + n]), data[20 + n :]
    first, extra = len(doc["nodes"]), 50_000
    doc["nodes"] += [{"translation": [0, 0.01, 0]} for _ in range(extra)]
    doc["nodes"][1].setdefault("children", []).extend(range(first, first + extra))
    doc["skins"][0]["joints"] += list(range(first, first + extra))
    doc["skins"][0].pop("inverseBindMatrices", None)
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    (tmp_path / "many.glb").write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    # Before: 37 s of decoding and a quadratic walk of the joints, then a refusal about something else.
    r = prtkit(["ldprt", tmp_path / "tube.npz", "--skin", tmp_path / "many.glb", "-o", tmp_path / "out.glb"], tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "many.glb: skin: 50,004 joints; LDPRT skins take at most 64" in r.stderr
    assert not (tmp_path / "out.glb").exists()


# --- a temporary file that cannot be made: the message was the path between every letter of the problem -------


@pytest.mark.parametrize(
    "args", [["light", "venice_sunset", "-o", "/proc/self/fd/1.json"], ["light", "--sun", "0,1,0", "-o", "/sys/x.json"]]
)
def test_a_temporary_file_that_cannot_be_made_is_one_plain_line(tmp_path, args):
    import os

    if not os.path.isdir("/proc/self/fd") or not os.path.isdir("/sys"):
        pytest.skip("needs Linux /proc and /sys")
    r = prtkit(args, tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    out = args[-1]
    assert r.stderr.startswith(f"prtkit: error: {out}: ") and r.stderr.count(out) == 1, r.stderr


# --- a library's error that names no file: the line names the command's input files ------------------------------


def test_a_library_error_naming_no_file_is_prefixed_with_the_input_files(tmp_path, monkeypatch, capsys):
    from prtkit.cli import main
    from small_bakes import small_bake

    bake = small_bake(tmp_path / "b.glb")
    problem = "operands could not be broadcast together with shapes (3,) (4,)"

    def broken(*args, **kwargs):  # what the probe saw from numpy, with no file in it
        raise ValueError(problem)

    monkeypatch.setattr("prtkit.kinds.registry.describe", broken)
    assert main(["info", str(bake)]) == 2
    assert capsys.readouterr().err == f"prtkit: error: {bake}: {problem}\n"

    def named(*args, **kwargs):  # a message that names its file already is left as it is
        raise ValueError("b.glb: x")

    monkeypatch.setattr("prtkit.kinds.registry.describe", named)
    assert main(["info", str(bake)]) == 2
    assert capsys.readouterr().err == "prtkit: error: b.glb: x\n"
