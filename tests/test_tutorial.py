"""docs/tutorial.md runs: every command of its ```sh blocks, in order, in one temporary folder (issue 29).

Each command exits 0 and leaves every file it names after -o (and --preview); ``prtkit view`` (which serves
until Ctrl-C) is started with ``--no-open --port 0``, stopped by SIGTERM once it has printed its URL, and
exits 0.  The commands are read by tools/tutorial_pictures.py, the same reader `make demo` runs them with.
"""

from __future__ import annotations

import importlib.util
import signal
import subprocess
from pathlib import Path

import pytest

import children

ROOT = Path(__file__).resolve().parents[1]


def _pictures():
    spec = importlib.util.spec_from_file_location("tutorial_pictures", ROOT / "tools" / "tutorial_pictures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tp = _pictures()
COMMANDS = tp.commands((ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8"))


def _view(words: list[str], cwd: Path) -> None:
    proc = children.start(
        tp.argv([*words, "--no-open", "--port", "0"]),
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline().strip()  # the event: the server listens and printed its URL
        assert line.startswith("http://127.0.0.1:"), (line, proc.stderr.read() if proc.poll() is not None else "")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=children.DEADLINE_S)
        assert proc.returncode == 0, err
        assert "prtkit view: stopped" in err
    finally:
        children.kill(proc)


def test_the_tutorial_has_every_step():
    text = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    heads = [line for line in text.splitlines() if line.startswith("## ")]
    for word in ("bake", "HDR", "Glossy", "Compress", "viewer", "Wavelets", "LDPRT", "Dynamic", "Lightmaps", "Engines"):
        assert any(word in h for h in heads), word
    steps = [w[1] for w in COMMANDS if w[0] == "prtkit"]
    for command in ("bake", "relight", "light", "render", "compress", "view", "ldprt", "animate", "info"):
        assert command in steps, command
    assert any("--texture" in w for w in COMMANDS) and any(w[-1].endswith(".ktx2") for w in COMMANDS)
    assert {"three", "filament", "unity"} <= {w[w.index("--format") + 1] for w in COMMANDS if "--format" in w}
    assert "runtime.md" in text and "viewer/gltf-transform/" in text
    for name in ("bunny_sun.png", "bunny_venice.png", "bunny_glossy.png", "room.png", "lightmap.png"):
        assert f"out/tutorial/{name}" in text and any(name in w for w in COMMANDS), name


def test_every_command_of_the_tutorial_runs(tmp_path):
    ran = 0
    for words in COMMANDS:
        if tp.is_view(words):
            _view(words, tmp_path)
            ran += 1
            continue
        if not tp.runnable(words):
            continue  # node without the viewer's npm packages
        proc = children.start(tp.argv(words), cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            _, err = proc.communicate(timeout=children.DEADLINE_S)
        finally:
            children.kill(proc)
        assert proc.returncode == 0, f"{' '.join(words)}\n{err}"
        for out in tp.outputs(words):
            assert (tmp_path / out).is_file() and (tmp_path / out).stat().st_size > 0, f"{' '.join(words)}: no {out}"
        ran += 1
    assert ran >= 25


@pytest.mark.parametrize("words", [w for w in COMMANDS if w[0] == "prtkit"], ids=lambda w: " ".join(w[:2]))
def test_each_prtkit_command_parses(words):
    # The flags are those of the real parser (a typo fails here, before any work, with its one-line error).
    from prtkit.cli import build_parser

    build_parser(words[1]).parse_args(words[1:])
