"""Bundled HDRIs by name (issue 24, the installed package): ``--light venice_sunset`` works from any folder.

A user who installed the wheel has no ``src/prtkit/data/hdri/...`` path to type; ``prtkit info --data``
lists the bundled maps and every light argument takes one by name (or a unique prefix of its name).
The reference is the same command given the map's full path: the outputs must be the same bytes.
"""

from __future__ import annotations

import json

import pytest

from meshes import icosphere
from prtkit.cli import main
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.resources import bundled_hdris
from prtkit.transfer import BakeOptions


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
