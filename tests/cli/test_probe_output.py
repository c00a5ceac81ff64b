"""What the adversarial probe of issue 32 (section 3) found in what commands leave behind: extra stderr lines,
interrupted writes, and files accepted though inconsistent.

Each case is the probe's reproduction, on small inputs, run as the user runs it (``python -m prtkit`` in a
child).  The contract (README): exit 0 on success, else 2 with exactly one line ``prtkit: error: ...`` on
stderr; Ctrl-C exits 130 and SIGTERM 143, leaving nothing behind.

* **Extra stderr lines**: a RuntimeWarning (numpy's, trimesh's, prtkit's own) never reaches stderr beside
  the one error line; a valid input (a sun of radius 1e-300 degrees, a sun direction of 1e308,1e308,1e308)
  is a success with a clean stderr, not a NaN warning and a refusal.
* **Interrupted writes**: signalled (SIGTERM) the moment its hidden temporary file appears (and a few
  milliseconds later), many times over, a command exits 143 leaving nothing new in the folder, or exits 0
  with its complete output (the bytes of an uninterrupted run) and no temporary file.
* **Accepted though inconsistent**: an .npz with both SH and wavelet members, ``light -o`` with a suffix
  no reader takes, an LDPRT file whose frame needs texture coordinates it does not hold (or a ``--uvs``
  mesh whose uvs span no area), and a sheared glTF node given to ``animate`` are refused in one line.

References are independent of the code under test: the contract's line count and exit status, the files in
the folder, the bytes of an uninterrupted run, and the directional light (the limit of a shrinking disc).
"""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import children
from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere

# ------------------------------------------------------------------------------------ helpers


def _clean_success(r) -> None:
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == "", f"stderr not clean: {r.stderr!r}"


def _obj(path: Path, vertices, faces, uvs=None) -> Path:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices]
    if uvs is not None:
        lines += [f"vt {u!r} {v!r}" for u, v in uvs]
        lines += [" ".join(["f", *(f"{i + 1}/{i + 1}" for i in face)]) for face in faces]
    else:
        lines += [" ".join(["f", *(str(i + 1) for i in face)]) for face in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


TETRA_V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def _sh_bake(tmp_path: Path, name="b.npz") -> Path:
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions

    out = tmp_path / name
    save_bake(out, bake_mesh(icosphere(1), BakeOptions(mode="unshadowed", order=3, rays=16, quiet=True)))
    return out


def _light_json(tmp_path: Path) -> Path:
    from prtkit.lights import constant, save_light

    p = tmp_path / "l.json"
    save_light(p, constant(1.0, 3))
    return p


# ------------------------------------------------------------------------ 1. extra stderr lines


def test_an_obj_whose_extent_overflows_float32_is_one_line(tmp_path):
    # Each coordinate fits float32 (3.4e38 < 3.40282e38); the bounding-box diagonal does not.
    src = _obj(tmp_path / "huge.obj", [(0, 0, 0), (3.4e38, 0, 0), (0, 3.4e38, 0), (0, 0, 3.4e38)], TETRA_F)
    out = tmp_path / "o.npz"
    r = run_prtkit(["bake", src, "-o", out, "--rays", "4", "--order", "2"])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "extent overflows float32")


def test_nan_texture_coordinates_are_one_line(tmp_path):
    uvs = [(float("nan"), float("nan")), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    src = _obj(tmp_path / "nanuv.obj", TETRA_V, TETRA_F, uvs)
    out = tmp_path / "o.npz"
    r = run_prtkit(["bake", src, "-o", out, "--rays", "4", "--order", "2"])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "NaN")


def _patch_glb_accessor(path: Path, attribute: str, value: float) -> None:
    """Write float32 ``value`` over the first element of the primitive attribute ``attribute`` of a .glb."""
    import pygltflib

    g = pygltflib.GLTF2.load_from_bytes(path.read_bytes())
    acc = g.accessors[vars(g.meshes[0].primitives[0].attributes)[attribute]]
    view = g.bufferViews[acc.bufferView]
    blob = bytearray(g.binary_blob())
    at = (view.byteOffset or 0) + (acc.byteOffset or 0)
    blob[at : at + 4] = struct.pack("<f", value)
    g.set_binary_blob(bytes(blob))
    path.write_bytes(b"".join(g.save_to_bytes()))


def test_nan_neighbour_index_in_an_ldprt_glb_is_one_line(tmp_path):
    from prtkit.kinds.ldprt.glb import save_ldprt_glb
    from prtkit.kinds.ldprt.model import fit_ldprt
    from prtkit.kinds.registry import load_any

    ld = fit_ldprt(load_any(_sh_bake(tmp_path)), 1, iterations=3)
    glb = tmp_path / "l.glb"
    save_ldprt_glb(glb, ld, None)
    _patch_glb_accessor(glb, "_ldprt_neighbour", float("nan"))
    out = tmp_path / "o.npz"
    r = run_prtkit(["relight", glb, "--light", _light_json(tmp_path), "-o", out])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "_ldprt_neighbour")


def _coeffs(path: Path) -> np.ndarray:
    from prtkit.lights import load_light

    return np.asarray(load_light(path))


def test_a_sun_of_radius_1e_300_degrees_is_the_directional_sun(tmp_path):
    # Valid (radius in (0, 90]) but so small that cos(radius) rounds to 1: the cap formula is 0/0 there.
    # The limit of a shrinking disc is the directional light, which is the reference.
    r = run_prtkit(["light", "--sun", "0.3,1,0.2", "--sun-radius", "1e-300", "-o", tmp_path / "disc.json"])
    _clean_success(r)
    r = run_prtkit(["light", "--sun", "0.3,1,0.2", "-o", tmp_path / "point.json"])
    _clean_success(r)
    disc, point = _coeffs(tmp_path / "disc.json"), _coeffs(tmp_path / "point.json")
    assert np.all(np.isfinite(disc))
    np.testing.assert_allclose(disc, point, rtol=0, atol=1e-12)


def test_a_tiny_sun_stays_close_to_the_directional_sun(tmp_path):
    # Just above and below the switch to the directional light: no jump beyond float32 resolution.
    from prtkit.lights.analytic import POINT_RADIUS_DEG, directional, sphere_light

    d = (0.3, 1.0, 0.2)
    ref = directional(d, 1.0, 16)
    for a in (POINT_RADIUS_DEG * 0.999, POINT_RADIUS_DEG, POINT_RADIUS_DEG * 1.001, 0.01):
        got = sphere_light(d, a, 1.0, 16)
        assert np.all(np.isfinite(got))
        assert np.abs(got - ref).max() <= 2e-6 * np.abs(ref).max(), a


def test_a_sun_direction_of_1e308_is_a_direction(tmp_path):
    # Its squared norm overflows float64; the direction (1, 1, 1) does not.
    r = run_prtkit(["light", "--sun", "1e308,1e308,1e308", "-o", tmp_path / "big.json"])
    _clean_success(r)
    r = run_prtkit(["light", "--sun", "1,1,1", "-o", tmp_path / "one.json"])
    _clean_success(r)
    np.testing.assert_allclose(_coeffs(tmp_path / "big.json"), _coeffs(tmp_path / "one.json"), rtol=1e-12, atol=0)


_WARN_THEN = """
import sys, warnings
import prtkit.cli.cmd_light as m
from prtkit.errors import PrtkitError
def run(args):
    warnings.warn("overflow encountered in multiply", RuntimeWarning)
    if {fail}:
        raise PrtkitError("x.npz: the problem")
    return 0
m.run = run
from prtkit.cli import main
sys.argv = ["prtkit", "light", "--constant", "1", "-o", "x.json"]
sys.exit(main())
"""


@pytest.mark.parametrize("fail", [True, False])
def test_a_runtime_warning_is_dropped_after_a_failure_and_shown_after_a_success(tmp_path, fail):
    # Any command: the warning of a refused input never adds a line to the one error line, and a
    # successful command still shows what it was warned about.
    r = subprocess.run(
        [sys.executable, "-c", _WARN_THEN.format(fail=fail)], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    if fail:
        assert r.returncode == 2 and r.stderr.splitlines() == ["prtkit: error: x.npz: the problem"], r.stderr
    else:
        assert r.returncode == 0 and "RuntimeWarning: overflow encountered in multiply" in r.stderr, r.stderr


# ----------------------------------------------------------------------- 2. interrupted writes

RUNS = 8  # each moment (0, 4, 8, 12 ms after the temporary file) twice: a whole prtkit process (2-3 s) a run


@pytest.fixture(scope="module")
def race_inputs(tmp_path_factory) -> Path:
    from prtkit.io.images import write_image

    t = tmp_path_factory.mktemp("race")
    _obj(t / "ball.obj", icosphere(1).positions.tolist(), icosphere(1).faces.tolist())
    write_image(t / "env.hdr", np.ones((8, 16, 3), np.float32))
    r = run_prtkit(["bake", t / "ball.obj", "-o", t / "b.npz", "--rays", "16", "--order", "3", "-q"])
    assert r.returncode == 0, r.stderr
    return t


RACES = {
    "bake --basis wavelet": (
        ["bake", "{src}/ball.obj", "-o", "{out}/out.npz", "--rays", "16", "--basis", "wavelet", "--cube-size", "4"],
        ["out.npz"],
    ),
    "light --basis wavelet": (
        ["light", "{src}/env.hdr", "--basis", "wavelet", "--cube-size", "4", "--terms", "8", "-o", "{out}/out.npz"],
        ["out.npz"],
    ),
    "light --preview": (
        ["light", "--sun", "0,1,0", "-o", "{out}/out.json", "--preview", "{out}/p.png", "--preview-height", "16"],
        ["out.json", "p.png"],
    ),
    "compress": (["compress", "{src}/b.npz", "-o", "{out}/out.npz", "--clusters", "2", "--pca", "2"], ["out.npz"]),
    "bake to .glb": (["bake", "{src}/ball.obj", "-o", "{out}/out.glb", "--rays", "16", "--order", "2"], ["out.glb"]),
    "bake --mode interreflected": (
        ["bake", "{src}/ball.obj", "-o", "{out}/out.npz", "--rays", "16", "--order", "2", "--mode", "interreflected"],
        ["out.npz"],
    ),
}


def _signalled_at_the_temp_file(args, folder: Path, delay: float) -> tuple[int, str]:
    """Run prtkit ``args``; SIGTERM it ``delay`` s after a hidden file first appears in ``folder``."""
    proc = children.start([*children.PRTKIT, *args, "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + children.DEADLINE_S
    while proc.poll() is None and time.monotonic() < deadline:
        if any(name.startswith(".") for name in os.listdir(folder)):
            if delay:
                time.sleep(delay)
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.0005)
    _, err = proc.communicate(timeout=children.DEADLINE_S)
    return proc.returncode, err.decode()


@pytest.mark.parametrize("case", RACES)
def test_signalled_as_its_temporary_file_appears_leaves_nothing_or_exits_0(race_inputs, tmp_path, case):
    args, outputs = RACES[case]
    ref_dir = tmp_path / "ref"
    ref_dir.mkdir()
    fill = {"src": str(race_inputs), "out": str(ref_dir)}
    r = run_prtkit([a.format(**fill) for a in args] + ["-q"])
    assert r.returncode == 0, r.stderr
    ref = {name: (ref_dir / name).read_bytes() for name in outputs}
    assert sorted(os.listdir(ref_dir)) == sorted(outputs)
    seen = {0: 0, 143: 0}
    for run in range(RUNS):
        folder = tmp_path / f"run{run}"
        folder.mkdir()
        fill["out"] = str(folder)
        delay = (run % 4) * 0.004  # at the temporary file's appearance, and just after (the rename, the exit)
        code, err = _signalled_at_the_temp_file([a.format(**fill) for a in args], folder, delay)
        left = sorted(os.listdir(folder))
        assert code in (0, 143), f"run {run}: exit {code}: {err!r}"
        seen[code] += 1
        if code == 143:
            assert left == [], f"run {run}: exit 143 left {left}"
            assert err.splitlines() == ["prtkit: terminated"], err
        else:
            assert left == sorted(outputs), f"run {run}: exit 0 left {left}"
            assert {name: (folder / name).read_bytes() for name in outputs} == ref, f"run {run}: incomplete output"
    print(f"{case}: {seen[143]} runs stopped, {seen[0]} finished")


def test_deferred_renames_commit_in_order_and_discard_everything(tmp_path):
    from prtkit.io.atomic import atomic_path, atomic_write_bytes, deferred_renames, renames_at_once

    with deferred_renames() as journal:
        atomic_write_bytes(tmp_path / "a.bin", b"first")
        atomic_write_bytes(tmp_path / "a.bin", b"second")  # the last write wins; the first temp goes at once
        with renames_at_once():
            atomic_write_bytes(tmp_path / "now.bin", b"now")
        assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["now.bin"]
        assert len([p for p in tmp_path.iterdir() if p.name.startswith(".")]) == 1
    journal.commit()
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "now.bin"] and (tmp_path / "a.bin").read_bytes() == b"second"
    with deferred_renames() as journal:
        atomic_write_bytes(tmp_path / "b.bin", b"b")
        with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "c.bin") as tmp:
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt
    journal.discard()
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "now.bin"]


# ---------------------------------------------------------------- 3. accepted though inconsistent


def _npz_members(path: Path) -> dict:
    from prtkit.io.npz import NpzReader

    with NpzReader(path) as z:
        return {name: z.read(name) for name in z.names}


def _write_npz(path: Path, arrays: dict) -> Path:
    from prtkit.io.npz import deterministic_npz

    path.write_bytes(deterministic_npz(arrays))
    return path


@pytest.fixture(scope="module")
def sh_and_wavelet(tmp_path_factory) -> tuple[dict, dict]:
    t = tmp_path_factory.mktemp("mixed")
    _obj(t / "ball.obj", icosphere(1).positions.tolist(), icosphere(1).faces.tolist())
    common = ["--rays", "16", "-q"]
    assert run_prtkit(["bake", t / "ball.obj", "-o", t / "sh.npz", "--order", "3", *common]).returncode == 0
    r = run_prtkit(["bake", t / "ball.obj", "-o", t / "w.npz", "--basis", "wavelet", "--cube-size", "4", *common])
    assert r.returncode == 0, r.stderr
    return _npz_members(t / "sh.npz"), _npz_members(t / "w.npz")


@pytest.mark.parametrize("base", ["wavelet", "sh"])
def test_an_npz_with_both_sh_and_wavelet_members_is_refused(sh_and_wavelet, tmp_path, base):
    sh, wavelet = sh_and_wavelet
    if base == "wavelet":  # a wavelet bake carrying an SH transfer: the wavelet sniffer claims it
        mixed = {**wavelet, **{k: v for k, v in sh.items() if k in ("transfer", "order")}}
    else:  # an SH bake declaring basis "sh" and carrying wavelet members
        mixed = {**sh, "basis": np.array("sh"), **{k: v for k, v in wavelet.items() if k.startswith("wavelet_")}}
    src = _write_npz(tmp_path / "mixed.npz", mixed)
    for args in (["info", src], ["relight", src, "--light", _light_json(tmp_path), "-o", tmp_path / "o.npz"]):
        r = run_prtkit(args)
        assert r.returncode == 2
        assert_refused(r, tmp_path, [tmp_path / "o.npz"], "members")


@pytest.mark.parametrize("fmt, name", [("prtkit", "out.wrongext"), ("prtkit", "out"), ("three", "out.txt"),
                                       ("filament", "out.json"), ("unity", "out.exr")])  # fmt: skip
def test_light_refuses_an_output_suffix_no_reader_takes(tmp_path, fmt, name):
    out = tmp_path / name
    r = run_prtkit(["light", "--sun", "0,1,0", "--format", fmt, "-o", out])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "suffix")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def ldprt_files(tmp_path_factory) -> Path:
    from prtkit.kinds.ldprt.model import fit_ldprt, save_ldprt_npz
    from prtkit.kinds.registry import load_any

    t = tmp_path_factory.mktemp("ldprt")
    bake = load_any(_sh_bake(t))
    uv = np.stack([bake.positions[:, 0], bake.positions[:, 2]], 1)
    save_ldprt_npz(t / "uv.npz", fit_ldprt(bake, 1, uvs=uv, iterations=3))
    save_ldprt_npz(t / "edge.npz", fit_ldprt(bake, 1, iterations=3))
    return t


@pytest.mark.parametrize("case", ["uv frame without uvs", "edge frame with uvs"])
def test_an_ldprt_file_whose_frame_and_uvs_disagree_is_refused(ldprt_files, tmp_path, case):
    if case == "uv frame without uvs":
        arrays = _npz_members(ldprt_files / "uv.npz")
        assert json.loads(str(arrays["meta"]))["frame"] == "uv"
        del arrays["ldprt_uvs"]
    else:
        arrays = _npz_members(ldprt_files / "edge.npz")
        arrays["ldprt_uvs"] = _npz_members(ldprt_files / "uv.npz")["ldprt_uvs"]
    src = _write_npz(tmp_path / "bad.npz", arrays)
    out = tmp_path / "o.npz"
    r = run_prtkit(["relight", src, "--light", _light_json(tmp_path), "-o", out])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "frame")


def test_ldprt_uvs_from_a_mesh_whose_uvs_span_no_area_are_refused(tmp_path):
    import trimesh

    src = _sh_bake(tmp_path)
    m = icosphere(1)
    flat = trimesh.Trimesh(
        m.positions, m.faces, visual=trimesh.visual.TextureVisuals(uv=np.zeros((m.n_vertices, 2))), process=False
    )
    flat.export(tmp_path / "flat.glb")
    out = tmp_path / "o.npz"
    r = run_prtkit(["ldprt", src, "--uvs", tmp_path / "flat.glb", "--lobes", "1", "--iterations", "2", "-o", out])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "--uvs")


def _scene_with_node_matrix(path: Path, matrix) -> Path:
    """A floor and a ball; the ball's node given as the column-major ``matrix`` (16 numbers)."""
    import pygltflib

    from prtkit.io.gltf_scene import NodeSpec, scene_glb

    plane, ball = grid_plane(4, 4.0), icosphere(1, 0.5)
    data = scene_glb([NodeSpec("floor", plane.positions, plane.faces), NodeSpec("ball", ball.positions, ball.faces)])
    g = pygltflib.GLTF2.load_from_bytes(data)
    node = g.nodes[1]
    node.translation = node.rotation = node.scale = None
    node.matrix = [float(x) for x in matrix]
    path.write_bytes(b"".join(g.save_to_bytes()))
    return path


SHEAR = [1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1]  # x += 0.5 y, raised by 1
MIRROR = [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1]
SQUASH = [1, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1]


@pytest.mark.parametrize("matrix", [SHEAR, MIRROR, SQUASH], ids=["shear", "mirror", "non-uniform scale"])
@pytest.mark.parametrize("suffix", [".glb", ".npz"])
def test_animate_refuses_a_sheared_node_like_the_bake_reader(tmp_path, matrix, suffix):
    scene = _scene_with_node_matrix(tmp_path / "scene.glb", matrix)
    out = tmp_path / f"o{suffix}"
    args = ["animate", scene, "--light", _light_json(tmp_path), "--order", "3", "--mode", "unshadowed"]
    r = run_prtkit([*args, "--rays", "8", "--spheres", "1", "--frames", "1", "--no-cache", "-o", out])
    assert r.returncode == 2
    assert_refused(r, tmp_path, [out], "shear")


def test_animate_takes_a_rotated_uniformly_scaled_node(tmp_path):
    c, s = np.cos(0.3), np.sin(0.3)
    rotated = [2 * c, 0, -2 * s, 0, 0, 2, 0, 0, 2 * s, 0, 2 * c, 0, 0, 1, 0, 1]  # 2 x a turn about +Y, raised
    scene = _scene_with_node_matrix(tmp_path / "scene.glb", rotated)
    out = tmp_path / "o.glb"
    args = ["animate", scene, "--light", _light_json(tmp_path), "--order", "3", "--mode", "unshadowed"]
    r = run_prtkit([*args, "--rays", "8", "--spheres", "1", "--no-cache", "-o", out])
    assert r.returncode == 0, r.stderr
    assert out.is_file()


def test_a_streamed_bake_signalled_as_it_writes_keeps_its_checkpoint_or_exits_0(race_inputs, tmp_path):
    """The probe: SIGTERM between the output's rename and the checkpoint's removal gave exit 143 with the output
    written (and the checkpoint half removed).  Now: exit 143 leaves no output and a checkpoint that resumes to
    the same bytes, or exit 0 leaves the output and no checkpoint."""
    args = ["bake", f"{race_inputs}/ball.obj", "--rays", "16", "--order", "3", "--stream", "--threads", "1"]
    r = run_prtkit([*args, "-o", tmp_path / "ref.npz", "-q"])
    assert r.returncode == 0, r.stderr
    ref = (tmp_path / "ref.npz").read_bytes()
    seen = {0: 0, 143: 0}
    for run in range(10):  # the first stop is also resumed
        folder = tmp_path / f"run{run}"
        folder.mkdir()
        out = folder / "out.npz"
        code, err = _signalled_at_the_temp_file([*args, "-o", str(out)], folder, (run % 4) * 0.004)
        assert code in (0, 143), f"run {run}: exit {code}: {err!r}"
        seen[code] += 1
        left = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))
        if code == 0:
            assert left == ["out.npz"] and out.read_bytes() == ref, f"run {run}: exit 0 left {left}"
            continue
        assert left == ["out.npz.partial"], f"run {run}: exit 143 left {left}"
        assert not [p for p in folder.iterdir() if p.name.startswith(".")], f"run {run}: a temporary file is left"
        if seen[143] == 1:  # the kept checkpoint is whole: it resumes to the uninterrupted bytes
            r = run_prtkit([*args, "--resume", "-o", out, "-q"])
            assert r.returncode == 0 and out.read_bytes() == ref, r.stderr
            assert sorted(p.name for p in folder.iterdir()) == ["out.npz"]
    print(f"bake --stream: {seen[143]} runs stopped, {seen[0]} finished")


def test_after_outputs_runs_once_the_renames_are_made_and_never_after_a_discard(tmp_path):
    from prtkit.io.atomic import after_outputs, atomic_write_bytes, deferred_renames, renames_at_once

    done = []
    after_outputs(lambda: done.append("now"))  # outside deferred_renames (the library): at once
    assert done == ["now"]
    with deferred_renames() as journal:
        atomic_write_bytes(tmp_path / "a.bin", b"a")
        after_outputs(lambda: done.append((tmp_path / "a.bin").exists()))
        with renames_at_once():
            after_outputs(lambda: done.append("at once"))
    assert done == ["now", "at once"]
    journal.commit()
    assert done == ["now", "at once", True]
    with deferred_renames() as journal:
        after_outputs(lambda: done.append("dropped"))
    journal.discard()
    journal.commit()
    assert done == ["now", "at once", True]
