"""Fixes from a new user's walk through the README and the survey docs (wavelet, LDPRT, dynamic, texture, scale).

Each test failed before its fix: a wavelet light file refused by ``render`` (its default background read it as
a picture), ``--rotate-light`` named as ``--rotate``, a ``--resume`` summary with more blocks resumed than it
said there were, a bad ``--scheduler`` address not named, ``info`` refusing the mesh files its help names,
``animate`` of a non-glTF file, no progress bar over rendered frames, and docs/baking.md saying a wavelet batch
writes ``npz`` only.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

import prtkit.scale.stream as stream
from hostile import Result, assert_refused
from meshes import grid_plane
from prtkit.cli import main
from prtkit.geometry import finish_mesh
from prtkit.io.images import read_image, write_image
from prtkit.kinds.registry import save_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[2]


def run(args, capsys) -> Result:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return Result(rc, out, err)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("walk")
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    save_bake(d / "w.npz", bake_wavelet_mesh(quad, BakeOptions(mode="shadowed"), cube_size=4, rays=64))
    rng = np.random.default_rng(3)
    write_image(d / "env.hdr", rng.uniform(0.1, 2.0, (32, 64, 3)).astype(np.float32))
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    box.apply_translation((0.5, 1.0, 1.5))  # bounds (0, 0, 0) .. (1, 2, 3)
    box.export(d / "box.obj")
    trimesh.Trimesh(box.vertices, box.faces, process=False).export(d / "box.glb")
    return d


def wavelet_light(files, tmp_path, capsys) -> Path:
    light = tmp_path / "wl.npz"
    r = run(["light", files / "env.hdr", "--basis", "wavelet", "--cube-size", 4, "--terms", 20, "-q", "-o", light],
            capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    return light


def test_render_takes_a_wavelet_light_file_on_the_default_background(files, tmp_path, capsys):
    light = wavelet_light(files, tmp_path, capsys)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    r = run(["render", files / "w.npz", "--light", light, "--size", "48x32", "--samples", 1, "-q", "-o", a], capsys)
    assert r.returncode == 0, r.stderr  # was: "wl.npz: cannot decode image" (the .npz read as the background)
    # The default background for a light that is not a map is the documented solid 0.2 grey.
    r = run(["render", files / "w.npz", "--light", light, "--size", "48x32", "--samples", 1, "-q",
             "--background", "0.2,0.2,0.2", "-o", b], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert np.array_equal(read_image(a).pixels, read_image(b).pixels)
    r = run(["render", files / "w.npz", "--light", light, "--background", "env", "-o", tmp_path / "c.png"], capsys)
    assert_refused(r, tmp_path, [tmp_path / "c.png"], "--background env needs an environment map")


def test_render_rotating_a_wavelet_light_file_names_rotate_light(files, tmp_path, capsys):
    light = wavelet_light(files, tmp_path, capsys)
    out = tmp_path / "x.png"
    r = run(["render", files / "w.npz", "--light", light, "--rotate-light", "30", "-o", out], capsys)
    line = assert_refused(r, tmp_path, [out], "--rotate-light")
    assert "--rotate:" not in line  # render has no --rotate option


def test_render_help_names_the_wavelet_light_file(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    assert "wavelet light .npz" in " ".join(capsys.readouterr().out.split())


class StopInBounce(stream.LocalRunner):
    """Ctrl-C after ``n`` blocks of the first bounce pass (the direct pass completes)."""

    n = 2

    def run(self, job, kind, todo, prev=None):
        for k, item in enumerate(super().run(job, kind, todo, prev)):
            if kind == "bounce" and k == self.n:
                raise KeyboardInterrupt
            yield item


def test_resume_summary_counts_blocks_over_every_pass(tmp_path, capsys, monkeypatch):
    plane = grid_plane(n=30, size=4.0)  # 961 vertices; 2048 rays each: several blocks of 131072 rays
    mesh = tmp_path / "plane.obj"
    trimesh.Trimesh(plane.positions, plane.faces, process=False).export(mesh)
    out = tmp_path / "out.npz"
    args = ["bake", mesh, "--mode", "interreflected", "--bounces", 1, "--order", 2, "--rays", 2048, "-o", out]
    monkeypatch.setattr(stream, "LocalRunner", StopInBounce)
    assert run([*args, "--stream"], capsys).returncode == 130
    monkeypatch.undo()
    part = tmp_path / "out.npz.partial"
    flags = {f: np.frombuffer((part / f"{f}.done").read_bytes(), np.uint8) for f in ("direct", "bounce1")}
    done = int(sum(int(v.sum()) for v in flags.values()))
    total = int(sum(v.size for v in flags.values()))
    assert flags["direct"].all() and 0 < flags["bounce1"].sum() < flags["bounce1"].size
    r = run([*args, "--resume"], capsys)
    assert r.returncode == 0, r.stderr
    m = re.search(r"(\d+) of (\d+) blocks resumed", r.stderr)
    assert m, r.stderr
    assert (int(m.group(1)), int(m.group(2))) == (done, total)  # was "N of M" with M one pass's blocks, N > M


def test_bad_scheduler_address_is_named(files, tmp_path, capsys):
    out = tmp_path / "x.npz"
    r = run(["bake", files / "box.obj", "--order", 2, "--rays", 8, "--scheduler", "foo", "-o", out], capsys)
    assert_refused(r, tmp_path, [out], "--scheduler foo")  # was: "missing port number in address 'foo'"


@pytest.mark.parametrize("name", ["box.obj", "box.glb"])
def test_info_describes_a_mesh(files, capsys, name):
    r = run(["info", files / name, "--json"], capsys)
    assert r.returncode == 0, r.stderr  # was: "unknown bake format '.obj'" / "not a prtkit bake"
    d = json.loads(r.stdout)
    assert d["kind"] == "mesh" and d["faces"] == 12
    assert d["vertices"] in (8, 24)  # the glTF keeps trimesh's 8 corners; OBJ may split them by normal
    np.testing.assert_allclose(d["bounds_min"], [0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(d["bounds_max"], [1, 2, 3], atol=1e-6)


def test_info_text_lines_up_the_colons(files, capsys):
    r = run(["info", files / "w.npz"], capsys)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert any(len(line.split(":")[0].strip()) > 15 for line in lines)  # e.g. dense_float32_bytes
    assert len({line.index(": ") for line in lines}) == 1, r.stdout


def test_animate_refuses_a_file_that_is_not_a_gltf_scene(files, tmp_path, capsys):
    out = tmp_path / "x.gif"
    r = run(["animate", files / "w.npz", "--light", files / "env.hdr", "-o", out], capsys)
    assert_refused(r, tmp_path, [out], "not a glTF scene")  # was: "cannot read glTF (UnicodeDecodeError)"


def test_turntable_frames_go_through_a_progress_bar(files, tmp_path, capsys, monkeypatch):
    import prtkit.progress as progress

    bars = []

    def recording(total, desc, unit="it", quiet=False, unit_scale=True):
        bar = progress.SilentBar(total)
        bars.append((desc, unit, quiet, bar))
        return bar

    monkeypatch.setattr(progress, "progress", recording)
    out = tmp_path / "t.gif"
    r = run(["render", files / "w.npz", "--light", files / "env.hdr", "--turntable", 3, "--size", 32,
             "--samples", 1, "-q", "-o", out], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    frames = [(q, b) for d, u, q, b in bars if u == "frame"]
    assert len(frames) == 1 and frames[0][1].total == 3 and frames[0][1].n == 3
    assert frames[0][0] is True  # -q: no bar


def test_baking_doc_lets_a_wavelet_batch_write_glb(files, tmp_path, capsys):
    r = run(["bake", files / "box.obj", "--basis", "wavelet", "--cube-size", 2, "--rays", 16, "--out-dir", tmp_path,
             "--format", "glb", "-q"], capsys)  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads(run(["info", tmp_path / "box.glb", "--json"], capsys).stdout)
    assert d["basis"] == "wavelet" and d["cube_size"] == 2
    assert "a wavelet bake is `npz` only" not in (ROOT / "docs" / "baking.md").read_text(encoding="utf-8")


def test_sh_light_is_not_written_into_an_npz(files, tmp_path, capsys):
    out = tmp_path / "l.npz"
    r = run(["light", files / "env.hdr", "--order", 2, "-o", out], capsys)
    assert_refused(r, tmp_path, [out], "LIGHT.json")  # was: JSON text written to l.npz, unreadable by every reader


@pytest.mark.parametrize("scale", [["--stream"], ["--resume"], ["--scheduler", "local:1"]])
@pytest.mark.parametrize("kind", [["--texture", 32], ["--adaptive"]])
def test_scale_flags_are_refused_with_in_memory_bakes(files, tmp_path, capsys, scale, kind):
    out = tmp_path / "x.npz"
    r = run(["bake", files / "box.obj", *kind, *scale, "--order", 2, "--rays", 8, "-o", out], capsys)
    assert_refused(r, tmp_path, [out], f"not with {kind[0]}")  # was: baked in memory, the flag ignored


@pytest.mark.parametrize("suffix", [".npz", ".glb"])
def test_ldprt_and_compress_name_an_ldprt_input(files, tmp_path, capsys, suffix):
    from prtkit.geometry import load_mesh
    from prtkit.kinds.ldprt.glb import save_ldprt_glb
    from prtkit.kinds.ldprt.model import fit_ldprt, save_ldprt_npz
    from prtkit.kinds.sh.build import bake_mesh

    bake = bake_mesh(load_mesh(files / "box.obj"), BakeOptions(mode="unshadowed", order=2, rays=8))
    ld = fit_ldprt(bake, 1, iterations=2, quiet=True)
    lobes = tmp_path / f"lobes{suffix}"
    (save_ldprt_npz if suffix == ".npz" else save_ldprt_glb)(lobes, ld)
    out = tmp_path / "x.npz"
    assert_refused(
        run(["ldprt", lobes, "-o", out], capsys),
        tmp_path,
        [out],
        "is an LDPRT bake; ldprt fits zonal lobes to an SH bake",
    )
    assert_refused(run(["compress", lobes, "-o", out], capsys), tmp_path, [out], "is an LDPRT bake")


def test_a_light_given_as_the_bake_is_named(files, tmp_path, capsys):
    light = wavelet_light(files, tmp_path, capsys)
    out = tmp_path / "x.npz"
    for cmd in (["relight", light, "--light", files / "env.hdr", "-o", tmp_path / "x.ply"],
                ["render", light, "--light", files / "env.hdr", "-o", tmp_path / "x.png"],
                ["ldprt", light, "-o", out], ["compress", light, "-o", out]):  # fmt: skip
        # were: "missing positions, normals, faces, ..." / "is a wavelet bake (basis wavelet)"
        assert_refused(run(cmd, capsys), tmp_path, [out, tmp_path / "x.ply", tmp_path / "x.png"], "is a wavelet light")


def test_a_bake_given_as_the_light_is_named(files, tmp_path, capsys):
    from prtkit.geometry import load_mesh
    from prtkit.kinds.sh.build import bake_mesh

    sh = tmp_path / "sh.npz"
    save_bake(sh, bake_mesh(load_mesh(files / "box.obj"), BakeOptions(mode="unshadowed", order=2, rays=8)))
    out = tmp_path / "x.ply"
    for bake in (sh, files / "w.npz"):
        r = run(["relight", sh, "--light", bake, "-o", out], capsys)
        assert_refused(r, tmp_path, [out], "is not a light")  # was: "cannot decode image (truncated or corrupt)"


@pytest.mark.parametrize(
    "cmd, option, default",
    [
        ("bake", "--mode", "default shadowed"),
        ("bake", "--channels", "default 1"),
        ("animate", "--spheres", "default 4"),
        ("animate", "--rays", "default 256"),
        ("animate", "--fps", "default 24"),
        ("compress", "--iterations", "default 20"),
    ],
)
def test_help_states_the_default(capsys, cmd, option, default):
    with pytest.raises(SystemExit):
        main([cmd, "--help"])
    text = capsys.readouterr().out
    # The option's help: from its line in the options list up to the next option.
    block = re.search(rf"\n  {re.escape(option)}\b(.*?)(?=\n  -)", text, re.S)
    assert block, f"{option} not in {cmd} --help"
    assert default in " ".join(block.group(1).split()), block.group(0)


def test_wavelet_rays_round_to_whole_strata_as_documented(files):
    from prtkit.geometry import load_mesh
    from prtkit.kinds.wavelet.build import bake_wavelet_mesh

    box = load_mesh(files / "box.obj")
    lid = finish_mesh("lid", box.positions * [3, 0.1, 3] + [-1, 2.5, -3], box.faces)  # a slab over the box

    def transfer(rays):
        b = bake_wavelet_mesh(box, BakeOptions(mode="shadowed"), cube_size=4, rays=rays, bits=32, blockers=[lid])
        return b.transfer.values, b.transfer.rows

    # N = 4: s = max(1, floor(sqrt(R / 48))): R = 1, 47 and 191 all give s = 1; R = 192 gives s = 2.
    one = transfer(1)
    for rays in (47, 191):
        got = transfer(rays)
        assert np.array_equal(got[0], one[0]) and np.array_equal(got[1], one[1])
    two = transfer(192)
    assert two[0].shape != one[0].shape or not np.array_equal(two[0], one[0])
    doc = " ".join((ROOT / "docs" / "wavelet.md").read_text(encoding="utf-8").split())
    assert "s = max(1, ⌊√(R / 3N²)⌋)" in doc


def test_relight_of_a_vertex_bake_to_an_image_points_at_texture_bakes(files, tmp_path, capsys):
    out = tmp_path / "lightmap.png"
    r = run(["relight", files / "w.npz", "--light", files / "env.hdr", "-o", out], capsys)
    assert_refused(r, tmp_path, [out], "a lightmap needs a texture bake, prtkit bake --texture")


def test_light_help_names_the_wavelet_output(capsys):
    with pytest.raises(SystemExit):
        main(["light", "--help"])
    assert "LIGHT.npz with --basis wavelet" in " ".join(capsys.readouterr().out.split())
