"""prtkit bake MESH... --out-dir DIR (issue 19, Batches): many meshes in one process, bad ones reported, not fatal."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from hostile import temp_leftovers
from prtkit.cli import main
from prtkit.geometry import load_mesh
from prtkit.kinds.registry import load_any_bake, load_bake
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.scale.batch import bake_batch
from prtkit.transfer import BakeOptions

BUNNY = Path(__file__).resolve().parents[2] / "assets" / "meshes" / "bunny.ply"
FAST = ["--rays", "8", "--order", "2", "--seed", "5"]


def run(args, capsys):
    rc = main([str(a) for a in args])
    _, err = capsys.readouterr()
    return rc, [line for line in err.splitlines() if line.strip()]


@pytest.fixture
def meshes(tmp_path):
    """Three small good meshes (OBJ, PLY, GLB) and a broken one, in tmp_path/in."""
    d = tmp_path / "in"
    d.mkdir()
    trimesh.creation.icosphere(1).export(d / "ball.obj")
    trimesh.creation.box().export(d / "box.ply")
    trimesh.creation.capsule(count=[8, 8]).export(d / "pill.glb")
    (d / "broken.obj").write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    return d


def test_batch_equals_single_bakes_and_reports_the_broken_mesh(tmp_path, meshes, capsys):
    good = [meshes / "ball.obj", meshes / "box.ply", meshes / "pill.glb"]
    single = tmp_path / "single"
    single.mkdir()
    for m in good:
        assert run(["bake", m, "-o", single / f"{m.stem}.npz", *FAST, "--quiet"], capsys)[0] == 0
    out = tmp_path / "out"
    out.mkdir()
    rc, lines = run(["bake", good[0], meshes / "broken.obj", *good[1:], "--out-dir", out, *FAST], capsys)
    assert rc == 1  # some mesh failed (docs/baking.md, Batches)
    errors = [line for line in lines if line.startswith("prtkit: error:")]
    assert len(errors) == 1 and "broken.obj" in errors[0] and "NaN" in errors[0]
    assert sorted(p.name for p in out.iterdir()) == ["ball.npz", "box.npz", "pill.npz"]  # no temp file either
    for m in good:
        assert (out / f"{m.stem}.npz").read_bytes() == (single / f"{m.stem}.npz").read_bytes()
        assert any(line.startswith(f"{m}: ") and str(out / f"{m.stem}.npz") in line for line in lines)
    assert lines[-1].startswith("baked 3 of 4 meshes") and "1 failed" in lines[-1]
    # --quiet: the error line alone; all good: exit 0
    rc, lines = run(["bake", *good, "--out-dir", tmp_path, *FAST, "--quiet", "--format", "glb"], capsys)
    assert rc == 0 and lines == []
    assert load_bake(tmp_path / "box.glb").transfer.shape == (24, 1, 4)  # no normals: split at its edges


def test_skip_existing_leaves_the_output_alone(tmp_path, meshes, capsys):
    out = tmp_path / "out"
    out.mkdir()
    kept = out / "box.npz"
    kept.write_bytes(b"not touched")
    os.utime(kept, (1_000_000, 1_000_000))
    rc, lines = run(
        ["bake", meshes / "ball.obj", meshes / "box.ply", "--out-dir", out, *FAST, "--skip-existing"], capsys
    )
    assert rc == 0
    assert kept.read_bytes() == b"not touched" and kept.stat().st_mtime == 1_000_000
    assert load_bake(out / "ball.npz").transfer.shape == (42, 1, 4)
    assert any("box.ply: skipped" in line and str(kept) in line for line in lines)


@pytest.mark.parametrize(
    "args,match",
    [
        (["{m}/ball.obj", "{m}/sub/ball.ply", "--out-dir", "{o}"], "{m}/ball.obj and {m}/sub/ball.ply"),
        (["{m}/ball.obj", "{m}/ball.obj", "--out-dir", "{o}"], "both would be written"),
        (["{m}/ball.obj", "{m}/box.ply", "-o", "{o}/x.npz"], "-o"),
        (["{m}/ball.obj", "{m}/box.ply"], "--out-dir"),
        (["{m}/ball.obj", "-o", "{o}/x.npz", "--out-dir", "{o}"], "not both"),
        (["{m}/ball.obj", "-o", "{o}/x.npz", "--skip-existing"], "--skip-existing"),
        (["{m}/ball.obj", "{m}/box.ply", "--out-dir", "{o}/box.npz"], "{o}/box.npz: exists and is not a directory"),
        (["{o}/box.npz", "{m}/ball.obj", "--out-dir", "{o}"], "is the input"),
        (["{m}/ball.obj", "--out-dir", "{o}", "--blocker", "{m}/broken.obj"], "broken.obj"),
    ],
)
def test_refused_before_any_work(tmp_path, meshes, capsys, args, match):
    (meshes / "sub").mkdir()
    trimesh.creation.box().export(meshes / "sub" / "ball.ply")
    out = tmp_path / "out"
    out.mkdir()
    (out / "box.npz").write_bytes(b"an input")
    fill = {"{m}": str(meshes), "{o}": str(out)}

    def sub(a: str) -> str:
        for k, v in fill.items():
            a = a.replace(k, v)
        return a

    rc, lines = run(["bake", *map(sub, args), "--rays", "8"], capsys)
    assert rc == 2
    assert len(lines) == 1 and lines[0].startswith("prtkit: error:") and sub(match) in lines[0], lines
    assert sorted(p.name for p in out.iterdir()) == ["box.npz"]  # nothing written, no temp file


def test_library_batch_with_blocker_and_wavelet(tmp_path, meshes):
    seen = []
    opt = BakeOptions(mode="shadowed", channels=1, seed=2)
    results = bake_batch(
        [meshes / "box.ply", meshes / "broken.obj"],
        tmp_path,
        opt,
        basis="wavelet",
        blockers=[meshes / "ball.obj"],
        on_result=seen.append,
        cube_size=4,
        rays=16,
    )
    assert [r.status for r in results] == ["baked", "failed"] and seen == results
    # 24: the box has no normals, so its 8 corners are split at its 90-degree edges (docs/baking.md).
    assert results[0].vertices == 24 and results[0].output == tmp_path / "box.npz" and not results[1].ok
    direct = bake_wavelet_mesh(
        load_mesh(meshes / "box.ply"),
        opt,
        cube_size=4,
        rays=16,
        blockers=[load_mesh(meshes / "ball.obj")],
        source=str(meshes / "box.ply"),
        blocker_sources=[str(meshes / "ball.obj")],
    )
    got = load_any_bake(tmp_path / "box.npz")
    assert got.meta["blockers"] == ["ball.obj"]
    assert np.array_equal(got.transfer.to_dense(), direct.transfer.to_dense())
    # The same batch as .glb: the wavelet .glb layout holds the same sparse transfer.
    glb_dir = tmp_path / "glb"
    glb_dir.mkdir()
    (res,) = bake_batch(
        [meshes / "box.ply"],
        glb_dir,
        opt,
        fmt="glb",
        basis="wavelet",
        cube_size=4,
        rays=16,
        blockers=[meshes / "ball.obj"],
    )
    assert res.status == "baked" and res.output == glb_dir / "box.glb"
    assert np.array_equal(load_any_bake(res.output).transfer.to_dense(), direct.transfer.to_dense())


def test_sigterm_stops_the_batch_cleanly(tmp_path, meshes):
    out = tmp_path / "out"
    out.mkdir()
    args = [meshes / "ball.obj", BUNNY, meshes / "box.ply", "--out-dir", out, "--rays", "100000"]
    proc = children.start([*children.PRTKIT, "bake", *args], stderr=subprocess.PIPE, text=True)  # killed at the end
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the first mesh is done and written; the bunny takes minutes
    assert first.startswith(f"{meshes / 'ball.obj'}: 42 vertices"), first
    # That line is the event: the batch is past the first mesh (no sleep: any moment until the bunny is done
    # must end the same way).
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert err.strip().splitlines() == ["prtkit: terminated"]
    assert sorted(p.name for p in out.iterdir()) == ["ball.npz"] and not temp_leftovers(out)
    assert load_bake(out / "ball.npz").transfer.shape == (42, 1, 16)


def test_cli_wavelet_batch_as_glb(tmp_path, meshes, capsys):
    """`prtkit bake A B --basis wavelet --out-dir D --format glb`: one wavelet .glb per mesh, each the
    same sparse transfer as that mesh's own bake."""
    out = tmp_path / "out"
    out.mkdir()
    args = ["bake", str(meshes / "ball.obj"), str(meshes / "box.ply"), "--out-dir", str(out)]
    args += ["--basis", "wavelet", "--format", "glb", "--cube-size", "4", "--rays", "32", "--quiet"]
    assert main(args) == 0
    for stem, ext in (("ball", "obj"), ("box", "ply")):
        one = tmp_path / f"{stem}.npz"
        assert (
            main(
                ["bake", str(meshes / f"{stem}.{ext}"), "-o", str(one), "--basis", "wavelet"]
                + ["--cube-size", "4", "--rays", "32", "--quiet"]
            )
            == 0
        )
        got = load_any_bake(out / f"{stem}.glb")
        assert np.array_equal(got.transfer.to_dense(), load_any_bake(one).transfer.to_dense())
