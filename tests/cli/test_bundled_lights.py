"""Bundled HDRIs by name (issue 24, the installed package): ``--light venice_sunset`` works from any folder.

A user who installed the wheel has no ``src/prtkit/data/hdri/...`` path to type; ``prtkit info --data``
lists the bundled maps and every light argument takes one by name (or a unique prefix of its name).
The reference is the same command given the map's full path: the outputs must be the same bytes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from meshes import icosphere
from prtkit.cli import main
from prtkit.cli._args import mesh_source
from prtkit.errors import InputError
from prtkit.geometry import load_mesh
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.resources import bundled_hdris, bundled_meshes
from prtkit.transfer import BakeOptions

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bake(tmp_path_factory):
    out = tmp_path_factory.mktemp("bundled") / "ball.npz"
    save_bake(out, bake_mesh(icosphere(1), BakeOptions(mode="unshadowed", order=3, quiet=True)))
    return out


def test_info_data_lists_the_bundled_hdris(capsys):
    assert main(["info", "--data", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["hdris"]
    assert listed == {k: str(v) for k, v in bundled_hdris().items()} and "venice_sunset_512" in listed


@pytest.mark.parametrize("name", ["venice_sunset_512", "venice_sunset"])
def test_a_light_by_name_is_the_bundled_map(bake, tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)  # away from the checkout: no relative path could reach the map
    full = str(bundled_hdris()["venice_sunset_512"])
    assert main(["relight", str(bake), "--light", full, "-o", "full.npz", "-q"]) == 0
    assert main(["relight", str(bake), "--light", name, "-o", "named.npz", "-q"]) == 0
    assert (tmp_path / "named.npz").read_bytes() == (tmp_path / "full.npz").read_bytes()
    assert main(["light", name, "-o", "l.json", "--order", "3"]) == 0


def test_an_unknown_name_or_an_ambiguous_prefix_is_no_such_file(bake, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for name in ("nosuch", ""):
        assert main(["relight", str(bake), "--light", name or "x", "-o", "o.npz", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert all(line.startswith("prtkit: error: ") and "no such file" in line for line in err), err
    assert not (tmp_path / "o.npz").exists()


def test_a_file_of_that_name_here_wins(bake, tmp_path, monkeypatch, capsys):
    # The user's own file comes first: a bundled name never hides a file they named.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "venice_sunset").write_text("not a map")
    assert main(["relight", str(bake), "--light", "venice_sunset", "-o", "o.npz", "-q"]) == 2
    assert "venice_sunset" in capsys.readouterr().err


# Bundled meshes by name: ``prtkit bake bunny`` works from any folder (the same rule as the lights).


def test_info_data_lists_the_bundled_meshes(capsys):
    assert main(["info", "--data", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["meshes"]
    assert listed == {k: str(v) for k, v in bundled_meshes().items()} and "bunny_5k" in listed
    assert main(["info", "--data"]) == 0
    assert f"mesh bunny_5k: {bundled_meshes()['bunny_5k']}" in capsys.readouterr().out.splitlines()


def test_the_bundled_bunny_is_the_bunny_decimated():
    """A few thousand triangles, a hundred-odd KB, and the shape of assets/meshes/bunny.ply (same bounds)."""
    path = bundled_meshes()["bunny_5k"]
    assert path.stat().st_size < 200_000
    small, full = load_mesh(path), load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    assert small.n_faces == 5000 and small.stats.get("degenerate_faces", 0) == 0
    extent = full.positions.max(0) - full.positions.min(0)
    np.testing.assert_allclose(small.positions.min(0), full.positions.min(0), atol=0.01 * extent.max())
    np.testing.assert_allclose(small.positions.max(0), full.positions.max(0), atol=0.01 * extent.max())


@pytest.mark.parametrize("name", ["bunny_5k", "bunny"])
def test_a_mesh_by_name_is_the_bundled_mesh(tmp_path, monkeypatch, capsys, name):
    monkeypatch.chdir(tmp_path)  # away from the checkout: no relative path could reach the mesh
    full = str(bundled_meshes()["bunny_5k"])
    opts = ["--mode", "unshadowed", "--order", "2", "--threads", "1", "-q"]
    assert main(["bake", full, "-o", "full.npz", *opts]) == 0
    assert main(["bake", name, "-o", "named.npz", *opts]) == 0
    assert (tmp_path / "named.npz").read_bytes() == (tmp_path / "full.npz").read_bytes()
    assert main(["info", name, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kind"] == "mesh" and d["file"] == full and d["faces"] == 5000


def test_an_unknown_mesh_name_lists_the_bundled_meshes(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["bake", "nosuch", "-o", "o.npz", "-q"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("prtkit: error: nosuch: no such file") and "bunny_5k" in line, line
    assert not (tmp_path / "o.npz").exists()
    # A path (a suffix or a folder in it) is left to the reader: its own "no such file".
    assert main(["bake", "nosuch.ply", "-o", "o.npz", "-q"]) == 2
    assert capsys.readouterr().err.strip() == "prtkit: error: nosuch.ply: no such file"


def test_an_ambiguous_mesh_prefix_is_refused_naming_the_matches(tmp_path, monkeypatch):
    import prtkit.resources

    fake = {"bunny_5k": tmp_path / "a.ply", "bunny_hi": tmp_path / "b.ply", "dragon": tmp_path / "c.ply"}
    monkeypatch.setattr(prtkit.resources, "bundled_meshes", lambda: fake)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match=r"^bunny: no such file, matches several bundled meshes \(bunny_5k, bunny_hi;"):
        mesh_source("bunny")
    assert mesh_source("bunny_h") == str(fake["bunny_hi"]) and mesh_source("bunny_5k") == str(fake["bunny_5k"])


def test_a_mesh_file_of_that_name_here_wins(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bunny").write_text("not a mesh")
    assert main(["bake", "bunny", "-o", "o.npz", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("prtkit: error: bunny: ") and "bunny_5k" not in err, err
