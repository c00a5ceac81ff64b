"""Run the commands of docs/tutorial.md, in order, in one folder: the pictures the tutorial shows.

    python tools/tutorial_pictures.py [--out out/tutorial]

`make demo` calls it (tools/demo.py).  The commands are the tutorial's ```sh code blocks, read here,
so the pictures are always those of the commands a reader runs; tests/test_tutorial.py runs the same
commands (with this module's :func:`commands` and :func:`argv`) and checks each output.  A command of the
tutorial is ``prtkit ...``, ``python tools/....py ...`` or ``node viewer/...`` (skipped without Node or
the viewer's npm packages); paths under ``tools/`` and ``viewer/`` are of the checkout.  ``prtkit view``
serves until Ctrl-C: it is not run here (the test starts and stops it).
"""

from __future__ import annotations

import argparse
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"

#: The flags whose value is a file the command writes (checked to exist after it).
OUTPUT_FLAGS = ("-o", "--output", "--preview", "--draw-spheres")


def commands(text: str) -> list[list[str]]:
    """The commands of the ```sh blocks of ``text``, in order, as words (``#`` comments and ``\\`` joins)."""
    found: list[list[str]] = []
    for block in re.findall(r"^```sh\n(.*?)^```", text, flags=re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                found.append(words)
    return found


def argv(words: list[str], root: Path = ROOT) -> list[str]:
    """The argument vector of one tutorial command: ``prtkit`` as this Python's ``-m prtkit``, ``python`` as
    this Python, and paths under ``tools/`` or ``viewer/`` in the checkout ``root``."""
    head, *rest = words
    rest = [str(root / w) if w.startswith(("tools/", "viewer/")) else w for w in rest]
    if head == "prtkit":
        return [sys.executable, "-m", "prtkit", *rest]
    if head == "python":
        return [sys.executable, *rest]
    if head == "node":
        return ["node", *rest]
    raise ValueError(f"docs/tutorial.md: {shlex.join(words)}: a tutorial command is prtkit, python or node")


def outputs(words: list[str]) -> list[str]:
    """The files a command names after -o (and --preview, --draw-spheres): what must exist after it."""
    return [words[i + 1] for i, w in enumerate(words[:-1]) if w in OUTPUT_FLAGS]


def is_view(words: list[str]) -> bool:
    return words[:2] == ["prtkit", "view"]


def runnable(words: list[str], root: Path = ROOT) -> bool:
    """False for a ``node`` command where Node or the viewer's npm packages are missing."""
    if words[0] != "node":
        return True
    script = next((w for w in words[1:] if w.startswith("viewer/")), None)
    return shutil.which("node") is not None and (script is None or (root / script).exists())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "tutorial", help="the folder to run them in")
    args = ap.parse_args()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for words in commands(TUTORIAL.read_text(encoding="utf-8")):
        if is_view(words):
            print(f"  (not run: {shlex.join(words)} serves until Ctrl-C)", flush=True)
            continue
        if not runnable(words):
            print(f"  (skipped, no Node or no viewer/node_modules: {shlex.join(words)})", flush=True)
            continue
        print(f"$ {shlex.join(words)}", flush=True)
        subprocess.run(argv(words), check=True, cwd=out)
    print(f"tutorial pictures in {out} ({time.perf_counter() - t0:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
