"""CLI conventions over every subcommand's parser (issue 29): ``--quiet`` everywhere, ``--json`` on every command
that prints a summary (its output one JSON object with the keys docs/tutorial.md lists), one spelling per option,
a help text for every flag, and ``bake --out-dir`` made when missing.

The parsers are prtkit's own (``prtkit.cli.build_parser``, every ``cmd_*.py``); the JSON runs use the bundled
mesh ``bunny`` and HDRI ``venice_sunset`` with few rays and small sizes.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit.cli import build_parser, commands, main

ROOT = Path(__file__).resolve().parents[2]
TUTORIAL = ROOT / "docs" / "tutorial.md"

#: The commands without a summary line (documented in docs/tutorial.md, "Scripting"): view serves until stopped.
NO_SUMMARY = {"view"}

#: Option spellings that differ only by separator, plural or abbreviation but are different options, with why.
DOCUMENTED_SPELLINGS = {
    frozenset({"--lobe", "--lobes"}): "bake --lobe is the glossy lobe (phong:E); ldprt --lobes a count of zonal lobes",
}

#: The keys every JSON summary has, and those of each command (docs/tutorial.md, "Scripting").
COMMON_KEYS = ("command", "outputs", "seconds")
KEYS = {
    "bake": ("kind", "meshes", "baked", "skipped", "failed", "errors", "vertices"),
    "compress": ("vertices", "values", "clusters", "components", "bits", "iterations", "bytes", "raw_bytes")
    + ("rms_error", "worst_error", "lights"),
    "ldprt": ("vertices", "lobes", "channels", "order", "relative_rms", "worst_vertex_relative"),
    "light": ("basis", "coefficients", "format", "order", "sources", "clamped_pixels", "dropped_bands"),
    "relight": ("kind", "vertices", "mean_radiance"),
    "render": ("width", "height", "frames", "bakes", "light"),
    "animate": ("frames", "vertices", "objects", "spheres", "cache"),
}


def subparsers() -> dict:
    return build_parser().get_default("_subparsers")


def options(sub) -> list:
    return [a for a in sub._actions if a.option_strings and a.dest != "help"]


def test_every_command_is_checked():
    assert set(subparsers()) == set(commands()) and set(commands()) == {*KEYS, "info", *NO_SUMMARY}


@pytest.mark.parametrize("command", commands())
def test_every_command_has_quiet(command):
    flags = {s for a in options(subparsers()[command]) for s in a.option_strings}
    assert {"-q", "--quiet"} <= flags


@pytest.mark.parametrize("command", sorted(set(commands()) - NO_SUMMARY))
def test_every_summary_command_has_json(command):
    flags = {s for a in options(subparsers()[command]) for s in a.option_strings}
    assert "--json" in flags


def test_every_flag_and_argument_has_help():
    missing = [
        f"{name} {a.option_strings or a.dest}"
        for name, sub in subparsers().items()
        for a in sub._actions
        if not (a.help or "").strip()
    ]
    assert not missing


def _words(spelling: str) -> list[str]:
    return spelling.lstrip("-").lower().replace("_", "-").split("-")


def _normal(spelling: str) -> str:
    return "".join(_words(spelling)).rstrip("s")


def _abbreviates(a: str, b: str) -> bool:
    """``--out-dir`` of ``--output-dir``: word by word a prefix, the same number of words (never equal)."""
    wa, wb = _words(a), _words(b)
    return a != b and len(wa) == len(wb) and all(y.startswith(x) for x, y in zip(wa, wb))


def test_one_spelling_per_option():
    long_flags = {s for sub in subparsers().values() for a in options(sub) for s in a.option_strings if s[:2] == "--"}
    clashes = []
    for a in sorted(long_flags):
        for b in sorted(long_flags):
            if a < b and (_normal(a) == _normal(b) or _abbreviates(a, b) or _abbreviates(b, a)):
                if frozenset({a, b}) not in DOCUMENTED_SPELLINGS:
                    clashes.append((a, b))
    assert not clashes
    # One destination, one spelling: the same option is spelt the same in every command.
    by_dest: dict[str, set[str]] = {}
    for sub in subparsers().values():
        for a in options(sub):
            by_dest.setdefault(a.dest, set()).add(next(s for s in a.option_strings if s[:2] == "--"))
    assert {d: s for d, s in by_dest.items() if len(s) > 1} == {}
    # The light's rotation is --rotate wherever a command rotates it (render keeps --rotate-light too).
    rotating = [sub for sub in subparsers().values() if any(a.dest.startswith("rotate") for a in options(sub))]
    assert len(rotating) >= 3 and all("--rotate" in sub._option_string_actions for sub in rotating)


def test_the_spelling_checks_catch_what_they_should():
    assert _normal("--out-dir") == _normal("--outdir") and _normal("--light") == _normal("--lights")
    assert _abbreviates("--out-dir", "--output-dir") and not _abbreviates("--set", "--seed")


def test_the_documented_keys_are_in_the_tutorial():
    text = TUTORIAL.read_text(encoding="utf-8")
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \| (.*) \|$", text, flags=re.M)}
    for command, keys in KEYS.items():
        for key in keys:
            assert f"`{key}`" in rows[command], (command, key)
    for key in COMMON_KEYS:
        assert f"`{key}`" in text


# --- --json runs ------------------------------------------------------------------------------------------------


def _json(argv, capsys) -> dict:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert err == "", err  # the human summary is off
    (line,) = out.splitlines()  # one JSON object on one line, nothing else
    return json.loads(line)


def _check(obj: dict, command: str) -> None:
    assert obj["command"] == command
    for key in COMMON_KEYS + KEYS[command]:
        assert key in obj, key
    for path in obj["outputs"]:
        assert Path(path).exists(), path
    assert obj["seconds"] >= 0


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    t = tmp_path_factory.mktemp("json")
    assert main(["bake", "bunny", "-o", str(t / "b.npz"), "--rays", "4", "--quiet"]) == 0
    assert main(["light", "venice_sunset", "--order", "4", "-o", str(t / "l.json"), "--quiet"]) == 0
    return t


def test_bake_json(work, capsys):
    obj = _json(["bake", "bunny", "-o", work / "j.glb", "--rays", "4", "--json"], capsys)
    _check(obj, "bake")
    assert obj["outputs"] == [str(work / "j.glb")] and obj["vertices"] == 2502 and obj["kind"] == "sh"
    assert (obj["meshes"], obj["baked"], obj["failed"], obj["errors"]) == (1, 1, 0, [])


def test_bake_batch_json_makes_its_out_dir(work, capsys):
    out_dir = work / "new" / "dir"
    obj = _json(["bake", "bunny", "--out-dir", out_dir, "--rays", "4", "--json"], capsys)
    _check(obj, "bake")
    assert obj["outputs"] == [str(out_dir / "bunny_5k.npz")] and (obj["meshes"], obj["baked"]) == (1, 1)


def test_bake_out_dir_that_is_a_file_is_refused_in_one_line(work, capsys):
    (work / "afile").write_text("x")
    assert main(["bake", "bunny", "--out-dir", str(work / "afile"), "--rays", "4"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "exists and is not a directory" in err


def test_compress_json(work, capsys):
    argv = ["compress", work / "b.npz", "-o", work / "s.npz", "--clusters", "2", "--pca", "1", "--iterations", "2"]
    obj = _json([*argv, "--json"], capsys)
    _check(obj, "compress")
    assert obj["clusters"] == 2 and obj["components"] == 1 and obj["vertices"] == 2502 and obj["lights"] > 1


def test_ldprt_json(work, capsys):
    obj = _json(["ldprt", work / "b.npz", "-o", work / "ld.npz", "--lobes", "1", "--iterations", "2", "--json"], capsys)
    _check(obj, "ldprt")
    assert obj["lobes"] == 1 and obj["vertices"] == 2502


def test_light_json(work, capsys):
    obj = _json(["light", "venice_sunset", "-o", work / "l2.json", "--preview", work / "p.png", "--json"], capsys)
    _check(obj, "light")
    assert obj["outputs"] == [str(work / "l2.json"), str(work / "p.png")] and obj["sources"] == ["environment"]


def test_relight_json(work, capsys):
    obj = _json(["relight", work / "b.npz", "--light", work / "l.json", "-o", work / "r.npz", "--json"], capsys)
    _check(obj, "relight")
    want = np.load(work / "r.npz")["radiance"].mean(0)
    np.testing.assert_allclose(obj["mean_radiance"], want, rtol=1e-6)


def test_render_json(work, capsys):
    argv = ["render", work / "b.npz", "--light", work / "l.json", "-o", work / "r.png", "--size", "32x24"]
    obj = _json([*argv, "--samples", "1", "--json"], capsys)
    _check(obj, "render")
    assert (obj["width"], obj["height"], obj["frames"], obj["bakes"]) == (32, 24, 1, 1)


def test_animate_json(work, capsys):
    from prtkit.io.gltf_scene import NodeSpec, scene_glb

    plane, ball = grid_plane(2, 4.0), icosphere(1, 0.5)
    moves = np.array([[0, 1.0, 0], [0.5, 1.0, 0]])
    scene = work / "scene.glb"
    scene.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces),
                NodeSpec("ball", ball.positions, ball.faces, times=np.array([0.0, 1.0]), translations=moves),
            ]
        )
    )
    argv = ["animate", scene, "--light", "venice_sunset", "--order", "2", "--spheres", "1", "--rays", "4"]
    obj = _json([*argv, "--frames", "2", "--no-cache", "-o", work / "a.npz", "--json"], capsys)
    _check(obj, "animate")
    assert obj["frames"] == 2 and obj["objects"] == 2


def test_info_json(work, capsys):
    rc = main(["info", str(work / "b.npz"), "--json"])
    out, _ = capsys.readouterr()
    assert rc == 0 and json.loads(out)["vertices"] == 2502
    assert main(["info", str(work / "b.npz"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_quiet_is_silent(work, capsys):
    assert main(["bake", "bunny", "-o", str(work / "q.npz"), "--rays", "4", "--quiet"]) == 0
    assert main(["relight", str(work / "q.npz"), "--light", str(work / "l.json"), "-o", str(work / "q.ply"), "-q"]) == 0
    assert capsys.readouterr() == ("", "")
