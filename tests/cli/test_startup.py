"""Start-up (issue 19): what the CLI imports, and the fast PLY/OBJ readers against trimesh.

Structural checks only (sys.modules of a fresh interpreter), never timings: those are in
benchmarks/bench_startup.py.  The fast readers must give exactly what the trimesh path gives
(trimesh, ``process=False, maintain_order=True``, is the independent reference) and leave every
layout they do not take to it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from prtkit.geometry import load_mesh
from prtkit.geometry import mesh as mesh_module
from prtkit.geometry.ply import read_fast

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("scipy", "trimesh", "matplotlib", "moderngl", "numba", "dask", "distributed", "warp", "sklearn")


def imported_after(code: str) -> set[str]:
    """Top-level package names in sys.modules after running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return set(json.loads(r.stdout.strip().splitlines()[-1]))


def test_import_cli_and_version_import_nothing_heavy():
    assert not imported_after("import prtkit.cli") & {*HEAVY, "numpy"}
    code = "import sys\nfrom prtkit.cli import main\nsys.argv = ['prtkit', '--version']\nmain()"
    assert not imported_after(code) & {*HEAVY, "numpy"}


NUMERICAL = {"numpy", "scipy", "trimesh", "numba"}


def test_cli_modules_import_no_numerical_module():
    # Issue 30: a cli module imports numpy (and the library) inside the functions that run a command,
    # so importing it, as build_parser does, costs nothing numerical.  The viewer's server is imported
    # only when ``prtkit view`` runs.
    code = (
        "import importlib, pkgutil, prtkit.cli as c\n"
        "for m in pkgutil.iter_modules(c.__path__):\n"
        "    if m.name != 'viewer_server':\n"
        "        importlib.import_module('prtkit.cli.' + m.name)"
    )
    assert not imported_after(code) & NUMERICAL


@pytest.mark.parametrize("argv", (["--help"], ["bake", "--help"]))
def test_help_builds_the_parser_without_numerical_modules(argv):
    # main() registers only the subcommand it runs (cli._ONLY): "bake --help" imports cmd_bake alone.  The
    # package __init__s load their names on first use (PEP 562) and the defaults, ranges and choices the
    # parsers read live in numpy-free modules of their owners (transfer.options, geometry.params, ...).
    code = f"from prtkit.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit as e:\n    assert e.code == 0"
    assert not imported_after(code) & NUMERICAL


def test_a_small_bake_imports_nothing_heavy(tmp_path, soup):
    # A PLY of the common layout is read without trimesh, and baking needs none of the others.
    v, f, _ = soup
    src = tmp_path / "m.ply"
    src.write_bytes(trimesh.exchange.ply.export_ply(trimesh.Trimesh(v, f, process=False), encoding="binary"))
    argv = ["bake", str(src), "-o", str(tmp_path / "m.npz"), "--rays", "4", "--quiet"]
    code = f"from prtkit.cli import main\nassert main({argv!r}) == 0"
    assert not imported_after(code) & {*HEAVY, "tqdm"}  # no terminal here: no bar, no tqdm
    assert (tmp_path / "m.npz").is_file()


def test_a_quiet_progress_bar_is_silent(capsys):
    from prtkit.progress import SilentBar, progress

    with progress(10, "work", quiet=True) as bar:
        assert isinstance(bar, SilentBar)
        bar.update(3)
        bar.set_postfix_str("x")
        with bar.external_write_mode(file=None):
            pass
        bar.update(2)
    assert bar.n == 5 and bar.total == 10
    assert capsys.readouterr().err == ""


def test_version_prints_the_version():
    from prtkit import __version__

    r = subprocess.run([sys.executable, "-m", "prtkit", "--version"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"prtkit {__version__}"


def test_a_subcommand_registers_only_itself(monkeypatch):
    import prtkit.cli as cli

    loaded: list[str] = []
    real = cli.importlib.import_module
    # Only the subcommands' modules count (the lazy package __init__s import their submodules this way too).
    record = lambda name: name.startswith("prtkit.cli.cmd_") and loaded.append(name)  # noqa: E731
    monkeypatch.setattr(cli.importlib, "import_module", lambda name, *a: record(name) or real(name, *a))
    monkeypatch.setattr(cli, "_ONLY", "info")
    parser = cli.build_parser()
    assert loaded == ["prtkit.cli.cmd_info"]
    assert parser.parse_args(["info", "x.npz"]).command == "info"
    assert cli._command_of(["bake", "a.ply"]) == "bake"
    assert cli._command_of(["--help"]) is None and cli._command_of(["nosuch"]) is None
    loaded.clear()
    monkeypatch.setattr(cli, "_ONLY", None)
    cli.build_parser()
    assert len(loaded) == len(cli.commands()) > 3


# --- fast readers -----------------------------------------------------------


def trimesh_reference(path: Path):
    m = trimesh.load(str(path), process=False, maintain_order=True, force="mesh")
    colours = None
    if isinstance(m.visual, trimesh.visual.ColorVisuals) and m.visual.kind == "vertex":
        colours = np.asarray(m.visual.vertex_colors)[:, :3]
    return np.asarray(m.vertices, float), np.asarray(m.faces), colours


@pytest.fixture
def soup():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(40, 3))
    f = rng.integers(0, 40, (70, 3))
    return v, f, rng.integers(0, 256, (40, 4)).astype(np.uint8)


def check_same(path: Path, expect_fast: bool = True):
    fast = read_fast(path)
    assert (fast is not None) == expect_fast
    pos, faces, colours = trimesh_reference(path)
    if fast is not None:
        np.testing.assert_array_equal(fast[0], pos)
        np.testing.assert_array_equal(fast[1], faces)
        assert (fast[3] is None) == (colours is None)
        if colours is not None:
            np.testing.assert_array_equal(fast[3], colours)
    # The whole Mesh (normals, albedo, stats) equals the one the trimesh path alone makes.
    got = load_mesh(path)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mesh_module, "read_fast", lambda p: None)
        ref = load_mesh(path)
    for name in ("positions", "faces", "normals", "albedo", "uvs"):
        a, b = getattr(got, name), getattr(ref, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert got.stats == ref.stats and got.name == ref.name


@pytest.mark.parametrize("encoding", ("binary", "ascii"))
@pytest.mark.parametrize("colour", (True, False))
def test_ply_like_trimesh(tmp_path, soup, encoding, colour):
    v, f, c = soup
    tm = trimesh.Trimesh(v, f, vertex_colors=c if colour else None, process=False)
    p = tmp_path / "m.ply"
    p.write_bytes(trimesh.exchange.ply.export_ply(tm, encoding=encoding, vertex_normal=True))
    check_same(p)


def test_big_endian_ply_with_extra_properties(tmp_path, soup):
    v, f, _ = soup
    head = (
        b"ply\nformat binary_big_endian 1.0\ncomment hand-written\nelement vertex 40\nproperty double x\n"
        b"property double y\nproperty double z\nproperty float quality\nelement face 70\n"
        b"property list uchar uint vertex_indices\nend_header\n"
    )
    vd = np.zeros(40, dtype=[("x", ">f8"), ("y", ">f8"), ("z", ">f8"), ("q", ">f4")])
    vd["x"], vd["y"], vd["z"] = v.T
    fd = np.zeros(70, dtype=[("n", "u1"), ("i", ">u4", (3,))])
    fd["n"], fd["i"] = 3, f
    p = tmp_path / "be.ply"
    p.write_bytes(head + vd.tobytes() + fd.tobytes())
    check_same(p)
    p.write_bytes(head + vd.tobytes() + fd.tobytes()[:-5])  # truncated: trimesh's path and its error
    assert read_fast(p) is None


def test_quads_and_texture_coordinates_are_read_fast_as_trimesh_reads_them(tmp_path):
    quad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    p = tmp_path / "q.ply"
    text = trimesh.exchange.ply.export_ply(quad, encoding="ascii").decode()
    text = text.replace("element face 2", "element face 1").split("end_header\n")[0] + "end_header\n"
    text += "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"
    p.write_text(text)
    check_same(p)  # the fast reader triangulates polygons as trimesh does
    assert load_mesh(p).n_faces == 2
    o = tmp_path / "uv.obj"
    o.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    assert read_fast(o) is not None  # texture coordinates too (tests/geometry/test_fast_readers.py)


def test_obj_like_trimesh(tmp_path, soup):
    v, f, _ = soup
    o = tmp_path / "m.obj"
    body = "".join(f"v {a:.17g} {b:.17g} {c:.17g}\n" for a, b, c in v) + "s off\n"
    o.write_text("# comment\n" + body + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    check_same(o)
    o.write_text(body + "".join(f"f {a - 40} {b - 40} {c - 40}\n" for a, b, c in f))  # relative indices
    check_same(o)


def test_bunny_reads_fast_and_like_trimesh():
    check_same(ROOT / "assets" / "meshes" / "bunny.ply")
