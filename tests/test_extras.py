"""Optional features name the pip extra that installs what they need (issue 24: the installed package).

A wheel installed without ``[texture]`` or ``[dask]`` used to die in ``bake --texture`` / ``--scheduler`` with
a traceback ``No module named 'xatlas'`` / ``'distributed'``.  Here the module is made unimportable in-process
(``sys.modules[name] = None``, what Python does for a blocked import) and each path must refuse in one line
that names the extra, and pyproject.toml must declare the extras it names.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

import pytest

from meshes import icosphere
from prtkit.cli import main
from prtkit.errors import MissingExtra

ROOT = Path(__file__).resolve().parents[1]


def _extras() -> dict[str, list[str]]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


@pytest.mark.parametrize(("module", "extra"), [("xatlas", "texture"), ("distributed", "dask"), ("warp", "gpu")])
def test_pyproject_declares_each_extra_with_its_package(module, extra):
    names = [re.split(r"[<>=\[ ]", r)[0].lower() for r in _extras()[extra]]
    assert {"warp": "warp-lang"}.get(module, module) in names


def test_a_texture_bake_without_xatlas_names_the_extra(monkeypatch):
    from prtkit.geometry.atlas import make_atlas

    monkeypatch.setitem(sys.modules, "xatlas", None)
    with pytest.raises(MissingExtra, match=r"pip install 'prtkit\[texture\]'"):
        make_atlas(icosphere(1), 64, "auto", 2, "ico.obj")


def test_a_dask_bake_without_distributed_names_the_extra(monkeypatch):
    from prtkit.scale.distributed import DaskRunner

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingExtra, match=r"pip install 'prtkit\[dask\]'"):
        DaskRunner("local:1")


def test_the_cli_refuses_in_one_line(monkeypatch, tmp_path, capsys):
    import trimesh

    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(subdivisions=1).export(mesh)
    monkeypatch.setitem(sys.modules, "xatlas", None)
    out = tmp_path / "ball.glb"
    assert main(["bake", str(mesh), "--texture", "32", "--rays", "4", "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prtkit: error: ") and "prtkit[texture]" in err[0], err
    assert not out.exists()
